//! glTF 2.0 loading: `.glb`, and `.gltf` with `data:` URIs or external buffers.
//!
//! Buffers are resolved here, not by the gltf crate's importer: a relative URI
//! must stay inside the input's folder (absolute paths, `..` and other schemes
//! are refused), and accessors are read by our own strict reader, which checks
//! every byte range, stride, count, index and float. Images are never read.

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};

use base64::Engine as _;
use glam::{Mat4, Quat, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

use super::compressed;
use super::container;
use super::repair::{close, weld};
use super::sample::{Channel, Clip, Interpolation, Property};
use super::{Influence, Mesh, Node, Part, Scene, Skin};
use crate::error::{Error, GltfError, Result};
use crate::limits::{self, Limits};

/// Required extensions futurist reads itself: `KHR_mesh_quantization`'s
/// integer attributes (normalised or not) are the accessor reader's own
/// component types; meshopt and Draco are decoded by [`compressed`] first.
const DECODED: [&str; 3] = [
    "KHR_mesh_quantization",
    compressed::MESHOPT,
    compressed::DRACO,
];

/// The most elements of an accessor without a bufferView (zeros that no
/// byte of the file backs) futurist fills: 2^24, a 16-million-vertex mesh.
pub const MAX_ZERO_ELEMENTS: usize = 1 << 24;

fn refuse(error: GltfError) -> Error {
    Error::Gltf { file: None, error }
}

/// Loads a `.glb` or `.gltf` file. External buffers resolve relative to its
/// folder. The limits are [`Limits::from_env`]'s.
///
/// # Errors
/// Unreadable file, malformed glTF, buffers outside the folder, data out of
/// range, non-finite values, node cycles, non-increasing key times, a
/// [`Limits`] passed.
pub fn load_path(path: &Path) -> Result<Scene> {
    load_path_with(path, &Limits::from_env()?)
}

/// As [`load_path`], with the given limits.
///
/// # Errors
/// As [`load_path`].
pub fn load_path_with(path: &Path, limits: &Limits) -> Result<Scene> {
    let sniff = |head: &[u8]| container::sniff(head).map_err(|e| naming(path, e));
    let bytes = limits::read_input(path, limits, Some(&sniff))?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    load_slice_with(&bytes, Some(&dir), limits).map_err(|e| naming(path, e))
}

/// `e` with the file's name in front.
fn naming(path: &Path, e: Error) -> Error {
    match e {
        Error::Gltf { file: None, error } => Error::Gltf {
            file: Some(path.to_path_buf()),
            error,
        },
        Error::Invalid(m) => Error::Invalid(format!("{}: {m}", path.display())),
        other => other,
    }
}

/// Loads glTF from memory. With `base_dir` `None`, only GLB-embedded and
/// `data:` buffers are allowed. The limits are [`Limits::from_env`]'s.
///
/// # Errors
/// As [`load_path`].
pub fn load_slice(bytes: &[u8], base_dir: Option<&Path>) -> Result<Scene> {
    load_slice_with(bytes, base_dir, &Limits::from_env()?)
}

/// As [`load_slice`], with the given limits.
///
/// # Errors
/// As [`load_path`].
pub fn load_slice_with(bytes: &[u8], base_dir: Option<&Path>, limits: &Limits) -> Result<Scene> {
    let split = container::split(bytes)?;
    let value: serde_json::Value =
        serde_json::from_slice(split.json).map_err(|e| refuse(GltfError::Json(e.to_string())))?;
    // Every index is checked before the gltf crate follows any of them.
    container::check_json(&value)?;
    let compression = compressed::Plan::read(&value)?;
    let nodes = value
        .get("nodes")
        .and_then(|n| n.as_array())
        .map_or(0, Vec::len);
    limits::check_count(nodes, limits.nodes, "nodes", "NODES")?;
    let mut root = crate_root(split.json, &value)?;
    // What futurist reads itself, the gltf crate need not know is required.
    root.extensions_required
        .retain(|e| !DECODED.contains(&e.as_str()));
    compression.prepare(&mut root);
    let document =
        gltf::Document::from_json(root).map_err(|e| refuse(GltfError::Other(gltf_error(&e))))?;
    let doc = gltf::Gltf {
        document,
        blob: split.bin.map(<[u8]>::to_vec),
    };
    let mut buffers = resolve_buffers(&doc, base_dir, limits, bytes.len(), &compression)?;
    let decoded = compression.decode(&doc, &mut buffers, limits)?;
    let scene = Loader {
        doc: decoded.as_ref().unwrap_or(&doc),
        buffers: &buffers,
        warnings: split.notes,
        limits: *limits,
    }
    .scene()?;
    // The rest of what the validator calls an error, on what was read.
    let slices: Vec<&[u8]> = buffers.iter().map(|b| &b[..]).collect();
    super::checks::check(&value, &slices)?;
    Ok(scene)
}

/// The gltf crate's document: from the text, so that a type error names its
/// line and column, unless [`super::checks::prepare`] had to change the JSON
/// or the text repeats a key (glTF takes the last, as `value` has it).
fn crate_root(json: &[u8], value: &serde_json::Value) -> Result<gltf::json::Root> {
    let from_value = |v: serde_json::Value| {
        serde_json::from_value(v).map_err(|e| refuse(GltfError::Json(e.to_string())))
    };
    if let Some(v) = super::checks::prepare(value) {
        return from_value(v);
    }
    match serde_json::from_slice(json) {
        Ok(root) => Ok(root),
        Err(e) if e.to_string().starts_with("duplicate field") => from_value(value.clone()),
        Err(e) => Err(refuse(GltfError::Json(e.to_string()))),
    }
}

/// The gltf crate's error on one line, without its own "invalid glTF:" prefix.
fn gltf_error(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Validation(errors) => {
            let mut msg = match errors.first() {
                Some((path, err)) => format!("{path}: {err}"),
                None => "validation failed".into(),
            };
            if errors.len() > 1 {
                msg.push_str(&format!(" (and {} more problems)", errors.len() - 1));
            }
            msg
        }
        other => other.to_string(),
    }
}

fn percent_decode(s: &str) -> Result<String> {
    let escape = || refuse(GltfError::UriEscape { uri: s.into() });
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = s.get(i + 1..i + 3).ok_or_else(escape)?;
            out.push(u8::from_str_radix(hex, 16).map_err(|_| escape())?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| refuse(GltfError::UriNotUtf8 { uri: s.into() }))
}

/// A relative URI that stays inside `dir`, or an error saying why not.
fn safe_relative(dir: &Path, uri: &str) -> Result<PathBuf> {
    let decoded = percent_decode(uri)?;
    let scheme = decoded.split_once(':').map(|(s, _)| s);
    if scheme.is_some_and(|s| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
    }) {
        return Err(refuse(GltfError::UriScheme { uri: uri.into() }));
    }
    let rel = Path::new(&decoded);
    if decoded.contains('\\')
        || rel.is_absolute()
        || rel
            .components()
            .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir))
    {
        return Err(refuse(GltfError::UriLeavesFolder { uri: uri.into() }));
    }
    Ok(dir.join(rel))
}

/// External buffer `index` at `uri` under `dir`, read within what is left
/// of the input limit after `used` bytes (the file and earlier buffers).
fn external_buffer(
    index: usize,
    dir: Option<&Path>,
    uri: &str,
    limits: &Limits,
    used: u64,
) -> Result<Vec<u8>> {
    let dir = dir.ok_or_else(|| {
        refuse(GltfError::ExternalWithoutFolder {
            buffer: index,
            uri: uri.into(),
        })
    })?;
    let path = safe_relative(dir, uri)?;
    let left = Limits {
        input_bytes: limits.input_bytes.saturating_sub(used),
        ..*limits
    };
    let mb = limits.input_bytes >> 20;
    limits::read_input(&path, &left, None).map_err(|e| match e {
        Error::Invalid(_) => limits::exceeded(
            &format!(
                "buffer {index} ({}) takes the file and its buffers past {mb} MB",
                path.display()
            ),
            format!("{mb} MB for a file and its buffers together"),
            "INPUT_MB",
        ),
        e => refuse(GltfError::BufferFile {
            buffer: index,
            path: path.clone(),
            cause: io_cause(e),
        }),
    })
}

/// Every buffer's bytes; a `.gltf` and its external buffers together stay
/// within the input limit, counting the file's own `file_bytes`. A meshopt
/// fallback buffer has none.
fn resolve_buffers<'a>(
    doc: &'a gltf::Gltf,
    base_dir: Option<&Path>,
    limits: &Limits,
    file_bytes: usize,
    compression: &compressed::Plan,
) -> Result<Vec<Cow<'a, [u8]>>> {
    let mut out = Vec::new();
    let mut used = file_bytes as u64;
    for buf in doc.buffers() {
        if compression.is_fallback(buf.index()) {
            out.push(Cow::Borrowed(&[][..]));
            continue;
        }
        let data: Cow<[u8]> = match buf.source() {
            gltf::buffer::Source::Bin => Cow::Borrowed(doc.blob.as_deref().ok_or_else(|| {
                refuse(GltfError::MissingBin {
                    buffer: buf.index(),
                })
            })?),
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                let (head, payload) = uri.split_once(',').ok_or_else(|| {
                    refuse(GltfError::DataUri {
                        buffer: buf.index(),
                    })
                })?;
                if !head.ends_with(";base64") {
                    return Err(refuse(GltfError::DataUriNotBase64 {
                        buffer: buf.index(),
                    }));
                }
                Cow::Owned(
                    base64::engine::general_purpose::STANDARD
                        .decode(payload.trim())
                        .map_err(|e| {
                            refuse(GltfError::Base64 {
                                buffer: buf.index(),
                                error: e.to_string(),
                            })
                        })?,
                )
            }
            gltf::buffer::Source::Uri(uri) => {
                let data = external_buffer(buf.index(), base_dir, uri, limits, used)?;
                used += data.len() as u64;
                Cow::Owned(data)
            }
        };
        if data.len() < buf.length() {
            return Err(refuse(GltfError::BufferLength {
                buffer: buf.index(),
                expected: buf.length(),
                actual: data.len(),
            }));
        }
        out.push(data);
    }
    Ok(out)
}

/// Where and how elements sit in a buffer view.
#[derive(Clone, Copy)]
struct Layout {
    offset: usize,
    count: usize,
    width: usize,
    t: DataType,
    normalized: bool,
}

struct Loader<'a> {
    doc: &'a gltf::Gltf,
    buffers: &'a [Cow<'a, [u8]>],
    warnings: Vec<String>,
    limits: Limits,
}

/// An error reading an external buffer, without the path the message
/// already names.
fn io_cause(e: Error) -> String {
    match e {
        Error::Io { err, .. } => err.to_string(),
        other => other.to_string(),
    }
}

fn component_size(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

fn read_component(t: DataType, normalized: bool, b: &[u8]) -> f32 {
    match (t, normalized) {
        (DataType::F32, _) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        (DataType::U8, false) => f32::from(b[0]),
        (DataType::U8, true) => f32::from(b[0]) / 255.0,
        (DataType::I8, false) => f32::from(b[0] as i8),
        (DataType::I8, true) => (f32::from(b[0] as i8) / 127.0).max(-1.0),
        (DataType::U16, false) => f32::from(u16::from_le_bytes([b[0], b[1]])),
        (DataType::U16, true) => f32::from(u16::from_le_bytes([b[0], b[1]])) / 65535.0,
        (DataType::I16, false) => f32::from(i16::from_le_bytes([b[0], b[1]])),
        (DataType::I16, true) => (f32::from(i16::from_le_bytes([b[0], b[1]])) / 32767.0).max(-1.0),
        (DataType::U32, _) => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
    }
}

/// Components per element of an accessor, refusing an unexpected type and MAT2/MAT3.
fn accessor_width(what: &str, acc: &gltf::Accessor, expect: &[Dimensions]) -> Result<usize> {
    if !expect.contains(&acc.dimensions()) {
        return Err(refuse(GltfError::AccessorType {
            what: what.to_string(),
            found: format!("{:?}", acc.dimensions()),
            expected: format!("{expect:?}"),
        }));
    }
    if matches!(acc.dimensions(), Dimensions::Mat2 | Dimensions::Mat3) {
        return Err(refuse(GltfError::MatrixAccessor {
            what: what.to_string(),
        }));
    }
    Ok(acc.dimensions().multiplicity())
}

/// A mesh's vertex data gathered across its primitives, before welding.
#[derive(Default)]
struct Gathered {
    positions: Vec<Vec3>,
    influences: Vec<Influence>,
    skinned: bool,
    targets: Vec<Vec<Vec3>>,
    triangles: Vec<[u32; 3]>,
}

impl Gathered {
    /// Welds coincident vertices, then closes what is still open.
    fn into_mesh(self, name: String, default_weights: Vec<f32>) -> Mesh {
        let Gathered {
            positions,
            influences,
            skinned,
            targets,
            triangles,
        } = self;
        let input_vertices = positions.len();
        let (reps, remap) = weld(&positions);
        let mut tris: Vec<[u32; 3]> = triangles
            .iter()
            .map(|t| t.map(|i| remap[i as usize]))
            .collect();
        let repair = close(input_vertices, reps.len(), &mut tris);
        Mesh {
            name,
            positions: reps.iter().map(|&i| positions[i]).collect(),
            influences: if skinned {
                reps.iter().map(|&i| influences[i]).collect()
            } else {
                Vec::new()
            },
            targets: targets
                .iter()
                .map(|t| reps.iter().map(|&i| t[i]).collect())
                .collect(),
            default_weights,
            triangles: tris,
            repair,
        }
    }
}

impl Loader<'_> {
    /// The bytes of a buffer view, range-checked.
    fn view_bytes(&self, view: &gltf::buffer::View) -> Result<&[u8]> {
        let buf = &self.buffers[view.buffer().index()];
        let end = view.offset().checked_add(view.length());
        match end {
            Some(end) if end <= buf.len() => Ok(&buf[view.offset()..end]),
            _ => Err(refuse(GltfError::ViewPastBuffer {
                view: view.index(),
                offset: view.offset(),
                length: view.length(),
                buffer: view.buffer().index(),
                buffer_length: buf.len(),
            })),
        }
    }

    /// Reads `layout.count` elements of `layout.width` components in a view.
    fn read_elements(
        &self,
        what: &str,
        view: &gltf::buffer::View,
        layout: Layout,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        let Layout {
            offset,
            count,
            width,
            t,
            normalized,
        } = layout;
        let bytes = self.view_bytes(view)?;
        let csize = component_size(t);
        let elem = csize * width;
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(refuse(GltfError::Stride {
                what: what.to_string(),
                stride,
                element: elem,
            }));
        }
        if count == 0 {
            return Ok(());
        }
        let need = offset
            .checked_add((count - 1).saturating_mul(stride))
            .and_then(|x| x.checked_add(elem));
        if need.is_none_or(|n| n > bytes.len()) {
            return Err(refuse(GltfError::AccessorPastView {
                what: what.to_string(),
                count,
                element: elem,
                offset,
                stride,
                view: view.index(),
                view_length: bytes.len(),
            }));
        }
        out.reserve(count * width);
        for i in 0..count {
            let base = offset + i * stride;
            for c in 0..width {
                let at = base + c * csize;
                out.push(read_component(t, normalized, &bytes[at..at + csize]));
            }
        }
        Ok(())
    }

    /// All components of an accessor as f32 (`count * width` values), sparse applied.
    fn floats(&self, acc: &gltf::Accessor, expect: &[Dimensions]) -> Result<(Vec<f32>, usize)> {
        let what = format!("accessor {}", acc.index());
        let width = accessor_width(&what, acc, expect)?;
        let mut out = self.dense(&what, acc, width)?;
        if let Some(sparse) = acc.sparse() {
            self.apply_sparse(&what, acc, &sparse, width, &mut out)?;
        }
        if let Some(p) = out.iter().position(|v| !v.is_finite()) {
            return Err(refuse(GltfError::NotFinite {
                what: what.to_string(),
                element: p / width,
                value: out[p],
            }));
        }
        Ok((out, width))
    }

    /// The accessor's own (non-sparse) values: read from its view, or zeros
    /// without one (at most [`MAX_ZERO_ELEMENTS`]).
    fn dense(&self, what: &str, acc: &gltf::Accessor, width: usize) -> Result<Vec<f32>> {
        let count = acc.count();
        let mut out = Vec::new();
        match acc.view() {
            Some(view) => self.read_elements(
                what,
                &view,
                Layout {
                    offset: acc.offset(),
                    count,
                    width,
                    t: acc.data_type(),
                    normalized: acc.normalized(),
                },
                &mut out,
            )?,
            None => {
                // Nothing in the file backs these zeros: bound them before
                // allocating.
                if count > MAX_ZERO_ELEMENTS {
                    return Err(refuse(GltfError::TooManyZeros {
                        what: what.to_string(),
                        count,
                        most: MAX_ZERO_ELEMENTS,
                    }));
                }
                out.resize(count * width, 0.0)
            }
        }
        if out.len() != count * width {
            return Err(refuse(GltfError::ValueCount {
                what: what.to_string(),
                read: out.len(),
                expected: count * width,
            }));
        }
        Ok(out)
    }

    /// Overwrites the elements a sparse accessor names with its substitute values.
    fn apply_sparse(
        &self,
        what: &str,
        acc: &gltf::Accessor,
        sparse: &gltf::accessor::sparse::Sparse,
        width: usize,
        out: &mut [f32],
    ) -> Result<()> {
        let count = acc.count();
        let n = sparse.count();
        let idx_type = match sparse.indices().index_type() {
            gltf::accessor::sparse::IndexType::U8 => DataType::U8,
            gltf::accessor::sparse::IndexType::U16 => DataType::U16,
            gltf::accessor::sparse::IndexType::U32 => DataType::U32,
        };
        let mut idx = Vec::new();
        self.read_elements(
            what,
            &sparse.indices().view(),
            Layout {
                offset: sparse.indices().offset(),
                count: n,
                width: 1,
                t: idx_type,
                normalized: false,
            },
            &mut idx,
        )?;
        let mut vals = Vec::new();
        self.read_elements(
            what,
            &sparse.values().view(),
            Layout {
                offset: sparse.values().offset(),
                count: n,
                width,
                t: acc.data_type(),
                normalized: acc.normalized(),
            },
            &mut vals,
        )?;
        for (k, &i) in idx.iter().enumerate() {
            let i = i as usize;
            if i >= count {
                return Err(refuse(GltfError::SparseIndex {
                    what: what.to_string(),
                    index: i,
                    count,
                }));
            }
            out[i * width..(i + 1) * width].copy_from_slice(&vals[k * width..(k + 1) * width]);
        }
        Ok(())
    }

    fn indices(&self, acc: &gltf::Accessor, vertices: usize) -> Result<Vec<u32>> {
        if !matches!(
            acc.data_type(),
            DataType::U8 | DataType::U16 | DataType::U32
        ) || acc.dimensions() != Dimensions::Scalar
        {
            return Err(refuse(GltfError::IndexType {
                accessor: acc.index(),
                component: format!("{:?}", acc.data_type()),
                dimensions: format!("{:?}", acc.dimensions()),
            }));
        }
        let view = acc.view().ok_or_else(|| {
            refuse(GltfError::IndicesWithoutView {
                accessor: acc.index(),
            })
        })?;
        let bytes = self.view_bytes(&view)?;
        let csize = component_size(acc.data_type());
        let stride = view.stride().unwrap_or(csize);
        let count = acc.count();
        let end = (count.saturating_sub(1))
            .saturating_mul(stride)
            .saturating_add(csize)
            .saturating_add(acc.offset());
        if count > 0 && end > bytes.len() {
            return Err(refuse(GltfError::IndicesPastView {
                accessor: acc.index(),
                count,
                view: view.index(),
                view_length: bytes.len(),
            }));
        }
        let mut out = Vec::with_capacity(count);
        for i in 0..count {
            let at = acc.offset() + i * stride;
            let b = &bytes[at..at + csize];
            // U8, U16 or U32 (checked above): the size says which.
            let v = match b {
                [x] => u32::from(*x),
                [x, y] => u32::from(u16::from_le_bytes([*x, *y])),
                _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            };
            if v as usize >= vertices {
                return Err(refuse(GltfError::IndexOutOfRange {
                    accessor: acc.index(),
                    index: v,
                    vertices,
                }));
            }
            out.push(v);
        }
        Ok(out)
    }

    /// "glTF 2.0", with the geometry extensions futurist decoded for it.
    fn format(&self) -> String {
        let decoded: Vec<&str> = DECODED
            .iter()
            .copied()
            .filter(|e| self.doc.extensions_used().any(|u| u == *e))
            .collect();
        if decoded.is_empty() {
            "glTF 2.0".into()
        } else {
            format!("glTF 2.0 ({})", decoded.join(", "))
        }
    }

    fn scene(mut self) -> Result<Scene> {
        let nodes = self.nodes()?;
        let roots: Vec<usize> = match self
            .doc
            .default_scene()
            .or_else(|| self.doc.scenes().next())
        {
            Some(s) => s.nodes().map(|n| n.index()).collect(),
            None => (0..nodes.len())
                .filter(|&i| nodes[i].parent.is_none())
                .collect(),
        };
        // Parts in depth-first scene order.
        let mut parts = Vec::new();
        let mut stack: Vec<usize> = roots.iter().rev().copied().collect();
        let mut mesh_slot: HashMap<usize, usize> = HashMap::new();
        let mut meshes = Vec::new();
        let mut triangles = 0usize;
        while let Some(i) = stack.pop() {
            let n = self.doc.nodes().nth(i).expect("validated node index");
            stack.extend(
                n.children()
                    .map(|c| c.index())
                    .collect::<Vec<_>>()
                    .into_iter()
                    .rev(),
            );
            let Some(m) = n.mesh() else { continue };
            let slot = match mesh_slot.get(&m.index()) {
                Some(&s) => s,
                None => {
                    let mesh = self.mesh(&m)?;
                    if mesh.triangles.is_empty() {
                        self.warnings
                            .push(format!("mesh '{}' has no triangles; skipped", mesh.name));
                        continue;
                    }
                    meshes.push(mesh);
                    mesh_slot.insert(m.index(), meshes.len() - 1);
                    meshes.len() - 1
                }
            };
            parts.push(Part {
                name: n
                    .name()
                    .map(display_name)
                    .unwrap_or_else(|| meshes[slot].name.clone()),
                node: i,
                mesh: slot,
                skin: n.skin().map(|s| s.index()),
                span: None,
            });
            // Instances count: each is posed and rasterised.
            triangles = triangles.saturating_add(meshes[slot].solid_triangle_count());
            limits::check_count(
                triangles,
                self.limits.triangles,
                "triangles in the scene's parts (or more)",
                "TRIANGLES",
            )?;
        }
        let skins = self.skins(nodes.len())?;
        check_joints(&parts, &meshes, &skins)?;
        let clips = self.clips(&nodes, &meshes, &parts)?;
        let format = self.format();
        Ok(Scene {
            nodes,
            meshes,
            skins,
            parts,
            clips,
            warnings: self.warnings,
            source: super::Source {
                format,
                converted: Vec::new(),
            },
        })
    }

    fn nodes(&self) -> Result<Vec<Node>> {
        let mut nodes: Vec<Node> = self
            .doc
            .nodes()
            .map(|n| {
                let (t, r, s) = n.transform().decomposed();
                Node {
                    name: n
                        .name()
                        .map(display_name)
                        .unwrap_or_else(|| format!("node{}", n.index())),
                    translation: Vec3::from(t),
                    rotation: Quat::from_array(r).normalize(),
                    scale: Vec3::from(s),
                    parent: None,
                    children: n.children().map(|c| c.index()).collect(),
                    weights: n.weights().map(<[f32]>::to_vec),
                }
            })
            .collect();
        for (i, n) in nodes.iter().enumerate() {
            let vals = n
                .translation
                .to_array()
                .into_iter()
                .chain(n.rotation.to_array())
                .chain(n.scale.to_array());
            if vals.into_iter().any(|v| !v.is_finite()) {
                return Err(refuse(GltfError::NodeTransform {
                    node: i,
                    name: n.name.clone(),
                }));
            }
        }
        link_parents(&mut nodes, self.limits.depth)?;
        Ok(nodes)
    }

    fn mesh(&mut self, m: &gltf::Mesh) -> Result<Mesh> {
        let name = m
            .name()
            .map(display_name)
            .unwrap_or_else(|| format!("mesh{}", m.index()));
        let mut gathered = Gathered::default();
        for prim in m.primitives() {
            self.primitive(&name, &prim, &mut gathered)?;
        }
        let default_weights = m
            .weights()
            .map(<[f32]>::to_vec)
            .unwrap_or_else(|| vec![0.0; gathered.targets.len()]);
        if default_weights.iter().any(|w| !w.is_finite()) {
            return Err(refuse(GltfError::DefaultWeights { mesh: name }));
        }
        Ok(gathered.into_mesh(name, default_weights))
    }

    /// Appends one primitive's vertices, triangles, skin influences and morph
    /// deltas; a primitive that is not triangles is skipped with a warning.
    fn primitive(&mut self, name: &str, prim: &gltf::Primitive, into: &mut Gathered) -> Result<()> {
        let mode = prim.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            self.warnings.push(format!(
                "mesh '{name}' primitive {}: mode {mode:?} is not triangles; skipped",
                prim.index()
            ));
            return Ok(());
        }
        let pos_acc = prim.get(&gltf::Semantic::Positions).ok_or_else(|| {
            refuse(GltfError::NoPosition {
                mesh: name.into(),
                primitive: prim.index(),
            })
        })?;
        let (pos, _) = self.floats(&pos_acc, &[Dimensions::Vec3])?;
        let n = pos.len() / 3;
        let base = into.positions.len() as u32;
        into.positions
            .extend(pos.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])));
        let idx = match prim.indices() {
            Some(acc) => self.indices(&acc, n)?,
            None => (0..n as u32).collect(),
        };
        let tri_list = strip_fan_to_list(mode, &idx);
        into.triangles
            .extend(tri_list.into_iter().map(|t| t.map(|i| i + base)));
        let (inf, skinned) = self.influences(name, prim, n)?;
        into.skinned |= skinned;
        into.influences.extend(inf);
        self.morph_deltas(name, prim, n, base as usize, &mut into.targets)
    }

    /// Skin influences of a primitive's `n` vertices (JOINTS_0/WEIGHTS_0, and
    /// _1 when present), weights normalised; `true` when it has any such set.
    fn influences(
        &self,
        name: &str,
        prim: &gltf::Primitive,
        n: usize,
    ) -> Result<(Vec<Influence>, bool)> {
        let mut inf = vec![Influence::default(); n];
        let mut skinned = false;
        for set in 0..2u32 {
            let (Some(ja), Some(wa)) = (
                prim.get(&gltf::Semantic::Joints(set)),
                prim.get(&gltf::Semantic::Weights(set)),
            ) else {
                continue;
            };
            skinned = true;
            let (j, _) = self.floats(&ja, &[Dimensions::Vec4])?;
            let (w, _) = self.floats(&wa, &[Dimensions::Vec4])?;
            if j.len() != n * 4 || w.len() != n * 4 {
                return Err(refuse(GltfError::SkinVertices {
                    mesh: name.into(),
                    primitive: prim.index(),
                    set,
                    joints: j.len() / 4,
                    weights: w.len() / 4,
                    vertices: n,
                }));
            }
            for v in 0..n {
                for k in 0..4 {
                    let weight = w[v * 4 + k];
                    if weight > 0.0 {
                        let slot = &mut inf[v];
                        let c = slot.count as usize;
                        slot.joints[c] = j[v * 4 + k] as u16;
                        slot.weights[c] = weight;
                        slot.count += 1;
                    }
                }
            }
        }
        for slot in &mut inf {
            let sum: f32 = slot.weights[..slot.count as usize].iter().sum();
            if sum > 0.0 {
                slot.weights.iter_mut().for_each(|w| *w /= sum);
            }
        }
        Ok((inf, skinned))
    }

    /// Appends a primitive's morph target POSITION deltas (zeros for a target
    /// without them) to `targets`; the first primitive with targets starts
    /// them at zero for the `base` vertices before it.
    fn morph_deltas(
        &self,
        name: &str,
        prim: &gltf::Primitive,
        n: usize,
        base: usize,
        targets: &mut Vec<Vec<Vec3>>,
    ) -> Result<()> {
        let prim_targets: Vec<_> = prim.morph_targets().collect();
        if targets.is_empty() && !prim_targets.is_empty() {
            *targets = vec![vec![Vec3::ZERO; base]; prim_targets.len()];
        }
        if prim_targets.len() != targets.len() {
            return Err(refuse(GltfError::MorphTargetCounts {
                mesh: name.into(),
                first: targets.len(),
                other: prim_targets.len(),
            }));
        }
        for (k, t) in prim_targets.iter().enumerate() {
            match t.positions() {
                Some(acc) => {
                    let (d, _) = self.floats(&acc, &[Dimensions::Vec3])?;
                    if d.len() != n * 3 {
                        return Err(refuse(GltfError::MorphDeltas {
                            mesh: name.into(),
                            target: k,
                            deltas: d.len() / 3,
                            vertices: n,
                        }));
                    }
                    targets[k].extend(d.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])));
                }
                None => targets[k].extend(std::iter::repeat_n(Vec3::ZERO, n)),
            }
        }
        Ok(())
    }

    fn skins(&self, node_count: usize) -> Result<Vec<Skin>> {
        let mut skins = Vec::new();
        for s in self.doc.skins() {
            let joints: Vec<usize> = s.joints().map(|j| j.index()).collect();
            if let Some(&j) = joints.iter().find(|&&j| j >= node_count) {
                return Err(refuse(GltfError::SkinNode {
                    skin: s.index(),
                    node: j,
                }));
            }
            let inverse_bind = match s.inverse_bind_matrices() {
                Some(acc) => {
                    let (m, _) = self.floats(&acc, &[Dimensions::Mat4])?;
                    if m.len() != joints.len() * 16 {
                        return Err(refuse(GltfError::InverseBindMatrices {
                            skin: s.index(),
                            matrices: m.len() / 16,
                            joints: joints.len(),
                        }));
                    }
                    m.chunks_exact(16).map(Mat4::from_cols_slice).collect()
                }
                None => vec![Mat4::IDENTITY; joints.len()],
            };
            skins.push(Skin {
                joints,
                inverse_bind,
            });
        }
        Ok(skins)
    }

    fn clips(&mut self, nodes: &[Node], meshes: &[Mesh], parts: &[Part]) -> Result<Vec<Clip>> {
        let mut clips = Vec::new();
        let mut keys = 0usize;
        for anim in self.doc.animations() {
            let name = anim
                .name()
                .map(display_name)
                .unwrap_or_else(|| format!("clip{}", anim.index()));
            let mut channels = Vec::new();
            for ch in anim.channels() {
                if let Some(c) = self.channel(&name, &ch, nodes.len(), meshes, parts)? {
                    keys = keys.saturating_add(c.times.len());
                    limits::check_count(
                        keys,
                        self.limits.keyframes,
                        "keyframes (or more)",
                        "KEYFRAMES",
                    )?;
                    channels.push(c);
                }
            }
            let (start, end) = span(&channels);
            clips.push(Clip {
                name,
                channels,
                start,
                end,
            });
        }
        Ok(clips)
    }

    /// One animation channel of clip `name`, checked against its keys; `None`
    /// (with a warning) for a weights channel on a node without morph targets.
    fn channel(
        &mut self,
        name: &str,
        ch: &gltf::animation::Channel,
        node_count: usize,
        meshes: &[Mesh],
        parts: &[Part],
    ) -> Result<Option<Channel>> {
        let node = ch.target().node().index();
        if node >= node_count {
            return Err(refuse(GltfError::ChannelNode {
                clip: name.to_string(),
                node,
            }));
        }
        let sampler = ch.sampler();
        let times = self.key_times(name, &sampler)?;
        let property = property_of(ch.target().property());
        let interpolation = interpolation_of(sampler.interpolation());
        let dims: &[Dimensions] = match property {
            Property::Rotation => &[Dimensions::Vec4],
            Property::Weights => &[Dimensions::Scalar],
            _ => &[Dimensions::Vec3],
        };
        let (values, width0) = self.floats(&sampler.output(), dims)?;
        let per_key = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        let width = match property {
            Property::Weights => {
                let Some(targets) = morph_count(meshes, parts, node).filter(|&t| t > 0) else {
                    self.warnings.push(format!(
                        "clip '{name}': weights channel on node {node}, which has no morph targets; ignored"
                    ));
                    return Ok(None);
                };
                targets
            }
            _ => width0,
        };
        if values.len() != times.len() * per_key * width {
            return Err(refuse(GltfError::KeyValues {
                clip: name.into(),
                node,
                property: format!("{property:?}"),
                values: values.len(),
                keys: times.len(),
                expected: times.len() * per_key * width,
            }));
        }
        Ok(Some(Channel {
            node,
            property,
            interpolation,
            times,
            values,
            width,
        }))
    }

    /// A sampler's key times: at least one, strictly increasing.
    fn key_times(&self, name: &str, sampler: &gltf::animation::Sampler) -> Result<Vec<f32>> {
        let (times, _) = self.floats(&sampler.input(), &[Dimensions::Scalar])?;
        if times.is_empty() {
            return Err(refuse(GltfError::NoKeys { clip: name.into() }));
        }
        if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(refuse(GltfError::KeyTimes {
                clip: name.into(),
                key: k + 1,
                time: times[k + 1],
                previous: times[k],
            }));
        }
        Ok(times)
    }
}

/// Sets every node's parent, refusing a node with two parents, a cycle, or a
/// hierarchy more than `max_depth` levels deep. Linear in the node count:
/// each node's depth is found once, from the nearest ancestor already known.
fn link_parents(nodes: &mut [Node], max_depth: usize) -> Result<()> {
    for i in 0..nodes.len() {
        for c in nodes[i].children.clone() {
            if let Some(p) = nodes[c].parent {
                return Err(refuse(GltfError::TwoParents {
                    node: c,
                    first: p,
                    second: i,
                }));
            }
            nodes[c].parent = Some(i);
        }
    }
    // Levels from the root (a root is 1); 0 not known yet.
    const ON_WALK: usize = usize::MAX;
    let mut depth = vec![0usize; nodes.len()];
    let mut walk = Vec::new();
    for start in 0..nodes.len() {
        let (mut cur, mut base) = (start, 0);
        loop {
            match depth[cur] {
                0 => {
                    depth[cur] = ON_WALK;
                    walk.push(cur);
                    match nodes[cur].parent {
                        Some(p) => cur = p,
                        None => break,
                    }
                }
                ON_WALK => {
                    return Err(refuse(GltfError::Cycle { node: cur }));
                }
                known => {
                    base = known;
                    break;
                }
            }
        }
        for (k, &n) in walk.iter().rev().enumerate() {
            depth[n] = base + k + 1;
        }
        walk.clear();
        if depth[start] > max_depth {
            return Err(limits::exceeded(
                &format!("node {start} is {} levels deep", depth[start]),
                format!("{max_depth} levels"),
                "DEPTH",
            ));
        }
    }
    Ok(())
}

/// Every skinned part's mesh uses only joints its skin has.
fn check_joints(parts: &[Part], meshes: &[Mesh], skins: &[Skin]) -> Result<()> {
    for p in parts {
        let Some(si) = p.skin else { continue };
        let joints = skins[si].joints.len();
        let mesh = &meshes[p.mesh];
        let max = mesh
            .influences
            .iter()
            .flat_map(|inf| inf.joints[..inf.count as usize].iter().copied())
            .max();
        if let Some(j) = max
            && j as usize >= joints
        {
            return Err(refuse(GltfError::JointOutOfRange {
                mesh: mesh.name.clone(),
                joint: j as usize,
                skin: si,
                joints,
            }));
        }
    }
    Ok(())
}

/// Morph target count of the mesh on `node`, if a part puts one there.
fn morph_count(meshes: &[Mesh], parts: &[Part], node: usize) -> Option<usize> {
    parts
        .iter()
        .find(|p| p.node == node)
        .map(|p| meshes[p.mesh].targets.len())
}

fn property_of(p: gltf::animation::Property) -> Property {
    match p {
        gltf::animation::Property::Translation => Property::Translation,
        gltf::animation::Property::Rotation => Property::Rotation,
        gltf::animation::Property::Scale => Property::Scale,
        gltf::animation::Property::MorphTargetWeights => Property::Weights,
    }
}

fn interpolation_of(i: gltf::animation::Interpolation) -> Interpolation {
    match i {
        gltf::animation::Interpolation::Step => Interpolation::Step,
        gltf::animation::Interpolation::Linear => Interpolation::Linear,
        gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
    }
}

/// First and last key time over a clip's channels; `(0, 0)` without channels.
fn span(channels: &[Channel]) -> (f32, f32) {
    if channels.is_empty() {
        return (0.0, 0.0);
    }
    let start = channels
        .iter()
        .map(|c| c.times[0])
        .fold(f32::INFINITY, f32::min);
    let end = channels
        .iter()
        .map(|c| *c.times.last().unwrap_or(&0.0))
        .fold(f32::NEG_INFINITY, f32::max);
    (start, end)
}

fn strip_fan_to_list(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => (2..idx.len())
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i - 2], idx[i - 1], idx[i]]
                } else {
                    [idx[i - 1], idx[i - 2], idx[i]]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..idx.len())
            .map(|i| [idx[0], idx[i - 1], idx[i]])
            .collect(),
        _ => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    }
}

/// A name from the file as futurist shows it everywhere (summaries,
/// warnings, errors, reports): control characters escaped, so that a name
/// cannot drive the terminal, and at most 120 characters.
pub fn display_name(s: &str) -> String {
    let mut out = String::new();
    for (k, c) in s.chars().enumerate() {
        if k == 120 {
            out.push('…');
            break;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uris_stay_in_the_folder() {
        let d = Path::new("/models");
        assert_eq!(
            safe_relative(d, "a%20b.bin").unwrap(),
            Path::new("/models/a b.bin")
        );
        assert_eq!(
            safe_relative(d, "sub/./x.bin").unwrap(),
            Path::new("/models/sub/./x.bin")
        );
        for evil in [
            "../x.bin",
            "/etc/passwd",
            "sub/../../x",
            "file:///etc/passwd",
            "http://h/x.bin",
            "%2e%2e/x",
            "a\\..\\b",
        ] {
            assert!(safe_relative(d, evil).is_err(), "{evil} accepted");
        }
    }

    /// Refusals carry their values, and say them as before.
    #[test]
    fn refusals_carry_their_values() {
        let gltf = |e: Error| match e {
            Error::Gltf { error, .. } => error,
            e => panic!("{e}"),
        };
        let e = gltf(safe_relative(Path::new("/m"), "../x.bin").unwrap_err());
        assert_eq!(
            e,
            GltfError::UriLeavesFolder {
                uri: "../x.bin".into()
            }
        );
        assert_eq!(
            gltf(percent_decode("a%zz").unwrap_err()),
            GltfError::UriEscape { uri: "a%zz".into() }
        );
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend(20u32.to_le_bytes());
        let e = gltf(load_slice(&glb, None).unwrap_err());
        assert_eq!(
            e,
            GltfError::GlbLength {
                declared: 20,
                actual: 12
            }
        );
        assert_eq!(
            e.to_string(),
            "truncated GLB: header declares 20 bytes, file has 12"
        );
        let json = br#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[3]}],"nodes":[{}]}"#;
        let e = gltf(load_slice(json, None).unwrap_err());
        assert!(
            matches!(
                &e,
                GltfError::IndexPastArray {
                    index: 3,
                    len: 1,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .ends_with("is 3, but there is only 1 node (index 0)"),
            "{e}"
        );
    }

    #[test]
    fn strips_and_fans_become_lists() {
        assert_eq!(
            strip_fan_to_list(Mode::TriangleStrip, &[0, 1, 2, 3]),
            vec![[0, 1, 2], [2, 1, 3]]
        );
        assert_eq!(
            strip_fan_to_list(Mode::TriangleFan, &[0, 1, 2, 3]),
            vec![[0, 1, 2], [0, 2, 3]]
        );
    }
}
