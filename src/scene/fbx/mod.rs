//! FBX input through [ufbx](https://github.com/ufbx/ufbx) (the `ufbx`
//! crate): binary and ASCII FBX, 6.1 to 7.7, read into the same [`Scene`]
//! glTF gives.
//!
//! What is read:
//! - every node (ufbx's root included) with its local transform as the rest
//!   pose; pivots, pre/post rotations and scaling offsets are folded into
//!   each node's translation, rotation and scale by ufbx, non-standard scale
//!   inheritance and geometry transforms become ufbx's helper nodes, so the
//!   glTF rule (world = parent world × translation × rotation × scale) holds;
//! - meshes: faces triangulated, control points welded and closed as glTF's
//!   are; skin deformers (clusters become joints, their geometry-to-bone
//!   matrices the inverse binds; at most eight weights a vertex, the largest
//!   kept, renormalised); blend shapes become POSITION morph targets with the
//!   channels' weights as defaults;
//! - each take (animation stack) is a clip named as the take: every node's
//!   local transform and every blend channel's weight evaluated by ufbx at
//!   the file's frame rate over the take's span (and at its end), LINEAR
//!   between samples; what does not move is left out.
//!
//! Units and axes become metres, +Y up, right-handed (ufbx's
//! `target_axes`/`target_unit_meters` with adjusted transforms, so geometry,
//! blend offsets and bind matrices stay in the file's units and skinning
//! stays exact); [`Scene::source`] says what was converted and resampled.
//!
//! Guarantees: the file is read within [`Limits`] (its size before it is
//! read, ufbx's memory for the whole load, node count and depth, triangles,
//! samples); a file ufbx cannot read, an index out of range, a non-finite
//! transform, weight or offset is refused with one line naming the file.
//! Limits: dual-quaternion skinning is read as linear, a blend channel's
//! in-between shapes are left out (its full shape is kept), constraints are
//! evaluated only as far as ufbx's node evaluation does; cameras, lights,
//! curves and NURBS are not drawn. Each refusal and each of these says so in
//! one line.

mod anim;
mod mesh;

use std::path::Path;

use glam::{Mat4, Quat, Vec3};

use super::open::{ReadOptions, Source};
use super::{Node, Part, Scene};
use crate::error::{Error, Result};
use crate::limits::{self, Limits};

/// The first bytes of a binary FBX file.
const BINARY_MAGIC: &[u8] = b"Kaydara FBX Binary  \0";

/// True when `head` (a file's first bytes) is an FBX file: the binary magic,
/// or ASCII FBX's `; FBX` comment or its `FBXHeaderExtension` record among
/// the first lines.
pub(crate) fn sniff(head: &[u8]) -> bool {
    if head.starts_with(BINARY_MAGIC) {
        return true;
    }
    let text = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
    let start = text.iter().position(|b| !b.is_ascii_whitespace());
    let Some(start) = start else { return false };
    let text = &text[start..];
    if text.starts_with(b"; FBX") {
        return true;
    }
    let window = &text[..text.len().min(4096)];
    !text.starts_with(b"{")
        && window
            .windows(b"FBXHeaderExtension:".len())
            .any(|w| w == b"FBXHeaderExtension:")
}

/// True when `input` is for this reader: a regular file whose first bytes
/// [`sniff`] as FBX, or one named `.fbx` that is not glTF by its first bytes
/// (a stream is judged by its name alone, so that no byte of it is lost).
pub(crate) fn claims(input: &Path) -> bool {
    use std::io::Read as _;
    let named = super::InputKind::of_name(input) == super::InputKind::Fbx;
    let regular = std::fs::metadata(input).is_ok_and(|m| m.is_file());
    let mut head = Vec::new();
    if regular && let Ok(f) = std::fs::File::open(input) {
        // A read error leaves the head short; the reader chosen says why.
        let _ = f.take(4096).read_to_end(&mut head);
    }
    let gltf = head.starts_with(b"glTF") || head.trim_ascii_start().starts_with(b"{");
    sniff(&head) || (named && !gltf)
}

/// Reads the FBX file `path` into a [`Scene`].
///
/// # Errors
/// Unreadable file, a file ufbx refuses, data out of range, a [`Limits`]
/// passed; the message names the file.
pub fn load_path(path: &Path, options: &ReadOptions) -> Result<Scene> {
    let bytes = limits::read_input(path, &options.limits, None)?;
    load_slice(&bytes, options).map_err(|e| match e {
        Error::Invalid(m) => Error::Invalid(format!("{}: {m}", path.display())),
        other => other,
    })
}

/// Reads FBX bytes into a [`Scene`].
///
/// # Errors
/// As [`load_path`], without the file's name.
pub fn load_slice(bytes: &[u8], options: &ReadOptions) -> Result<Scene> {
    let limits = &options.limits;
    if bytes.len() as u64 > limits.input_bytes {
        return Err(limits::exceeded(
            &format!("an FBX of {} bytes", bytes.len()),
            format!("{} bytes per input file", limits.input_bytes),
            "INPUT_MB",
        ));
    }
    complete(bytes)?;
    let root = ufbx::load_memory(bytes, load_options(limits, bytes.len()))
        .map_err(|e| refusal(&e, limits))?;
    build(&root, limits)
}

/// The last bytes of every binary FBX file (its footer's magic).
const FOOTER_MAGIC: [u8; 16] = [
    0xf8, 0x5a, 0x8c, 0x6a, 0xde, 0xf5, 0xd9, 0x7e, 0xec, 0xe9, 0x0c, 0xe3, 0x75, 0x8f, 0x29, 0x0b,
];

/// Refuses a file cut short where ufbx would read what is there, and an
/// ASCII array whose `*N` count is not its number of values (ufbx reads the
/// values and ignores the count): a binary file must end with its footer,
/// an ASCII file's braces must close (outside strings and comments).
fn complete(bytes: &[u8]) -> Result<()> {
    if bytes.starts_with(BINARY_MAGIC) {
        if !bytes.ends_with(&FOOTER_MAGIC) {
            return Err(invalid("the file is truncated (its footer is missing)"));
        }
        return Ok(());
    }
    let mut scan = AsciiScan::default();
    for &b in bytes {
        scan.byte(b)?;
    }
    if scan.depth != 0 || scan.in_string {
        return Err(invalid(format!(
            "the file is truncated ({} records still open at line {})",
            scan.depth, scan.line
        )));
    }
    Ok(())
}

/// The state of [`complete`]'s pass over ASCII FBX.
#[derive(Default)]
struct AsciiScan {
    depth: i64,
    line: usize,
    in_string: bool,
    in_comment: bool,
    /// The `*N` being read, and then the count an array's braces must hold.
    declared: Option<u64>,
    reading_count: bool,
    /// Inside an array's braces: (declared, commas, any value seen).
    array: Option<(u64, u64, bool)>,
}

impl AsciiScan {
    fn byte(&mut self, b: u8) -> Result<()> {
        let line = self.line + 1;
        if b == b'\n' {
            self.line += 1;
            self.in_comment = false;
        }
        if self.in_comment || (self.in_string && b != b'"') {
            return Ok(());
        }
        if self.reading_count {
            if b.is_ascii_digit() {
                let d = self.declared.unwrap_or(0);
                self.declared = Some(d.saturating_mul(10).saturating_add(u64::from(b - b'0')));
                return Ok(());
            }
            self.reading_count = false;
        }
        match b {
            b'"' => self.in_string = !self.in_string,
            b';' => self.in_comment = true,
            b'*' if self.array.is_none() => {
                self.declared = None;
                self.reading_count = true;
            }
            b'{' => {
                self.depth += 1;
                if let Some(n) = self.declared.take() {
                    self.array = Some((n, 0, false));
                }
            }
            b'}' => {
                self.depth -= 1;
                if self.depth < 0 {
                    return Err(invalid(format!("line {line}: a '}}' closes nothing")));
                }
                if let Some((n, commas, any)) = self.array.take() {
                    let values = if any { commas + 1 } else { 0 };
                    if values != n {
                        return Err(invalid(format!(
                            "line {line}: an array says it has {n} values and has {values}"
                        )));
                    }
                }
            }
            b',' if self.array.is_some() => {
                self.array = self.array.map(|(n, c, a)| (n, c + 1, a));
            }
            b'0'..=b'9' if self.array.is_some() => {
                self.array = self.array.map(|(n, c, _)| (n, c, true));
            }
            _ => {}
        }
        Ok(())
    }
}

/// ufbx's options: FBX only, strict indices, the memory and depth limits,
/// metres and +Y up by adjusted transforms, helper nodes where FBX's
/// transforms go beyond glTF's.
fn load_options(limits: &Limits, size: usize) -> ufbx::LoadOpts<'static> {
    let memory = usize::try_from(limits.inflated_bytes).unwrap_or(usize::MAX);
    let allocator = || ufbx::AllocatorOpts {
        allocator: ufbx::Allocator::Libc,
        memory_limit: memory,
        ..Default::default()
    };
    ufbx::LoadOpts {
        temp_allocator: allocator(),
        result_allocator: allocator(),
        file_format: ufbx::FileFormat::Fbx,
        no_format_from_extension: true,
        load_external_files: false,
        ignore_embedded: true,
        index_error_handling: ufbx::IndexErrorHandling::AbortLoading,
        unicode_error_handling: ufbx::UnicodeErrorHandling::ReplacementCharacter,
        node_depth_limit: u32::try_from(limits.depth).unwrap_or(u32::MAX),
        file_size_estimate: size as u64,
        target_axes: ufbx::CoordinateAxes::right_handed_y_up(),
        target_unit_meters: 1.0,
        space_conversion: ufbx::SpaceConversion::AdjustTransforms,
        geometry_transform_handling: ufbx::GeometryTransformHandling::HelperNodes,
        inherit_mode_handling: ufbx::InheritModeHandling::HelperNodes,
        pivot_handling: ufbx::PivotHandling::Retain,
        clean_skin_weights: true,
        ..Default::default()
    }
}

/// ufbx's refusal as one line; a memory or depth limit names its variable.
fn refusal(e: &ufbx::Error, limits: &Limits) -> Error {
    let mut buf = [0u8; 1024];
    let n = ufbx::format_error(&mut buf, e).min(buf.len());
    let text = String::from_utf8_lossy(&buf[..n]);
    let first = text.lines().next().unwrap_or("").trim();
    let what = first
        .split_once("error: ")
        .map_or(first, |(_, rest)| rest)
        .trim();
    // ufbx's generic "Failed to load" says more in its innermost frame.
    let detail = text.lines().nth(1).and_then(|l| l.splitn(3, ':').nth(2));
    let what = match detail {
        Some(d) if what == "Failed to load" => format!("{what}: {}", d.trim()),
        _ => what.to_string(),
    };
    let what = super::display_name(&what);
    match e.type_ {
        ufbx::ErrorType::MemoryLimit
        | ufbx::ErrorType::AllocationLimit
        | ufbx::ErrorType::OutOfMemory => limits::exceeded(
            &format!("invalid FBX: reading it needs more memory than allowed ({what})"),
            format!("{} MB", limits.inflated_bytes >> 20),
            "INFLATED_MB",
        ),
        ufbx::ErrorType::NodeDepthLimit => limits::exceeded(
            "invalid FBX: its node hierarchy is too deep",
            format!("{} levels", limits.depth),
            "DEPTH",
        ),
        _ => Error::Invalid(format!("invalid FBX: {what}")),
    }
}

/// One line refusing the file for `what`.
fn invalid(what: impl std::fmt::Display) -> Error {
    Error::Invalid(format!("invalid FBX: {what}"))
}

pub(super) fn vec3(v: ufbx::Vec3) -> Vec3 {
    Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

pub(super) fn quat(q: ufbx::Quat) -> Quat {
    Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32)
}

pub(super) fn mat4(m: &ufbx::Matrix) -> Mat4 {
    Mat4::from_cols_array(&[
        m.m00 as f32,
        m.m10 as f32,
        m.m20 as f32,
        0.0,
        m.m01 as f32,
        m.m11 as f32,
        m.m21 as f32,
        0.0,
        m.m02 as f32,
        m.m12 as f32,
        m.m22 as f32,
        0.0,
        m.m03 as f32,
        m.m13 as f32,
        m.m23 as f32,
        1.0,
    ])
}

/// A node's transform as a rest TRS, refused when not finite.
pub(super) fn trs(t: &ufbx::Transform, what: &dyn Fn() -> String) -> Result<(Vec3, Quat, Vec3)> {
    let (tr, r, s) = (vec3(t.translation), quat(t.rotation), vec3(t.scale));
    let finite = tr.is_finite() && r.is_finite() && s.is_finite() && r.length_squared() > 0.0;
    if !finite {
        return Err(invalid(format!(
            "{} has a transform that is not finite",
            what()
        )));
    }
    Ok((tr, r.normalize(), s))
}

/// The scene ufbx read, as futurist's [`Scene`].
fn build(root: &ufbx::Scene, limits: &Limits) -> Result<Scene> {
    limits::check_count(root.nodes.len(), limits.nodes, "nodes", "NODES")?;
    let nodes = nodes(root)?;
    let mut warnings = Vec::new();
    let built = mesh::meshes(root, limits, &mut warnings)?;
    let parts = parts(root, &built.of_mesh, &built.meshes, &built.skin_of_mesh);
    let (clips, resampled) = anim::clips(
        root,
        &nodes,
        &parts,
        &built.meshes,
        &built.channels,
        limits,
        &mut warnings,
    )?;
    let mut converted = conversions(root);
    converted.extend(resampled);
    Ok(Scene {
        nodes,
        meshes: built.meshes,
        skins: built.skins,
        parts,
        clips,
        warnings,
        source: Source {
            format: format(root),
            converted,
        },
    })
}

/// Every ufbx node (index = ufbx's `typed_id`), parents and children linked.
fn nodes(root: &ufbx::Scene) -> Result<Vec<Node>> {
    let count = root.nodes.len();
    let mut out = Vec::with_capacity(count);
    for (i, n) in root.nodes.as_ref().iter().enumerate() {
        let name = node_name(n, i);
        let (translation, rotation, scale) = trs(&n.local_transform, &|| format!("node '{name}'"))?;
        let index = |m: &ufbx::Node| m.element.typed_id as usize;
        let parent = n.parent.as_ref().map(|p| index(p));
        let children: Vec<usize> = n.children.as_ref().iter().map(|c| index(c)).collect();
        if parent.is_some_and(|p| p >= count) || children.iter().any(|&c| c >= count) {
            return Err(invalid(format!(
                "node '{name}' links a node that is not there"
            )));
        }
        out.push(Node {
            name,
            translation,
            rotation,
            scale,
            parent,
            children,
            weights: None,
        });
    }
    Ok(out)
}

/// A node's name as futurist shows it, or `node<i>`.
fn node_name(n: &ufbx::Node, i: usize) -> String {
    let name: &str = &n.element.name;
    if name.is_empty() {
        format!("node{i}")
    } else {
        super::display_name(name)
    }
}

/// A part per node with a loaded mesh, depth first from the root.
fn parts(
    root: &ufbx::Scene,
    of_mesh: &std::collections::HashMap<u32, usize>,
    meshes: &[super::Mesh],
    skin_of_mesh: &[Option<usize>],
) -> Vec<Part> {
    let mut parts = Vec::new();
    let mut stack = vec![&*root.root_node];
    while let Some(n) = stack.pop() {
        stack.extend(n.children.as_ref().iter().rev().map(|c| &**c));
        let Some(m) = n.mesh.as_ref() else { continue };
        let Some(&slot) = of_mesh.get(&m.element.typed_id) else {
            continue;
        };
        let i = n.element.typed_id as usize;
        let name = node_name(n, i);
        parts.push(Part {
            name: if n.element.name.is_empty() {
                meshes[slot].name.clone()
            } else {
                name
            },
            node: i,
            mesh: slot,
            skin: skin_of_mesh[slot],
            span: None,
        });
    }
    parts
}

/// "FBX 7.4 binary", "FBX 6.1 ASCII", …
fn format(root: &ufbx::Scene) -> String {
    let v = root.metadata.version;
    let kind = if root.metadata.ascii {
        "ASCII"
    } else {
        "binary"
    };
    format!("FBX {}.{} {kind}", v / 1000, (v % 1000) / 100)
}

/// What the unit and axis conversion did, one line each.
fn conversions(root: &ufbx::Scene) -> Vec<String> {
    let mut out = Vec::new();
    let unit = root.settings.unit_meters;
    if unit.is_finite() && unit > 0.0 && (unit - 1.0).abs() > 1e-9 {
        let name = match unit {
            u if (u - 0.01).abs() < 1e-12 => "centimetres".to_string(),
            u if (u - 0.001).abs() < 1e-12 => "millimetres".to_string(),
            u if (u - 0.0254).abs() < 1e-12 => "inches".to_string(),
            u if (u - 0.3048).abs() < 1e-12 => "feet".to_string(),
            u => format!("units of {u} m"),
        };
        out.push(format!("{name} to metres (x {unit})"));
    }
    let axes = root.settings.axes;
    let name = |a: ufbx::CoordinateAxis| match a {
        ufbx::CoordinateAxis::PositiveX => "X",
        ufbx::CoordinateAxis::NegativeX => "-X",
        ufbx::CoordinateAxis::PositiveY => "Y",
        ufbx::CoordinateAxis::NegativeY => "-Y",
        ufbx::CoordinateAxis::PositiveZ => "Z",
        ufbx::CoordinateAxis::NegativeZ => "-Z",
        ufbx::CoordinateAxis::Unknown => "unknown",
    };
    if axes.up != ufbx::CoordinateAxis::PositiveY {
        out.push(format!("{} up to Y up", name(axes.up)));
    }
    let y_up = axes.up == ufbx::CoordinateAxis::PositiveY;
    if y_up && axes.front != ufbx::CoordinateAxis::PositiveZ {
        out.push(format!("{} front to Z front", name(axes.front)));
    }
    if root.metadata.mirror_axis != ufbx::MirrorAxis::None {
        out.push("left-handed to right-handed (mirrored)".to_string());
    }
    out
}
