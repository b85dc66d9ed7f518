//! Mesh file formats printers and viewers use: binary STL, 3MF (unit
//! millimetre), OBJ, binary PLY, GLB (metres, +Y up, with normals and accessor
//! bounds). Writers are deterministic; readers weld bit-identical positions so
//! that what is checked is what a slicer sees.
//!
//! Colour ([`MeshFormat::coloured_bytes`], [`MeshFormat::parts_bytes`]):
//! every format but STL holds it. GLB stores `COLOR_0` as float RGB in
//! linear light (as glTF defines it; converted from and back to the same
//! 8-bit sRGB), 3MF a materials-extension colour group (optional, so readers
//! without the extension still load the geometry, with the base material's
//! colour), PLY `uchar red green blue`, OBJ the common `v x y z r g b`.
//! Several parts in one file: a 3MF object whose mesh holds every part,
//! with PrusaSlicer's volume ranges beside it (one object of N parts in
//! PrusaSlicer, and through its loader in OrcaSlicer and Bambu Studio), a
//! GLB node per part, OBJ `o` groups, and for PLY one mesh coloured by
//! part. Readers accept all of this: [`read_mesh`] reads past the colours,
//! [`read_mesh_coloured`] returns them per vertex (PLY, OBJ, 3MF colour
//! groups and base materials); [`read_mesh_parts`] gives a 3MF's parts one
//! by one (its objects, its components, or the volumes of
//! `Metadata/Slic3r_PE_model.config`). Limits: 3MF reading applies
//! build-item and component transforms but knows no other extension (beam
//! lattices, slices, textures).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::Vec3;

use super::TriMesh;
use crate::colour::palette::{hex_string, srgb_to_linear};
use crate::error::{Error, Result};
use crate::limits::Limits;

pub use crate::colour::palette::Rgb;

/// One solid of a multi-part output.
#[derive(Debug, Clone)]
pub struct Part<'a> {
    /// Its name in the file (3MF object, GLB node and material, OBJ group).
    pub name: String,
    /// The solid (print frame, millimetres, +Z up).
    pub mesh: &'a TriMesh,
    /// Its colour.
    pub colour: Rgb,
}

/// A mesh format, chosen by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshFormat {
    /// Binary STL (millimetres by convention).
    Stl,
    /// 3D Manufacturing Format, unit millimetre.
    ThreeMf,
    /// Wavefront OBJ.
    Obj,
    /// Stanford PLY, binary little-endian.
    Ply,
    /// Binary glTF, metres, +Y up.
    Glb,
}

/// Why colour cannot go into a format that holds none (STL), and what to
/// do instead.
pub const NO_COLOUR: &str = "STL holds no colour: write .3mf, .glb, .ply or .obj, or use `colour` bands N (one STL per band)";

impl MeshFormat {
    /// The format for a path's extension, if it is a mesh format.
    pub fn from_path(path: &Path) -> Option<Self> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "stl" => Some(Self::Stl),
            "3mf" => Some(Self::ThreeMf),
            "obj" => Some(Self::Obj),
            "ply" => Some(Self::Ply),
            "glb" => Some(Self::Glb),
            _ => None,
        }
    }

    /// File bytes of `mesh` (print frame, millimetres, +Z up).
    pub fn bytes(self, mesh: &TriMesh) -> Vec<u8> {
        match self {
            Self::Stl => stl_bytes(mesh),
            Self::ThreeMf => three_mf_bytes(mesh),
            Self::Obj => obj_bytes(mesh),
            Self::Ply => ply_bytes(mesh),
            Self::Glb => glb_bytes(mesh),
        }
    }

    /// Whether the format holds vertex colours (all but STL).
    pub fn holds_colour(self) -> bool {
        // What a format that cannot is told: [`NO_COLOUR`].
        self != Self::Stl
    }

    /// File bytes of `mesh` with one colour per vertex. `base` is the one
    /// colour for readers that ignore per-vertex colour (3MF's base
    /// material; the other formats have no such fallback and ignore it).
    /// GLB: `COLOR_0` (float RGB, linear light) and a white material so
    /// that it shows; PLY: `uchar red green blue` after `x y z`; OBJ:
    /// `v x y z r g b` (0..1, 6 decimals); 3MF: a materials-extension colour
    /// group (one `m:color` per distinct colour, per-vertex `p1 p2 p3`) and a
    /// core base material.
    ///
    /// # Errors
    /// STL (it holds no colour), or not one colour per vertex.
    pub fn coloured_bytes(self, mesh: &TriMesh, colours: &[Rgb], base: Rgb) -> Result<Vec<u8>> {
        if !self.holds_colour() {
            return Err(Error::Invalid(NO_COLOUR.into()));
        }
        if colours.len() != mesh.positions.len() {
            return Err(Error::Invalid(format!(
                "{} colours for a mesh of {} vertices: give one colour per vertex",
                colours.len(),
                mesh.positions.len()
            )));
        }
        Ok(match self {
            Self::Stl => unreachable!("refused above"),
            Self::ThreeMf => three_mf_coloured(mesh, colours, base),
            Self::Obj => obj_text(&[(None, mesh, Some(colours))]),
            Self::Ply => ply_with(mesh, Some(colours)),
            Self::Glb => glb_file(
                &[GlbMesh {
                    name: "sculpture",
                    mesh,
                    colours: Some(colours),
                    material: Some(0),
                }],
                &[glb_material("vertex colour", [1.0; 3])],
                None,
            ),
        })
    }

    /// Several solids in one file, each with its colour. GLB: a node per
    /// part under one root node, each with its mesh and a material of its
    /// colour; OBJ: an `o name` group per part, with vertex colours; PLY:
    /// one mesh, its vertices coloured by part.
    ///
    /// 3MF: one object (core 3MF) whose mesh holds the parts one after the
    /// other, each triangle coloured by its part's base material, and
    /// `Metadata/Slic3r_PE_model.config`, PrusaSlicer's own account of an
    /// object's parts: a `volume` per part with its range of triangles
    /// (`firstid`..=`lastid`) and its name. What each reader makes of it:
    /// - PrusaSlicer 2.5 (run: `--info`, `--export-3mf`, `--export-gcode`):
    ///   one object of `parts.len()` named parts in place; it drops the
    ///   object, not each part, onto the bed. It ignores the colours; the
    ///   user picks an extruder per part. (Components without this config,
    ///   the former output, gave an object per part, each dropped.)
    /// - OrcaSlicer and Bambu Studio (read in their source, not run): both
    ///   send a 3MF whose `Application` metadata contains "PrusaSlicer" and
    ///   that has no `3D/_rels/3dmodel.model.rels` to their copy of
    ///   PrusaSlicer's loader (`PrusaFileParser::check_3mf_from_prusa`), so
    ///   the same one object of parts, a filament per part; hence the
    ///   "PrusaSlicer-compatible" `Application`. Their own layout
    ///   (components in a production-extension model file, with
    ///   `Metadata/model_settings.config`) would cost PrusaSlicer the one
    ///   object, so it is not written.
    /// - lib3mf 2.5 (run): valid in strict mode, no warning; one mesh
    ///   object with per-triangle base materials (the config is a package
    ///   part it does not read).
    /// - [`read_mesh_parts`]: the parts again, split by the volume ranges.
    ///
    /// # Errors
    /// STL (write one STL per part, see [`band_paths`]), no parts, or for
    /// 3MF a part without triangles (a volume range cannot be empty).
    pub fn parts_bytes(self, parts: &[Part]) -> Result<Vec<u8>> {
        if self == Self::Stl {
            return Err(Error::Invalid(
                "STL holds one uncoloured solid: write one STL per part (see band_paths), or use .3mf, .glb, .ply or .obj".into(),
            ));
        }
        if parts.is_empty() {
            return Err(Error::Invalid("no parts to write".into()));
        }
        if self == Self::ThreeMf
            && let Some(p) = parts.iter().find(|p| p.mesh.triangles.is_empty())
        {
            return Err(Error::Invalid(format!(
                "part {:?} has no triangles: a 3MF part (a PrusaSlicer volume) needs at least one",
                p.name
            )));
        }
        let per_vertex: Vec<Vec<Rgb>> = parts
            .iter()
            .map(|p| vec![p.colour; p.mesh.positions.len()])
            .collect();
        Ok(match self {
            Self::Stl => unreachable!("refused above"),
            Self::ThreeMf => three_mf_parts(parts),
            Self::Obj => obj_text(
                &parts
                    .iter()
                    .zip(&per_vertex)
                    .map(|(p, c)| (Some(p.name.as_str()), p.mesh, Some(&c[..])))
                    .collect::<Vec<_>>(),
            ),
            Self::Ply => ply_with(&joined(parts), Some(&per_vertex.concat())),
            Self::Glb => {
                let meshes: Vec<GlbMesh> = parts
                    .iter()
                    .enumerate()
                    .map(|(k, p)| GlbMesh {
                        name: &p.name,
                        mesh: p.mesh,
                        colours: None,
                        material: Some(k),
                    })
                    .collect();
                let materials: Vec<serde_json::Value> = parts
                    .iter()
                    .map(|p| glb_material(&p.name, p.colour.map(srgb_to_linear)))
                    .collect();
                glb_file(&meshes, &materials, Some("sculpture"))
            }
        })
    }
}

/// The parts as one mesh: their vertices and triangles one part after the
/// other, in order.
fn joined(parts: &[Part]) -> TriMesh {
    let mut all = TriMesh::default();
    for p in parts {
        all.append(p.mesh);
    }
    all
}

/// `out_band1.stl`, `out_band2.stl`, … beside `path` for `n` parts: the
/// stem of `path`, `_band` and k from 1, and its extension.
pub fn band_paths(path: &Path, n: usize) -> Vec<PathBuf> {
    let stem = path.file_stem().unwrap_or_default();
    (1..=n)
        .map(|k| {
            let mut name = stem.to_os_string();
            name.push(format!("_band{k}"));
            if let Some(e) = path.extension() {
                name.push(".");
                name.push(e);
            }
            path.with_file_name(name)
        })
        .collect()
}

/// Positions, triangles and vertex colours (when every vertex has one) as
/// a reader found them, or what was wrong.
type Parsed = std::result::Result<(Vec<[f32; 3]>, Vec<[u32; 3]>, Option<Vec<Rgb>>), String>;

/// One mesh as a reader found it: a name, positions and triangles (indices
/// into this part's positions), and each triangle's corner colours when
/// every corner has one.
#[derive(Debug)]
struct RawPart {
    name: String,
    positions: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    colours: Option<Vec<[Rgb; 3]>>,
}

/// Per-vertex colours as per-corner colours of `triangles`; none when a
/// corner's vertex has none (an index out of range, refused later).
fn corner_colours(triangles: &[[u32; 3]], colours: Option<Vec<Rgb>>) -> Option<Vec<[Rgb; 3]>> {
    let colours = colours?;
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| colours.get(i as usize).copied());
            Some([a?, b?, c?])
        })
        .collect()
}

/// A colour channel of 0..1 as 8 bits; none when it is not a number.
fn unit_channel(v: f64) -> Option<u8> {
    v.is_finite()
        .then(|| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// Reads any supported mesh file (STL, 3MF, OBJ, PLY), welding
/// bit-identical positions the same way for every format (as a slicer
/// does): triangles that collapse are kept, so the check counts them. A 3MF
/// of several objects (or of components) gives all of them in one mesh.
/// The limits are [`Limits::from_env`]'s.
///
/// # Errors
/// Unknown extension, unreadable or malformed file, a [`Limits`] passed.
pub fn read_mesh(path: &Path) -> Result<TriMesh> {
    read_mesh_with(path, &Limits::from_env()?)
}

/// As [`read_mesh`], with the given limits: the file's size, what a 3MF
/// inflates to, and the triangles.
///
/// # Errors
/// As [`read_mesh`].
pub fn read_mesh_with(path: &Path, limits: &Limits) -> Result<TriMesh> {
    Ok(weld_parts(&read_parts(path, limits)?))
}

/// As [`read_mesh`], with one colour per vertex of the welded mesh when
/// the file gives every triangle corner a colour: PLY `red green blue`
/// (uchar, or float 0..1), OBJ `v x y z r g b` (0..1; a vertex without
/// them: no colours), 3MF triangle properties (`pid`, `p1 p2 p3`, or the
/// object's `pid`/`pindex`) into a materials-extension `colorgroup` or a
/// core `basematerials` group (its `displaycolor`), which covers the
/// PrusaSlicer multi-part layout of [`MeshFormat::parts_bytes`]. Any
/// other property (textures, composites) or a corner without one: no
/// colours. Colours are 8-bit sRGB (alpha dropped).
///
/// Welding merges corners of one position that may differ in colour (3MF
/// colours corners, not vertices; parts sharing a face share its
/// vertices): a welded vertex takes the colour of its first corner in
/// file order (triangle by triangle, `v1 v2 v3`).
///
/// # Errors
/// As [`read_mesh`]; colours never make a readable file an error.
pub fn read_mesh_coloured(path: &Path) -> Result<(TriMesh, Option<Vec<Rgb>>)> {
    let parts = read_parts(path, &Limits::from_env()?)?;
    let mesh = weld_parts(&parts);
    let colours = parts
        .iter()
        .map(|p| p.colours.as_deref())
        .collect::<Option<Vec<_>>>()
        .map(|per_part| {
            let mut out: Vec<Option<Rgb>> = vec![None; mesh.positions.len()];
            // The weld keeps every triangle, in order.
            for (t, c) in mesh.triangles.iter().zip(per_part.into_iter().flatten()) {
                for (&i, &c) in t.iter().zip(c) {
                    if let Some(slot) = out.get_mut(i as usize) {
                        slot.get_or_insert(c);
                    }
                }
            }
            // Every welded vertex is some triangle's corner.
            out.into_iter().map(Option::unwrap_or_default).collect()
        });
    Ok((mesh, colours))
}

/// The parts one after the other, welded as one mesh.
fn weld_parts(parts: &[RawPart]) -> TriMesh {
    if let [one] = parts {
        return TriMesh::weld(&one.positions, &one.triangles);
    }
    let (mut positions, mut triangles) = (Vec::new(), Vec::new());
    for p in parts {
        let at = positions.len() as u32;
        positions.extend_from_slice(&p.positions);
        triangles.extend(p.triangles.iter().map(|t| t.map(|i| i + at)));
    }
    TriMesh::weld(&positions, &triangles)
}

/// The solids of a mesh file, each welded as [`read_mesh`] welds: a 3MF
/// gives one entry per mesh object its build places (through components,
/// whose transforms are applied), named after the object (or `object ID`);
/// every other format one entry named after the file's stem.
///
/// # Errors
/// As [`read_mesh`].
pub fn read_mesh_parts(path: &Path) -> Result<Vec<(String, TriMesh)>> {
    Ok(read_parts(path, &Limits::from_env()?)?
        .into_iter()
        .map(|p| (p.name, TriMesh::weld(&p.positions, &p.triangles)))
        .collect())
}

/// The parts of a mesh file, their coordinates finite, their indices in
/// range and their triangles within `limits`.
fn read_parts(path: &Path, limits: &Limits) -> Result<Vec<RawPart>> {
    let bad = |m: String| Error::Invalid(format!("{}: {m}", path.display()));
    let format = MeshFormat::from_path(path)
        .ok_or_else(|| bad("unknown mesh format (use .stl, .3mf, .obj or .ply)".into()))?;
    let bytes = crate::limits::read_input(path, limits, None)?;
    let whole = |parsed: Parsed| {
        parsed.map(|(positions, triangles, colours)| {
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            vec![RawPart {
                name,
                colours: corner_colours(&triangles, colours),
                positions,
                triangles,
            }]
        })
    };
    let parts = match format {
        MeshFormat::Stl => whole(parse_stl(&bytes)),
        MeshFormat::ThreeMf => parse_3mf(&bytes, limits.inflated_bytes).and_then(|p| {
            if p.is_empty() {
                whole(Ok(Default::default()))
            } else {
                Ok(p)
            }
        }),
        MeshFormat::Obj => whole(parse_obj(&bytes)),
        MeshFormat::Ply => whole(parse_ply(&bytes)),
        MeshFormat::Glb => {
            return Err(bad(
                "reading GLB meshes back is not supported by check; use futurist inspect".into(),
            ));
        }
    }
    .map_err(bad)?;
    let several = parts.len() > 1;
    for part in &parts {
        let (positions, triangles) = (&part.positions, &part.triangles);
        // Which part, when there are several (3MF objects).
        let whose = if several {
            format!("object {:?}: ", part.name)
        } else {
            String::new()
        };
        if let Some(i) = positions
            .iter()
            .position(|p| p.iter().any(|c| !c.is_finite()))
        {
            let which = match format {
                MeshFormat::Stl => format!("facet {} corner {}", i / 3 + 1, i % 3 + 1),
                MeshFormat::Obj => format!("vertex {} (counting from 1, as OBJ faces do)", i + 1),
                _ => format!("vertex {i} (counting from 0, as its triangles do)"),
            };
            let [x, y, z] = positions[i];
            return Err(bad(format!(
                "{whose}{which} has a coordinate that is not a finite number ({x}, {y}, {z})"
            )));
        }
        if let Some(t) = triangles
            .iter()
            .find(|t| t.iter().any(|&i| i as usize >= positions.len()))
        {
            return Err(bad(format!(
                "{whose}face {t:?} refers past the {} vertices",
                positions.len()
            )));
        }
    }
    let total: usize = parts.iter().map(|p| p.triangles.len()).sum();
    crate::limits::check_count(total, limits.triangles, "triangles", "TRIANGLES")
        .map_err(|e| bad(e.to_string()))?;
    Ok(parts)
}

/// Binary STL bytes: a fixed 80-byte header, facet normals from the winding.
/// Deterministic: the same mesh gives the same bytes.
pub fn stl_bytes(mesh: &TriMesh) -> Vec<u8> {
    use rayon::prelude::*;
    let mut out = vec![0u8; 84 + mesh.triangles.len() * 50];
    let (header, facets) = out.split_at_mut(84);
    header[..80].fill(b' ');
    let tag = b"futurist binary STL, units: millimetres, +Z up";
    header[..tag.len()].copy_from_slice(tag);
    header[80..].copy_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    // Each facet's 50 bytes, in parallel (the attribute bytes stay 0).
    facets
        .par_chunks_mut(50)
        .zip(&mesh.triangles)
        .for_each(|(f, t)| {
            let [a, b, c] = t.map(|i| glam::Vec3::from(mesh.positions[i as usize]));
            let n = (b - a).cross(c - a).normalize_or_zero();
            for (v, at) in [n, a, b, c].into_iter().zip((0..48).step_by(12)) {
                for k in 0..3 {
                    f[at + 4 * k..at + 4 * k + 4].copy_from_slice(&v[k].to_le_bytes());
                }
            }
        });
    out
}

/// A binary or ASCII STL's corners, three per facet, as unwelded triangles.
fn parse_stl(bytes: &[u8]) -> Parsed {
    let bad = |m: String| m;
    let mut corners: Vec<[f32; 3]> = Vec::new();
    let binary_len = bytes
        .get(80..84)
        .map(|b| 84 + 50 * u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    if binary_len == Some(bytes.len()) {
        for f in bytes[84..].chunks_exact(50) {
            for v in 1..4 {
                let at = v * 12;
                let c = |k: usize| {
                    f32::from_le_bytes([
                        f[at + k * 4],
                        f[at + k * 4 + 1],
                        f[at + k * 4 + 2],
                        f[at + k * 4 + 3],
                    ])
                };
                corners.push([c(0), c(1), c(2)]);
            }
        }
    } else if bytes.starts_with(b"solid") && std::str::from_utf8(bytes).is_ok() {
        let text = std::str::from_utf8(bytes).expect("checked UTF-8");
        for line in text.lines() {
            let mut w = line.split_whitespace();
            if w.next() == Some("vertex") {
                let v: Vec<f32> = w
                    .map(str::parse)
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|e| bad(format!("bad vertex line {line:?}: {e}")))?;
                if v.len() != 3 {
                    return Err(bad(format!("bad vertex line {line:?}")));
                }
                corners.push([v[0], v[1], v[2]]);
            }
        }
        if !corners.len().is_multiple_of(3) {
            return Err(bad("ASCII STL facet without three vertices".into()));
        }
    } else {
        return Err(bad(match binary_len {
            Some(n) => format!(
                "not an STL: binary header says {n} bytes, file has {}",
                bytes.len()
            ),
            None => "not an STL: too short".into(),
        }));
    }
    let triangles = (0..corners.len() as u32 / 3)
        .map(|f| [3 * f, 3 * f + 1, 3 * f + 2])
        .collect();
    Ok((corners, triangles, None))
}

fn obj_bytes(mesh: &TriMesh) -> Vec<u8> {
    obj_text(&[(None, mesh, None)])
}

/// An OBJ group: its name (none: no `o` line), its mesh, its vertex colours.
type ObjPart<'a> = (Option<&'a str>, &'a TriMesh, Option<&'a [Rgb]>);

/// OBJ text of meshes, each under `o name` when it has one, with `v x y z r
/// g b` vertex colours when it has them.
fn obj_text(parts: &[ObjPart]) -> Vec<u8> {
    use std::fmt::Write;
    let (nv, nt) = parts.iter().fold((0, 0), |(v, t), p| {
        (v + p.1.positions.len(), t + p.1.triangles.len())
    });
    let mut s = String::with_capacity(nv * 60 + nt * 24);
    s.push_str("# futurist OBJ, units: millimetres, +Z up\n");
    let mut at = 1;
    for &(name, mesh, colours) in parts {
        if let Some(n) = name {
            let _ = writeln!(s, "o {}", one_line_name(n));
        }
        for (k, p) in mesh.positions.iter().enumerate() {
            let _ = write!(s, "v {} {} {}", p[0], p[1], p[2]);
            if let Some(c) = colours {
                let [r, g, b] = c[k].map(|v| f32::from(v) / 255.0);
                let _ = write!(s, " {r:.6} {g:.6} {b:.6}");
            }
            s.push('\n');
        }
        for t in &mesh.triangles {
            let _ = writeln!(s, "f {} {} {}", t[0] + at, t[1] + at, t[2] + at);
        }
        at += mesh.positions.len() as u32;
    }
    s.into_bytes()
}

/// A name on one line, for formats whose names end at the line's end:
/// control characters as `_`.
fn one_line_name(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_control() { '_' } else { c })
        .collect()
}

fn parse_obj(bytes: &[u8]) -> Parsed {
    let text = std::str::from_utf8(bytes).map_err(|_| "OBJ is not UTF-8 text".to_string())?;
    let (mut v, mut f) = (Vec::new(), Vec::new());
    // `v x y z r g b` colours, while every vertex so far has them.
    let mut colours = Some(Vec::new());
    for (n, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                let c: Vec<f32> = w
                    .by_ref()
                    .take(3)
                    .map(str::parse)
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|e| format!("line {}: {e}", n + 1))?;
                if c.len() != 3 {
                    return Err(format!("line {}: vertex needs x y z", n + 1));
                }
                v.push([c[0], c[1], c[2]]);
                let rgb: Vec<Option<u8>> = w
                    .map(|t| t.parse::<f64>().ok().and_then(unit_channel))
                    .collect();
                colours = colours.and_then(|mut all: Vec<Rgb>| {
                    let [Some(r), Some(g), Some(b)] = rgb[..] else {
                        return None;
                    };
                    all.push([r, g, b]);
                    Some(all)
                });
            }
            Some("f") => {
                let idx: Vec<u32> = w
                    .map(|tok| {
                        let i: i64 = tok
                            .split('/')
                            .next()
                            .unwrap_or("")
                            .parse()
                            .map_err(|e| format!("line {}: {e}", n + 1))?;
                        let i = if i < 0 { v.len() as i64 + i } else { i - 1 };
                        u32::try_from(i).map_err(|_| format!("line {}: bad index {tok}", n + 1))
                    })
                    .collect::<std::result::Result<_, _>>()?;
                push_fan(&idx, &mut f);
            }
            _ => {}
        }
    }
    Ok((v, f, colours))
}

fn ply_bytes(mesh: &TriMesh) -> Vec<u8> {
    ply_with(mesh, None)
}

/// Binary PLY bytes, with `uchar red green blue` after `x y z` when there
/// are colours (one per vertex).
fn ply_with(mesh: &TriMesh, colours: Option<&[Rgb]>) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment futurist, units: millimetres, +Z up\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n{}element face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        mesh.positions.len(),
        if colours.is_some() {
            "property uchar red\nproperty uchar green\nproperty uchar blue\n"
        } else {
            ""
        },
        mesh.triangles.len()
    );
    let mut out = header.into_bytes();
    for (k, p) in mesh.positions.iter().enumerate() {
        for c in p {
            out.extend_from_slice(&c.to_le_bytes());
        }
        if let Some(c) = colours {
            out.extend_from_slice(&c[k]);
        }
    }
    for t in &mesh.triangles {
        out.push(3);
        for i in t {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    out
}

fn parse_ply(bytes: &[u8]) -> Parsed {
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .ok_or("PLY without end_header")?
        + 11;
    let header = std::str::from_utf8(&bytes[..end]).map_err(|_| "PLY header is not text")?;
    let h = ply_header(header)?;
    if h.binary {
        ply_binary(&bytes[end..], &h)
    } else {
        let text = std::str::from_utf8(&bytes[end..]).map_err(|_| "PLY body is not text")?;
        ply_ascii(text, &h)
    }
}

/// What a PLY header declares.
struct PlyHeader {
    vertices: usize,
    faces: usize,
    binary: bool,
    /// Each vertex property's size in bytes, in order.
    vertex_sizes: Vec<usize>,
    /// Which vertex properties are x, y and z, and whether each is a double.
    xyz: [(usize, bool); 3],
    /// Which vertex properties are red, green and blue, with their type,
    /// when all three are there as uchar, float or double.
    rgb: Option<[(usize, PlyChannel); 3]>,
}

/// How a PLY colour channel is stored.
#[derive(Clone, Copy)]
enum PlyChannel {
    /// uchar, 0..255.
    Byte,
    /// float, 0..1.
    Float,
    /// double, 0..1.
    Double,
}

impl PlyHeader {
    /// Bytes per vertex in a binary body.
    fn stride(&self) -> usize {
        self.vertex_sizes.iter().sum()
    }
}

/// The size in bytes of a PLY scalar type.
fn ply_size(t: &str) -> Option<usize> {
    match t {
        "char" | "int8" | "uchar" | "uint8" => Some(1),
        "short" | "int16" | "ushort" | "uint16" => Some(2),
        "int" | "int32" | "uint" | "uint32" | "float" | "float32" => Some(4),
        "double" | "float64" => Some(8),
        _ => None,
    }
}

fn ply_header(header: &str) -> std::result::Result<PlyHeader, String> {
    let (mut nv, mut nf, mut binary) = (0usize, 0usize, None);
    let mut vertex_sizes = Vec::new();
    let mut xyz = [None; 3];
    let mut rgb = [None; 3];
    // The element whose properties follow, and whether the face element is done.
    let mut element = "";
    let mut seen_face = false;
    for line in header.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["format", "ascii", ..] => binary = Some(false),
            ["format", "binary_little_endian", ..] => binary = Some(true),
            ["format", f, ..] => {
                return Err(format!(
                    "PLY format {f} is not supported (futurist reads ascii and binary_little_endian)"
                ));
            }
            ["element", "vertex", n] => {
                nv = n
                    .parse()
                    .map_err(|_| format!("bad PLY vertex count {n:?}"))?;
                element = "vertex";
            }
            ["element", "face", n] => {
                nf = n.parse().map_err(|_| format!("bad PLY face count {n:?}"))?;
                element = "face";
                seen_face = true;
            }
            ["element", name, ..] if !seen_face => {
                return Err(format!(
                    "PLY element {name} before the faces is not supported (futurist reads vertex and face)"
                ));
            }
            ["element", ..] => element = "ignored",
            ["property", "list", ..] if element == "vertex" => {
                return Err("PLY vertex list properties are not supported".into());
            }
            ["property", t, name, ..] if element == "vertex" => {
                let size = ply_size(t)
                    .ok_or_else(|| format!("PLY vertex property type {t} is not supported"))?;
                if let Some(axis) = ["x", "y", "z"].iter().position(|a| a == name) {
                    if size < 4 {
                        return Err(format!("PLY vertex {name} is {t}, not float or double"));
                    }
                    xyz[axis] = Some((vertex_sizes.len(), size == 8));
                }
                if let Some(channel) = ["red", "green", "blue"].iter().position(|c| c == name) {
                    rgb[channel] = match *t {
                        "uchar" | "uint8" => Some(PlyChannel::Byte),
                        "float" | "float32" => Some(PlyChannel::Float),
                        "double" | "float64" => Some(PlyChannel::Double),
                        _ => None,
                    }
                    .map(|c| (vertex_sizes.len(), c));
                }
                vertex_sizes.push(size);
            }
            [
                "property",
                "list",
                "uchar" | "uint8",
                "int" | "uint" | "int32" | "uint32",
                "vertex_indices" | "vertex_index",
            ] if element == "face" => {}
            ["property", ..] if element == "face" => {
                return Err(format!(
                    "PLY face property {line:?} is not supported (futurist reads one list uchar int vertex_indices)"
                ));
            }
            _ => {}
        }
    }
    let binary = binary.ok_or("PLY header has no format line")?;
    let [Some(x), Some(y), Some(z)] = xyz else {
        return Err("PLY vertices need float x, y, z".into());
    };
    Ok(PlyHeader {
        vertices: nv,
        faces: nf,
        binary,
        vertex_sizes,
        xyz: [x, y, z],
        rgb: match rgb {
            [Some(r), Some(g), Some(b)] => Some([r, g, b]),
            _ => None,
        },
    })
}

/// Appends the fan triangulation of polygon `idx` to `f`.
fn push_fan(idx: &[u32], f: &mut Vec<[u32; 3]>) {
    for j in 2..idx.len() {
        f.push([idx[0], idx[j - 1], idx[j]]);
    }
}

/// A binary little-endian PLY body.
fn ply_binary(body: &[u8], h: &PlyHeader) -> Parsed {
    let stride = h.stride();
    // Byte offsets of x, y and z in a vertex.
    let offset = |k: usize| h.vertex_sizes[..k].iter().sum::<usize>();
    let offsets = h.xyz.map(|(k, double)| (offset(k), double));
    let rgb_offsets = h.rgb.map(|rgb| rgb.map(|(k, c)| (offset(k), c)));
    // The header's counts are claims: reserve only what the body can hold.
    let (mut v, mut f) = (
        Vec::with_capacity(h.vertices.min(body.len() / stride.max(1))),
        Vec::with_capacity(h.faces.min(body.len() / 13)),
    );
    let mut at = 0usize;
    let need = |at: usize, n: usize| {
        if at + n <= body.len() {
            Ok(())
        } else {
            Err("PLY body is truncated".to_string())
        }
    };
    let rd = |at: usize, double: bool| {
        if double {
            let mut b = [0u8; 8];
            b.copy_from_slice(&body[at..at + 8]);
            f64::from_le_bytes(b) as f32
        } else {
            f32::from_le_bytes([body[at], body[at + 1], body[at + 2], body[at + 3]])
        }
    };
    let mut colours = rgb_offsets.map(|_| Vec::with_capacity(v.capacity()));
    for _ in 0..h.vertices {
        need(at, stride)?;
        v.push(offsets.map(|(o, double)| rd(at + o, double)));
        if let (Some(all), Some(rgb)) = (&mut colours, rgb_offsets) {
            let channel = |(o, c): (usize, PlyChannel)| match c {
                PlyChannel::Byte => Some(body[at + o]),
                PlyChannel::Float => unit_channel(rd(at + o, false).into()),
                PlyChannel::Double => unit_channel(rd(at + o, true).into()),
            };
            match rgb.map(channel) {
                [Some(r), Some(g), Some(b)] => all.push([r, g, b]),
                _ => colours = None,
            }
        }
        at += stride;
    }
    for _ in 0..h.faces {
        need(at, 1)?;
        let k = body[at] as usize;
        at += 1;
        need(at, 4 * k)?;
        let idx: Vec<u32> = (0..k)
            .map(|j| {
                u32::from_le_bytes([
                    body[at + 4 * j],
                    body[at + 4 * j + 1],
                    body[at + 4 * j + 2],
                    body[at + 4 * j + 3],
                ])
            })
            .collect();
        at += 4 * k;
        push_fan(&idx, &mut f);
    }
    Ok((v, f, colours))
}

/// An ASCII PLY body.
fn ply_ascii(text: &str, h: &PlyHeader) -> Parsed {
    // The header's counts are claims: reserve only what the body can hold.
    let (mut v, mut f) = (
        Vec::with_capacity(h.vertices.min(text.len() / 6)),
        Vec::with_capacity(h.faces.min(text.len() / 8)),
    );
    let mut colours = h.rgb.map(|_| Vec::with_capacity(v.capacity()));
    let mut lines = text.lines();
    let n = h.vertex_sizes.len();
    for k in 0..h.vertices {
        let words: Vec<&str> = lines
            .next()
            .ok_or("PLY truncated")?
            .split_whitespace()
            .collect();
        if words.len() < n {
            return Err(format!(
                "PLY vertex {k} has {} values, not the {n} its properties say",
                words.len()
            ));
        }
        let c = |(i, double): (usize, bool)| {
            let parsed = if double {
                words[i].parse::<f64>().map(|c| c as f32).ok()
            } else {
                words[i].parse::<f32>().ok()
            };
            parsed.ok_or_else(|| "bad PLY vertex".to_string())
        };
        v.push([c(h.xyz[0])?, c(h.xyz[1])?, c(h.xyz[2])?]);
        if let (Some(all), Some(rgb)) = (&mut colours, h.rgb) {
            let channel = |(i, c): (usize, PlyChannel)| match c {
                PlyChannel::Byte => words[i].parse::<u8>().ok(),
                _ => words[i].parse::<f64>().ok().and_then(unit_channel),
            };
            match rgb.map(channel) {
                [Some(r), Some(g), Some(b)] => all.push([r, g, b]),
                _ => colours = None,
            }
        }
    }
    for k in 0..h.faces {
        let idx: Vec<u32> = ply_numbers(lines.next(), 0, usize::MAX, "bad PLY face")?;
        if idx.first().is_none_or(|&n| n as usize != idx.len() - 1) {
            return Err(format!(
                "PLY face {k} does not hold the number of indices its count says"
            ));
        }
        push_fan(&idx[1..], &mut f);
    }
    Ok((v, f, colours))
}

/// Up to `take` numbers of an ASCII PLY line after its first `skip` words.
fn ply_numbers<T: std::str::FromStr>(
    line: Option<&str>,
    skip: usize,
    take: usize,
    bad: &str,
) -> std::result::Result<Vec<T>, String> {
    line.ok_or("PLY truncated")?
        .split_whitespace()
        .skip(skip)
        .take(take)
        .map(str::parse)
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad.to_string())
}

/// CRC-32 (IEEE), for ZIP entries.
fn crc32(data: &[u8]) -> u32 {
    let mut table = [0u32; 256];
    for (i, e) in table.iter_mut().enumerate() {
        let mut c = i as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
        *e = c;
    }
    !data.iter().fold(!0u32, |c, &b| {
        table[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8)
    })
}

/// A ZIP archive of deflated entries with a fixed (1980) timestamp.
fn zip(entries: &[(&str, Vec<u8>)]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut central = Vec::new();
    for (name, data) in entries {
        let packed = miniz_oxide::deflate::compress_to_vec(data, 6);
        let crc = crc32(data);
        let offset = out.len() as u32;
        let head = |sig: u32, central_dir: bool, buf: &mut Vec<u8>| {
            buf.extend_from_slice(&sig.to_le_bytes());
            if central_dir {
                buf.extend_from_slice(&20u16.to_le_bytes()); // made by
            }
            buf.extend_from_slice(&20u16.to_le_bytes()); // needed
            buf.extend_from_slice(&0u16.to_le_bytes()); // flags
            buf.extend_from_slice(&8u16.to_le_bytes()); // deflate
            buf.extend_from_slice(&0u16.to_le_bytes()); // time
            buf.extend_from_slice(&0x21u16.to_le_bytes()); // date 1980-01-01
            buf.extend_from_slice(&crc.to_le_bytes());
            buf.extend_from_slice(&(packed.len() as u32).to_le_bytes());
            buf.extend_from_slice(&(data.len() as u32).to_le_bytes());
            buf.extend_from_slice(&(name.len() as u16).to_le_bytes());
            buf.extend_from_slice(&0u16.to_le_bytes()); // extra
            if central_dir {
                buf.extend_from_slice(&[0; 6]); // comment length, disk, internal attrs
                buf.extend_from_slice(&0u32.to_le_bytes()); // external attrs
                buf.extend_from_slice(&offset.to_le_bytes());
            }
            buf.extend_from_slice(name.as_bytes());
        };
        head(0x0403_4b50, false, &mut out);
        out.extend_from_slice(&packed);
        head(0x0201_4b50, true, &mut central);
    }
    let cd_offset = out.len() as u32;
    out.extend_from_slice(&central);
    out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    out.extend_from_slice(&[0; 4]);
    out.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    out.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    out.extend_from_slice(&(central.len() as u32).to_le_bytes());
    out.extend_from_slice(&cd_offset.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out
}

/// Entries of a ZIP archive (stored or deflated), by name: what a 3MF
/// package holds, within the default inflation limit.
///
/// # Errors
/// Not a ZIP archive, truncated, an entry packed another way, or more than
/// the limit inflated.
pub fn unzip(bytes: &[u8]) -> std::result::Result<HashMap<String, Vec<u8>>, String> {
    unzip_within(bytes, &|_| true, Limits::default().inflated_bytes)
}

/// The entries of a ZIP archive (stored or deflated) whose names `want`
/// accepts. Nothing is inflated past the size the directory declares for
/// it, and the declared sizes together may not pass `limit` bytes: both are
/// checked before inflating, so a small archive cannot fill memory.
fn unzip_within(
    bytes: &[u8],
    want: &dyn Fn(&str) -> bool,
    limit: u64,
) -> std::result::Result<HashMap<String, Vec<u8>>, String> {
    let u16_at = |a: usize| {
        bytes
            .get(a..a + 2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]) as usize)
            .ok_or("truncated ZIP")
    };
    let u32_at = |a: usize| {
        bytes
            .get(a..a + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
            .ok_or("truncated ZIP")
    };
    let eocd = (0..bytes.len().saturating_sub(21))
        .rev()
        .find(|&i| bytes[i..].starts_with(&[0x50, 0x4b, 0x05, 0x06]))
        .ok_or("not a ZIP archive (3MF files are ZIP)")?;
    let (count, mut at) = (u16_at(eocd + 10)?, u32_at(eocd + 16)?);
    let mut out = HashMap::new();
    let mut inflated = 0u64;
    for _ in 0..count {
        if u32_at(at)? != 0x0201_4b50 {
            return Err("bad ZIP central directory".into());
        }
        let (method, csize, usize_) = (u16_at(at + 10)?, u32_at(at + 20)?, u32_at(at + 24)?);
        let (nlen, xlen, clen, local) = (
            u16_at(at + 28)?,
            u16_at(at + 30)?,
            u16_at(at + 32)?,
            u32_at(at + 42)?,
        );
        let name =
            String::from_utf8_lossy(bytes.get(at + 46..at + 46 + nlen).ok_or("truncated ZIP")?)
                .into_owned();
        at += 46 + nlen + xlen + clen;
        if !want(&name) {
            continue;
        }
        if [csize, usize_, local].contains(&0xFFFF_FFFF) {
            return Err(format!(
                "{name} is a ZIP64 entry (over 4 GB), which futurist does not read"
            ));
        }
        inflated += usize_ as u64;
        if inflated > limit {
            return Err(crate::limits::exceeded(
                &format!("{name} inflates to {} MB", inflated.div_ceil(1 << 20)),
                format!("{} MB per archive", limit >> 20),
                "INFLATED_MB",
            )
            .to_string());
        }
        let data_at = local + 30 + u16_at(local + 26)? + u16_at(local + 28)?;
        let raw = bytes
            .get(data_at..data_at + csize)
            .ok_or("truncated ZIP entry")?;
        out.insert(name.clone(), entry_data(&name, method, raw, usize_)?);
    }
    Ok(out)
}

/// A ZIP entry's bytes, which must be the `size` its directory declares.
fn entry_data(
    name: &str,
    method: usize,
    raw: &[u8],
    size: usize,
) -> std::result::Result<Vec<u8>, String> {
    let data = match method {
        0 => raw.to_vec(),
        8 => miniz_oxide::inflate::decompress_to_vec_with_limit(raw, size).map_err(|e| {
            if e.status == miniz_oxide::inflate::TINFLStatus::HasMoreOutput {
                format!("{name} inflates past the {size} bytes its ZIP directory declares")
            } else {
                format!("bad deflate data in {name}: {:?}", e.status)
            }
        })?,
        m => return Err(format!("ZIP method {m} in {name} is not supported")),
    };
    if data.len() != size {
        return Err(format!(
            "{name} holds {} bytes, its ZIP directory declares {size}",
            data.len()
        ));
    }
    Ok(data)
}

fn three_mf_bytes(mesh: &TriMesh) -> Vec<u8> {
    let mut model = model_start(
        mesh.positions.len(),
        mesh.triangles.len(),
        false,
        "futurist",
    );
    mesh_object(
        &mut model,
        "<object id=\"1\" type=\"model\">",
        mesh,
        Props::None,
    );
    three_mf_package(model, 1, &[])
}

/// The 3MF materials extension's namespace (colour groups).
const MATERIALS_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/material/2015/02";

/// A 3MF model's text up to its first resource, with room for `vertices`
/// and `triangles`; with the materials namespace as `m` when asked (not a
/// required extension: readers without it load the geometry) and
/// `application` as the `Application` metadata.
fn model_start(vertices: usize, triangles: usize, materials: bool, application: &str) -> String {
    let mut model = String::with_capacity(vertices * 48 + triangles * 70 + 512);
    model.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<model unit=\"millimeter\" xml:lang=\"en-US\" xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\"");
    if materials {
        model.push_str(" xmlns:m=\"");
        model.push_str(MATERIALS_NS);
        model.push('"');
    }
    model.push_str(">\n<metadata name=\"Application\">");
    model.push_str(&xml_escape(application));
    model.push_str("</metadata>\n<resources>\n");
    model
}

/// The properties of a mesh object's triangles.
#[derive(Clone, Copy)]
enum Props<'a> {
    /// None (the object's, if any).
    None,
    /// Per vertex: (property group id, each vertex's index in it), as
    /// `p1 p2 p3`.
    PerVertex(u32, &'a [u32]),
    /// Per triangle: (property group id, each triangle's index in it), as
    /// `p1`.
    PerTriangle(u32, &'a [u32]),
}

/// A mesh object: `open` (its start tag), its vertices and triangles, with
/// their properties `props`.
fn mesh_object(model: &mut String, open: &str, mesh: &TriMesh, props: Props) {
    use std::fmt::Write;
    model.push_str(open);
    model.push_str("\n<mesh>\n<vertices>\n");
    for p in &mesh.positions {
        let _ = writeln!(
            model,
            "<vertex x=\"{}\" y=\"{}\" z=\"{}\"/>",
            p[0], p[1], p[2]
        );
    }
    model.push_str("</vertices>\n<triangles>\n");
    for (k, t) in mesh.triangles.iter().enumerate() {
        let _ = write!(
            model,
            "<triangle v1=\"{}\" v2=\"{}\" v3=\"{}\"",
            t[0], t[1], t[2]
        );
        match props {
            Props::None => {}
            Props::PerVertex(pid, index) => {
                let [a, b, c] = t.map(|i| index[i as usize]);
                let _ = write!(model, " pid=\"{pid}\" p1=\"{a}\" p2=\"{b}\" p3=\"{c}\"");
            }
            Props::PerTriangle(pid, index) => {
                let _ = write!(model, " pid=\"{pid}\" p1=\"{}\"", index[k]);
            }
        }
        model.push_str("/>\n");
    }
    model.push_str("</triangles>\n</mesh>\n</object>\n");
}

/// A core base-material group `id`: one `base` per (name, colour).
fn base_materials(model: &mut String, id: u32, bases: &[(&str, Rgb)]) {
    use std::fmt::Write;
    let _ = writeln!(model, "<basematerials id=\"{id}\">");
    for (name, colour) in bases {
        let _ = writeln!(
            model,
            "<base name=\"{}\" displaycolor=\"{}\"/>",
            xml_escape(name),
            hex_string(*colour)
        );
    }
    model.push_str("</basematerials>\n");
}

/// The package of a 3MF `model` whose resources are written: the build of
/// object `item`, the content types and the start relationship, and the
/// `extra` entries (XML, as `.config` files are), zipped.
fn three_mf_package(mut model: String, item: u32, extra: &[(&str, Vec<u8>)]) -> Vec<u8> {
    use std::fmt::Write;
    let _ = write!(
        model,
        "</resources>\n<build>\n<item objectid=\"{item}\"/>\n</build>\n</model>\n"
    );
    let config = if extra.is_empty() {
        ""
    } else {
        "<Default Extension=\"config\" ContentType=\"application/xml\"/>"
    };
    let types = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Types xmlns=\"http://schemas.openxmlformats.org/package/2006/content-types\"><Default Extension=\"rels\" ContentType=\"application/vnd.openxmlformats-package.relationships+xml\"/><Default Extension=\"model\" ContentType=\"application/vnd.ms-package.3dmanufacturing-3dmodel+xml\"/>{config}</Types>\n"
    );
    let rels = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\"><Relationship Target=\"/3D/3dmodel.model\" Id=\"rel0\" Type=\"http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel\"/></Relationships>\n";
    let mut entries = vec![
        ("[Content_Types].xml", types.into_bytes()),
        ("_rels/.rels", rels.as_bytes().to_vec()),
        ("3D/3dmodel.model", model.into_bytes()),
    ];
    entries.extend(extra.iter().cloned());
    zip(&entries)
}

/// A 3MF of `mesh` with per-vertex colours: base materials (id 1, the one
/// `base` colour, the object's), a colour group (id 2, each distinct colour
/// once, in order of first use) and the object (id 3).
fn three_mf_coloured(mesh: &TriMesh, colours: &[Rgb], base: Rgb) -> Vec<u8> {
    use std::fmt::Write;
    let mut distinct: Vec<Rgb> = Vec::new();
    let mut seen: HashMap<Rgb, u32> = HashMap::new();
    let index: Vec<u32> = colours
        .iter()
        .map(|&c| {
            *seen.entry(c).or_insert_with(|| {
                distinct.push(c);
                distinct.len() as u32 - 1
            })
        })
        .collect();
    let mut model = model_start(mesh.positions.len(), mesh.triangles.len(), true, "futurist");
    base_materials(&mut model, 1, &[("base", base)]);
    model.push_str("<m:colorgroup id=\"2\">\n");
    for &c in &distinct {
        let _ = writeln!(model, "<m:color color=\"{}\"/>", hex_string(c));
    }
    model.push_str("</m:colorgroup>\n");
    mesh_object(
        &mut model,
        "<object id=\"3\" type=\"model\" pid=\"1\" pindex=\"0\">",
        mesh,
        Props::PerVertex(2, &index),
    );
    three_mf_package(model, 3, &[])
}

/// Where PrusaSlicer keeps its account of each object's parts (volumes).
const SLIC3R_MODEL_CONFIG: &str = "Metadata/Slic3r_PE_model.config";

/// The `Application` of a multi-part 3MF: OrcaSlicer and Bambu Studio give
/// a 3MF whose `Application` contains "PrusaSlicer" to PrusaSlicer's
/// loader, the one that reads [`SLIC3R_MODEL_CONFIG`].
const PARTS_APPLICATION: &str = "futurist (PrusaSlicer-compatible multi-part object)";

/// A 3MF of one object made of `parts` (none empty): base materials (id 1,
/// a base per part), the object (id 2, named "sculpture") whose mesh holds
/// the parts in order, each triangle with its part's base, and
/// [`SLIC3R_MODEL_CONFIG`] naming each part's range of triangles.
fn three_mf_parts(parts: &[Part]) -> Vec<u8> {
    use std::fmt::Write;
    let all = joined(parts);
    let mut model = model_start(
        all.positions.len(),
        all.triangles.len(),
        false,
        PARTS_APPLICATION,
    );
    let bases: Vec<(&str, Rgb)> = parts.iter().map(|p| (p.name.as_str(), p.colour)).collect();
    base_materials(&mut model, 1, &bases);
    let base_of: Vec<u32> = (0u32..)
        .zip(parts)
        .flat_map(|(k, p)| std::iter::repeat_n(k, p.mesh.triangles.len()))
        .collect();
    mesh_object(
        &mut model,
        "<object id=\"2\" type=\"model\" name=\"sculpture\" pid=\"1\" pindex=\"0\">",
        &all,
        Props::PerTriangle(1, &base_of),
    );
    let mut config = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<config>\n <object id=\"2\" instances_count=\"1\">\n  <metadata type=\"object\" key=\"name\" value=\"sculpture\"/>\n",
    );
    let mut first = 0;
    for p in parts {
        let last = first + p.mesh.triangles.len() - 1;
        let _ = write!(
            config,
            "  <volume firstid=\"{first}\" lastid=\"{last}\">\n   <metadata type=\"volume\" key=\"name\" value=\"{}\"/>\n   <metadata type=\"volume\" key=\"volume_type\" value=\"ModelPart\"/>\n  </volume>\n",
            xml_escape(&p.name)
        );
        first = last + 1;
    }
    config.push_str(" </object>\n</config>\n");
    three_mf_package(model, 2, &[(SLIC3R_MODEL_CONFIG, config.into_bytes())])
}

/// `s` as XML or HTML text and attribute values: `& < > "` as entities
/// and `'` as `apostrophe` (`&apos;` for XML, `&#39;` for HTML 4 too).
pub fn escape_markup(s: &str, apostrophe: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str(apostrophe),
            c => out.push(c),
        }
    }
    out
}

/// A name as 3MF attribute text: markup escaped, control characters (not
/// allowed in XML 1.0) as `_`.
fn xml_escape(s: &str) -> String {
    escape_markup(&one_line_name(s), "&apos;")
}

/// XML attribute text as the string it stands for (the five named
/// entities and numeric references).
fn xml_unescape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        rest = &rest[i..];
        let Some(end) = rest.find(';') else { break };
        let entity = &rest[1..end];
        let c = match entity {
            "amp" => Some('&'),
            "lt" => Some('<'),
            "gt" => Some('>'),
            "quot" => Some('"'),
            "apos" => Some('\''),
            _ => entity
                .strip_prefix("#x")
                .map(|h| u32::from_str_radix(h, 16))
                .or_else(|| entity.strip_prefix('#').map(str::parse))
                .and_then(|n| n.ok())
                .and_then(char::from_u32),
        };
        match c {
            Some(c) => {
                out.push(c);
                rest = &rest[end + 1..];
            }
            None => {
                out.push('&');
                rest = &rest[1..];
            }
        }
    }
    out.push_str(rest);
    out
}

/// The start of an XML tag on one line, for a message.
fn excerpt(tag: &str) -> String {
    let one_line = tag.split_whitespace().collect::<Vec<_>>().join(" ");
    match one_line.char_indices().nth(60) {
        Some((at, _)) => format!("{}…", &one_line[..at]),
        None => one_line,
    }
}

/// Attribute `name="..."` of an XML start tag.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    Some(&tag[start..start + tag[start..].find('"')?])
}

/// A 3MF object as read: its name and its mesh, or its components (object
/// ids with their transforms).
#[derive(Default)]
struct Object3mf {
    id: u32,
    name: Option<String>,
    positions: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    components: Vec<(u32, Option<[f32; 12]>)>,
    /// The object's property (`pid`, `pindex`), for triangles without their own.
    property: (Option<u32>, Option<u32>),
    /// Each triangle's corner colours, while every triangle so far has them.
    colours: Option<Vec<[Rgb; 3]>>,
}

/// A colour as 3MF writes it, `#RRGGBB` or `#RRGGBBAA` (alpha dropped).
fn colour_3mf(s: &str) -> Option<Rgb> {
    let hex = s.trim().strip_prefix('#')?;
    if !(hex.len() == 6 || hex.len() == 8) || !hex.is_ascii() {
        return None;
    }
    let byte = |k: usize| u8::from_str_radix(&hex[2 * k..2 * k + 2], 16).ok();
    Some([byte(0)?, byte(1)?, byte(2)?])
}

/// Whether a tag closes an element, and the element's name without its
/// namespace prefix (`<m:color` as `color`).
fn element_3mf(tag: &str) -> (bool, &str) {
    let name = tag.trim_start_matches('<');
    let (closing, name) = match name.strip_prefix('/') {
        Some(n) => (true, n),
        None => (false, name),
    };
    let name = name
        .split(|c: char| c.is_whitespace() || c == '/')
        .next()
        .unwrap_or("");
    (closing, name.rsplit(':').next().unwrap_or(name))
}

/// A part of a mesh object as PrusaSlicer's config names it: its triangles
/// `first..=last` and its name, if given.
#[derive(Debug, PartialEq)]
struct Volume3mf {
    first: usize,
    last: usize,
    name: Option<String>,
}

/// The tags of an XML text in order, each from its `<` up to (not with)
/// the next `>`.
fn xml_tags(text: &str) -> impl Iterator<Item = std::result::Result<&str, String>> + '_ {
    // The next '>' after each '<', found once for all the '<' before it (linear).
    let mut end = 0;
    text.match_indices('<').map(move |(i, _)| {
        if end <= i {
            end = i + text[i..].find('>').ok_or("unterminated XML tag")?;
        }
        Ok(&text[i..end])
    })
}

/// The volumes of [`SLIC3R_MODEL_CONFIG`] by object id, in order: each
/// `<volume firstid lastid>` of an `<object id>`, named by its
/// `<metadata type="volume" key="name" value>`.
fn volumes_3mf(text: &str) -> std::result::Result<HashMap<u32, Vec<Volume3mf>>, String> {
    let mut out: HashMap<u32, Vec<Volume3mf>> = HashMap::new();
    let mut object = None;
    for tag in xml_tags(text) {
        let tag = tag?;
        let num = |n: &str| -> std::result::Result<usize, String> {
            attr(tag, n)
                .ok_or_else(|| format!("{SLIC3R_MODEL_CONFIG}: {}>: no {n}", excerpt(tag)))?
                .parse()
                .map_err(|e| format!("{SLIC3R_MODEL_CONFIG}: {}>: {n}: {e}", excerpt(tag)))
        };
        if tag.starts_with("<object ") {
            let id = u32::try_from(num("id")?).map_err(|e| e.to_string())?;
            if out.insert(id, Vec::new()).is_some() {
                return Err(format!("{SLIC3R_MODEL_CONFIG}: object {id} twice"));
            }
            object = Some(id);
        } else if tag.starts_with("<volume ") {
            let id = object
                .ok_or_else(|| format!("{SLIC3R_MODEL_CONFIG}: a volume outside any object"))?;
            let (first, last) = (num("firstid")?, num("lastid")?);
            out.entry(id).or_default().push(Volume3mf {
                first,
                last,
                name: None,
            });
        } else if tag.starts_with("<metadata ")
            && attr(tag, "type") == Some("volume")
            && attr(tag, "key") == Some("name")
        {
            let volume = object
                .and_then(|id| out.get_mut(&id))
                .and_then(|v| v.last_mut());
            if let (Some(v), Some(name)) = (volume, attr(tag, "value")) {
                v.name = Some(xml_unescape(name));
            }
        }
    }
    Ok(out)
}

/// The most vertices the parts of a 3MF may hold together once its
/// components are expanded (a few objects referencing each other many
/// times over would otherwise make billions).
const MAX_3MF_VERTICES: u64 = 1 << 27;

/// How deep 3MF components may nest.
const MAX_3MF_DEPTH: usize = 32;

/// How many vertices object `id` places, components expanded (`counts`
/// remembers each object's).
fn vertices_3mf(
    objects: &HashMap<u32, &Object3mf>,
    id: u32,
    depth: usize,
    counts: &mut HashMap<u32, u64>,
) -> std::result::Result<u64, String> {
    if let Some(&n) = counts.get(&id) {
        return Ok(n);
    }
    let o = objects
        .get(&id)
        .ok_or_else(|| format!("3MF refers to object {id}, which is not defined"))?;
    if depth > MAX_3MF_DEPTH {
        return Err(format!(
            "3MF components nest deeper than {MAX_3MF_DEPTH} levels at object {id} (a cycle?)"
        ));
    }
    let mut n = o.positions.len() as u64;
    for &(child, _) in &o.components {
        n = n.saturating_add(vertices_3mf(objects, child, depth + 1, counts)?);
    }
    counts.insert(id, n);
    Ok(n)
}

/// The mesh objects a 3MF's build places, components expanded and their
/// transforms applied, in millimetres.
fn parse_3mf(bytes: &[u8], inflated: u64) -> std::result::Result<Vec<RawPart>, String> {
    let entries = unzip_within(
        bytes,
        &|n| n.ends_with(".model") || n == SLIC3R_MODEL_CONFIG,
        inflated,
    )?;
    let (name, model) = entries
        .iter()
        .filter(|(n, _)| n.ends_with(".model"))
        .min_by_key(|(n, _)| n.as_str())
        .ok_or("3MF without a .model part")?;
    let text = std::str::from_utf8(model).map_err(|_| format!("{name} is not UTF-8"))?;
    let scale = match text
        .find("<model")
        .and_then(|i| attr(&text[i..i + text[i..].find('>').unwrap_or(0)], "unit"))
    {
        None | Some("millimeter") => 1.0,
        Some("micron") => 0.001,
        Some("centimeter") => 10.0,
        Some("meter") => 1000.0,
        Some("inch") => 25.4,
        Some("foot") => 304.8,
        Some(u) => return Err(format!("unknown 3MF unit {u}")),
    };
    let volumes = match entries.get(SLIC3R_MODEL_CONFIG) {
        None => HashMap::new(),
        Some(c) => volumes_3mf(
            std::str::from_utf8(c).map_err(|_| format!("{SLIC3R_MODEL_CONFIG} is not UTF-8"))?,
        )?,
    };
    let mut objects: Vec<Object3mf> = Vec::new();
    let mut items: Vec<(u32, Option<[f32; 12]>)> = Vec::new();
    // Colour groups (base materials, colour groups) by id, and the one open.
    let mut groups: HashMap<u32, Vec<Option<Rgb>>> = HashMap::new();
    let mut group = None;
    for tag in xml_tags(text) {
        let tag = tag?;
        match element_3mf(tag) {
            (false, "basematerials" | "colorgroup") => {
                group = attr(tag, "id").and_then(|i| i.parse::<u32>().ok());
                if let Some(g) = group {
                    groups.insert(g, Vec::new());
                }
                continue;
            }
            (true, "basematerials" | "colorgroup") => {
                group = None;
                continue;
            }
            (false, e @ ("base" | "color")) => {
                let key = if e == "base" { "displaycolor" } else { "color" };
                if let Some(g) = group.and_then(|g| groups.get_mut(&g)) {
                    g.push(attr(tag, key).and_then(colour_3mf));
                }
                continue;
            }
            _ => {}
        }
        let num = |n: &str| attr(tag, n).ok_or_else(|| format!("{}>: no {n}", excerpt(tag)));
        let id = |n: &str| -> std::result::Result<u32, String> {
            num(n)?
                .parse::<u32>()
                .map_err(|e| format!("{}>: {n}: {e}", excerpt(tag)))
        };
        let transform = || match attr(tag, "transform") {
            None => Ok(None),
            Some(t) => transform_3mf(t).map_err(|e| format!("{}>: {e}", excerpt(tag))),
        };
        if tag.starts_with("<object ") {
            let property = |n: &str| attr(tag, n).and_then(|v| v.parse::<u32>().ok());
            objects.push(Object3mf {
                id: id("id")?,
                name: attr(tag, "name").map(xml_unescape),
                property: (property("pid"), property("pindex")),
                colours: Some(Vec::new()),
                ..Object3mf::default()
            });
            continue;
        } else if tag.starts_with("<item ") {
            items.push((id("objectid")?, transform()?));
            continue;
        }
        // Vertices before any object (not valid 3MF) are read as one of their own.
        let current = |objects: &mut Vec<Object3mf>| {
            if objects.is_empty() {
                objects.push(Object3mf::default());
            }
            objects.len() - 1
        };
        if tag.starts_with("<vertex ") {
            let k = current(&mut objects);
            let o = &mut objects[k];
            let c = |n: &str| -> std::result::Result<f32, String> {
                num(n)?
                    .parse::<f32>()
                    .map_err(|e| format!("3MF vertex {}: {n}: {e}", o.positions.len()))
            };
            let p = [c("x")?, c("y")?, c("z")?];
            o.positions.push(p);
        } else if tag.starts_with("<triangle ") {
            let k = current(&mut objects);
            let o = &mut objects[k];
            let c = |n: &str| -> std::result::Result<u32, String> {
                num(n)?
                    .parse::<u32>()
                    .map_err(|e| format!("3MF triangle {}: {n}: {e}", o.triangles.len()))
            };
            let t = [c("v1")?, c("v2")?, c("v3")?];
            o.triangles.push(t);
            if o.colours.is_some() {
                // The triangle's own property, else its object's; p2 and p3 default to p1.
                let own = |n: &str| attr(tag, n).and_then(|v| v.parse::<u32>().ok());
                let in_group = own("pid").or(o.property.0).and_then(|g| groups.get(&g));
                let p1 = own("p1").or(o.property.1);
                let corner = |p: Option<u32>| in_group?.get(p? as usize).copied().flatten();
                let rgb = [p1, own("p2").or(p1), own("p3").or(p1)].map(corner);
                o.colours = match (o.colours.take(), rgb) {
                    (Some(mut all), [Some(a), Some(b), Some(c)]) => {
                        all.push([a, b, c]);
                        Some(all)
                    }
                    _ => None,
                };
            }
        } else if tag.starts_with("<component ") {
            let k = current(&mut objects);
            let c = (id("objectid")?, transform()?);
            objects[k].components.push(c);
        }
    }
    let mut by_id = HashMap::new();
    for o in &objects {
        if by_id.insert(o.id, o).is_some() {
            return Err(format!("3MF object id {} is defined twice", o.id));
        }
    }
    // Without a build, every mesh object as it is.
    if items.is_empty() {
        items = objects
            .iter()
            .filter(|o| o.components.is_empty())
            .map(|o| (o.id, None))
            .collect();
    }
    let mut counts = HashMap::new();
    let mut total = 0u64;
    for &(id, _) in &items {
        total = total.saturating_add(vertices_3mf(&by_id, id, 0, &mut counts)?);
    }
    if total > MAX_3MF_VERTICES {
        return Err(format!(
            "3MF components place {total} vertices in all, more than the {MAX_3MF_VERTICES} futurist reads"
        ));
    }
    for (id, v) in &volumes {
        let Some(o) = by_id.get(id) else { continue };
        if let Some(v) = v
            .iter()
            .find(|v| v.first > v.last || v.last >= o.triangles.len())
        {
            return Err(format!(
                "{SLIC3R_MODEL_CONFIG}: object {id} has a volume of triangles {}..={}, but {} triangles",
                v.first,
                v.last,
                o.triangles.len()
            ));
        }
    }
    let mut parts = Vec::new();
    for &(id, t) in &items {
        let mut chain: Vec<[f32; 12]> = t.into_iter().collect();
        expand_3mf(&by_id, &volumes, id, &mut chain, &mut parts)?;
    }
    for p in &mut parts {
        for v in &mut p.positions {
            *v = v.map(|c| c * scale);
        }
    }
    Ok(parts)
}

/// Appends object `id`'s meshes to `parts`, placed by `chain` (the
/// transforms from the build item inwards): a mesh object as one part, or
/// as a part per volume when `volumes` (checked in range) has its own.
fn expand_3mf(
    objects: &HashMap<u32, &Object3mf>,
    volumes: &HashMap<u32, Vec<Volume3mf>>,
    id: u32,
    chain: &mut Vec<[f32; 12]>,
    parts: &mut Vec<RawPart>,
) -> std::result::Result<(), String> {
    // Checked by `vertices_3mf` before.
    let o = objects[&id];
    if o.components.is_empty() {
        let place = |mut positions: Vec<[f32; 3]>| {
            // Innermost transform first.
            for m in chain.iter().rev() {
                for p in &mut positions {
                    let [x, y, z] = *p;
                    *p = [0, 1, 2].map(|k| x * m[k] + y * m[3 + k] + z * m[6 + k] + m[9 + k]);
                }
            }
            positions
        };
        let name = o.name.clone().unwrap_or_else(|| format!("object {id}"));
        let Some(split) = volumes.get(&id).filter(|v| !v.is_empty()) else {
            parts.push(RawPart {
                name,
                positions: place(o.positions.clone()),
                triangles: o.triangles.clone(),
                colours: o.colours.clone(),
            });
            return Ok(());
        };
        for (k, v) in split.iter().enumerate() {
            // As PrusaSlicer takes a volume: its triangles (in range, checked
            // before) and the vertices from the lowest to the highest they use.
            let triangles = &o.triangles[v.first..=v.last];
            let (lo, hi) = triangles
                .iter()
                .flatten()
                .fold((u32::MAX, 0), |(lo, hi), &i| (lo.min(i), hi.max(i)));
            let from = (lo as usize).min(o.positions.len());
            let to = (hi as usize + 1).clamp(from, o.positions.len());
            parts.push(RawPart {
                name: v
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("{name} part {}", k + 1)),
                positions: place(o.positions[from..to].to_vec()),
                // An index past the end stays past it, for the check.
                triangles: triangles.iter().map(|t| t.map(|i| i - lo)).collect(),
                // One colour per triangle read, so in range too.
                colours: o.colours.as_ref().map(|c| c[v.first..=v.last].to_vec()),
            });
        }
        return Ok(());
    }
    for &(child, t) in &o.components {
        let depth = chain.len();
        chain.extend(t);
        expand_3mf(objects, volumes, child, chain, parts)?;
        chain.truncate(depth);
    }
    Ok(())
}

/// 3MF's identity transform.
const IDENTITY_3MF: [f32; 12] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];

/// A 3MF `transform` (12 numbers, row vectors: the last three are the
/// translation); the identity as `None`.
fn transform_3mf(t: &str) -> std::result::Result<Option<[f32; 12]>, String> {
    let m: Vec<f32> = t
        .split_whitespace()
        .map(str::parse)
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| format!("transform: {e}"))?;
    let m: [f32; 12] = m
        .try_into()
        .map_err(|m: Vec<f32>| format!("transform has {} numbers, not 12", m.len()))?;
    if m.iter().any(|c| !c.is_finite()) {
        return Err("transform has a number that is not finite".into());
    }
    Ok((m != IDENTITY_3MF).then_some(m))
}

fn glb_bytes(mesh: &TriMesh) -> Vec<u8> {
    glb_file(
        &[GlbMesh {
            name: "sculpture",
            mesh,
            colours: None,
            material: None,
        }],
        &[],
        None,
    )
}

/// One glTF mesh of a GLB file.
struct GlbMesh<'a> {
    name: &'a str,
    mesh: &'a TriMesh,
    /// Per-vertex colours, written as `COLOR_0` (float RGB, linear light).
    colours: Option<&'a [Rgb]>,
    /// Its material, an index into the file's materials.
    material: Option<usize>,
}

/// A plastic-looking glTF material of linear-light colour `rgb`.
fn glb_material(name: &str, rgb: [f32; 3]) -> serde_json::Value {
    serde_json::json!({
        "name": name,
        "pbrMetallicRoughness": {
            "baseColorFactor": [rgb[0], rgb[1], rgb[2], 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 0.9,
        },
    })
}

/// A GLB of `meshes` (print frame in, glTF frame out), a node each: the
/// scene's nodes, or the children of one node named `root`.
fn glb_file(meshes: &[GlbMesh], materials: &[serde_json::Value], root: Option<&str>) -> Vec<u8> {
    // Print frame (mm, +Z up) -> glTF (m, +Y up): (x, y, z) -> (x, z, -y) / 1000.
    let to_gltf = |p: [f32; 3]| Vec3::new(p[0], p[2], -p[1]) * 0.001;
    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut gltf_meshes) = (Vec::new(), Vec::new(), Vec::new());
    // A buffer view of what `bin` gained since `start`.
    let view = |bin: &Vec<u8>, start: usize, target: u32| serde_json::json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start, "target": target});
    for m in meshes {
        let (mesh, first) = (m.mesh, accessors.len());
        let pos: Vec<Vec3> = mesh.positions.iter().map(|&p| to_gltf(p)).collect();
        let mut normals = vec![Vec3::ZERO; pos.len()];
        for t in &mesh.triangles {
            let n = (pos[t[1] as usize] - pos[t[0] as usize])
                .cross(pos[t[2] as usize] - pos[t[0] as usize]);
            for &i in t {
                normals[i as usize] += n;
            }
        }
        let normals: Vec<Vec3> = normals
            .iter()
            .map(|n| n.try_normalize().unwrap_or(Vec3::Y))
            .collect();
        let (lo, hi) = pos.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(a, b), &p| (a.min(p), b.max(p)),
        );
        bin.reserve(pos.len() * 36 + mesh.triangles.len() * 12);
        let mut start = bin.len();
        for p in &pos {
            bin.extend(p.to_array().iter().flat_map(|c| c.to_le_bytes()));
        }
        views.push(view(&bin, start, 34962));
        accessors.push(serde_json::json!({"bufferView": views.len() - 1, "componentType": 5126, "count": pos.len(), "type": "VEC3", "min": lo.to_array(), "max": hi.to_array()}));
        let mut attributes = serde_json::json!({"POSITION": first, "NORMAL": first + 1});
        let mut vec3s = vec![normals];
        if let Some(c) = m.colours {
            attributes["COLOR_0"] = serde_json::json!(first + 2);
            vec3s.push(
                c.iter()
                    .map(|c| Vec3::from(c.map(srgb_to_linear)))
                    .collect(),
            );
        }
        for v in vec3s {
            start = bin.len();
            for n in &v {
                bin.extend(n.to_array().iter().flat_map(|c| c.to_le_bytes()));
            }
            views.push(view(&bin, start, 34962));
            accessors.push(serde_json::json!({"bufferView": views.len() - 1, "componentType": 5126, "count": pos.len(), "type": "VEC3"}));
        }
        start = bin.len();
        for t in &mesh.triangles {
            bin.extend(t.iter().flat_map(|i| i.to_le_bytes()));
        }
        views.push(view(&bin, start, 34963));
        accessors.push(serde_json::json!({"bufferView": views.len() - 1, "componentType": 5125, "count": mesh.triangles.len() * 3, "type": "SCALAR"}));
        let mut primitive = serde_json::json!({"attributes": attributes, "indices": accessors.len() - 1, "mode": 4});
        if let Some(k) = m.material {
            primitive["material"] = serde_json::json!(k);
        }
        gltf_meshes.push(serde_json::json!({"name": m.name, "primitives": [primitive]}));
    }
    let mut nodes: Vec<serde_json::Value> = meshes
        .iter()
        .enumerate()
        .map(|(k, m)| serde_json::json!({"mesh": k, "name": m.name}))
        .collect();
    if let Some(name) = root {
        nodes.insert(
            0,
            serde_json::json!({"name": name, "children": (1..=meshes.len()).collect::<Vec<_>>()}),
        );
    }
    let scene: Vec<usize> = if root.is_some() {
        vec![0]
    } else {
        (0..meshes.len()).collect()
    };
    let mut doc = serde_json::json!({
        "asset": {"version": "2.0", "generator": "futurist"},
        "scene": 0,
        "scenes": [{"nodes": scene}],
        "nodes": nodes,
        "meshes": gltf_meshes,
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
    });
    if !materials.is_empty() {
        doc["materials"] = serde_json::json!(materials);
    }
    glb_container(&doc, &bin)
}

/// A GLB file: the JSON chunk and the BIN chunk, each padded to 4 bytes
/// (JSON with spaces, BIN with zeros), behind the 12-byte header. No BIN
/// chunk when `bin` is empty.
pub fn glb_container(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut js = serde_json::to_vec(json).expect("JSON of plain values");
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + js.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ply_header_that_lies_gets_an_error_not_an_abort() {
        let huge = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000000\n\
                    property float x\nproperty float y\nproperty float z\n\
                    element face 1000000000000000\nproperty list uchar int vertex_indices\n\
                    end_header\n";
        let mut bytes = huge.as_bytes().to_vec();
        bytes.extend([0u8; 24]);
        assert_eq!(parse_ply(&bytes).unwrap_err(), "PLY body is truncated");
        let ascii = huge.replace("binary_little_endian", "ascii");
        assert_eq!(parse_ply(ascii.as_bytes()).unwrap_err(), "PLY truncated");
    }

    #[test]
    fn an_ascii_ply_vertex_short_of_coordinates_is_an_error() {
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
                    property float z\nelement face 0\nproperty list uchar int vertex_indices\n\
                    end_header\n0 0 0\n1 2\n";
        assert_eq!(
            parse_ply(text.as_bytes()).unwrap_err(),
            "PLY vertex 1 has 2 values, not the 3 its properties say"
        );
    }

    /// A 3MF package of `resources` and `build` (model text between them).
    fn package(resources: &str, build: &str) -> Vec<u8> {
        let mut model = model_start(0, 0, false, "futurist");
        model.push_str(resources);
        let mut bytes = three_mf_package(model, 0, &[]);
        if !build.is_empty() {
            let mut m = unzip(&bytes).unwrap();
            let text = String::from_utf8(m.remove("3D/3dmodel.model").unwrap()).unwrap();
            let text = text.replace("<item objectid=\"0\"/>", build);
            bytes = zip(&[("3D/3dmodel.model", text.into_bytes())]);
        }
        bytes
    }

    fn triangle_object(id: u32, name: &str) -> String {
        let mut s = String::new();
        let mesh = TriMesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]],
            triangles: vec![[0, 1, 2]],
        };
        let open = format!(
            "<object id=\"{id}\" type=\"model\" name=\"{}\">",
            xml_escape(name)
        );
        mesh_object(&mut s, &open, &mesh, Props::None);
        s
    }

    /// The corner colours of a 3MF's one part: `resources` then an object
    /// (id 9, its start tag's extra attributes `object`) of two triangles
    /// with the attributes `a` and `b`.
    fn colours_3mf(resources: &str, object: &str, a: &str, b: &str) -> Option<Vec<[Rgb; 3]>> {
        let res = format!(
            "{resources}<object id=\"9\" type=\"model\"{object}><mesh><vertices>\
             <vertex x=\"0\" y=\"0\" z=\"0\"/><vertex x=\"1\" y=\"0\" z=\"0\"/>\
             <vertex x=\"0\" y=\"1\" z=\"0\"/><vertex x=\"0\" y=\"0\" z=\"1\"/>\
             </vertices><triangles><triangle v1=\"0\" v2=\"1\" v3=\"2\"{a}/>\
             <triangle v1=\"0\" v2=\"3\" v3=\"1\"{b}/></triangles></mesh></object>\n"
        );
        let mut parts = parse_3mf(&package(&res, "<item objectid=\"9\"/>"), u64::MAX).unwrap();
        assert_eq!(parts.len(), 1);
        assert_eq!(parts[0].triangles.len(), 2, "geometry is read either way");
        parts.remove(0).colours
    }

    #[test]
    fn three_mf_colours_come_from_triangle_or_object_properties_or_not_at_all() {
        let bases = "<basematerials id=\"1\"><base name=\"a\" displaycolor=\"#FF000080\"/>\
                     <base name=\"b\" displaycolor=\"#00ff00\"/></basematerials>";
        let group = "<q:colorgroup id=\"2\"><q:color color=\"#0000FF\"/>\
                     <q:color color=\"#102030\"/></q:colorgroup>";
        let (r, g, b, c) = ([255, 0, 0], [0, 255, 0], [0, 0, 255], [16, 32, 48]);
        let both = format!("{bases}{group}");
        // The object's default for a triangle without its own; p2, p3 default to p1.
        assert_eq!(
            colours_3mf(
                &both,
                " pid=\"1\" pindex=\"1\"",
                "",
                " pid=\"2\" p1=\"1\" p3=\"0\""
            ),
            Some(vec![[g; 3], [c, c, b]])
        );
        assert_eq!(
            colours_3mf(
                &both,
                "",
                " pid=\"1\" p1=\"0\"",
                " pid=\"2\" p1=\"0\" p2=\"1\" p3=\"1\""
            ),
            Some(vec![[r; 3], [b, c, c]])
        );
        // A corner without a colour: none, and no error.
        for (res, object, a, b) in [
            (&both[..], "", "", " pid=\"1\" p1=\"0\""),
            (&both, " pid=\"1\" pindex=\"0\"", "", " pid=\"2\" p1=\"2\""),
            (&both, " pid=\"7\" pindex=\"0\"", "", ""),
            (
                "<basematerials id=\"1\"><base name=\"x\" displaycolor=\"red\"/></basematerials>",
                " pid=\"1\" pindex=\"0\"",
                "",
                "",
            ),
            (
                "<m:texture2dgroup id=\"1\" texid=\"5\"><m:tex2coord u=\"0\" v=\"0\"/></m:texture2dgroup>",
                " pid=\"1\" pindex=\"0\"",
                "",
                "",
            ),
        ] {
            assert_eq!(
                colours_3mf(res, object, a, b),
                None,
                "{object} {a} {b} {res}"
            );
        }
    }

    #[test]
    fn three_mf_components_and_items_are_placed_by_their_transforms() {
        let res = format!(
            "{}<object id=\"2\" type=\"model\"><components>\
             <component objectid=\"1\" transform=\"0 1 0 -1 0 0 0 0 1 10 0 0\"/>\
             <component objectid=\"1\"/></components></object>\n",
            triangle_object(1, "a&b \"c\"")
        );
        let parts = parse_3mf(
            &package(
                &res,
                "<item objectid=\"2\" transform=\"1 0 0 0 1 0 0 0 1 0 0 5\"/>",
            ),
            u64::MAX,
        )
        .unwrap();
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[0].name, "a&b \"c\"");
        // Rotated a quarter turn about z, moved 10 in x, then the item's 5 in z.
        assert_eq!(
            parts[0].positions,
            [[10.0, 0.0, 5.0], [10.0, 1.0, 5.0], [8.0, 0.0, 5.0]]
        );
        assert_eq!(
            parts[1].positions,
            [[0.0, 0.0, 5.0], [1.0, 0.0, 5.0], [0.0, 2.0, 5.0]]
        );
    }

    #[test]
    fn three_mf_cycles_missing_objects_and_twice_defined_ids_are_errors() {
        let cycle = "<object id=\"1\" type=\"model\"><components><component objectid=\"2\"/></components></object>\
                     <object id=\"2\" type=\"model\"><components><component objectid=\"1\"/></components></object>";
        let e = parse_3mf(&package(cycle, "<item objectid=\"1\"/>"), u64::MAX).unwrap_err();
        assert!(e.contains("nest deeper than 32"), "{e}");
        let e = parse_3mf(
            &package(&triangle_object(1, "x"), "<item objectid=\"7\"/>"),
            u64::MAX,
        )
        .unwrap_err();
        assert_eq!(e, "3MF refers to object 7, which is not defined");
        let twice = format!("{}{}", triangle_object(1, "x"), triangle_object(1, "y"));
        let e = parse_3mf(&package(&twice, ""), u64::MAX).unwrap_err();
        assert_eq!(e, "3MF object id 1 is defined twice");
        let e = parse_3mf(
            &package(
                &triangle_object(1, "x"),
                "<item objectid=\"1\" transform=\"1 0 0\"/>",
            ),
            u64::MAX,
        )
        .unwrap_err();
        assert!(e.ends_with("transform has 3 numbers, not 12"), "{e}");
        // Doubling at each of 30 levels: a billion copies, refused.
        let mut bomb = triangle_object(1, "x");
        for id in 2..32 {
            bomb.push_str(&format!(
                "<object id=\"{id}\" type=\"model\"><components><component objectid=\"{0}\"/><component objectid=\"{0}\"/></components></object>",
                id - 1
            ));
        }
        let e = parse_3mf(&package(&bomb, "<item objectid=\"31\"/>"), u64::MAX).unwrap_err();
        assert_eq!(
            e,
            "3MF components place 3221225472 vertices in all, more than the 134217728 futurist reads"
        );
    }

    #[test]
    fn prusaslicer_volumes_split_a_mesh_object_and_must_be_in_range() {
        // Two triangles on vertices 0..3 and 3..6; the item moves them 5 up.
        let corners = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let mesh = TriMesh {
            positions: [0.0, 1.0]
                .into_iter()
                .flat_map(|z| corners.map(|[x, y]| [x, y, z]))
                .collect(),
            triangles: vec![[0, 1, 2], [3, 4, 5]],
        };
        let with = |volumes: &str| {
            let mut model = model_start(6, 2, false, PARTS_APPLICATION);
            let open = "<object id=\"4\" type=\"model\" name=\"w\">";
            mesh_object(&mut model, open, &mesh, Props::None);
            let config = format!("<config><object id=\"4\">{volumes}</object></config>");
            let bytes = three_mf_package(model, 4, &[(SLIC3R_MODEL_CONFIG, config.into_bytes())]);
            let entries = unzip(&bytes).unwrap();
            let text = std::str::from_utf8(&entries["3D/3dmodel.model"]).unwrap();
            let moved = text.replace(
                "<item objectid=\"4\"/>",
                "<item objectid=\"4\" transform=\"1 0 0 0 1 0 0 0 1 0 0 5\"/>",
            );
            parse_3mf(
                &zip(&[
                    ("3D/3dmodel.model", moved.into_bytes()),
                    (SLIC3R_MODEL_CONFIG, entries[SLIC3R_MODEL_CONFIG].clone()),
                ]),
                u64::MAX,
            )
        };
        let parts = with(
            "<volume firstid=\"0\" lastid=\"0\"><metadata type=\"volume\" key=\"name\" value=\"a &amp; b\"/></volume>\
             <volume firstid=\"1\" lastid=\"1\"></volume>",
        )
        .unwrap();
        let names: Vec<&str> = parts.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["a & b", "w part 2"]);
        assert_eq!(parts[1].triangles, [[0, 1, 2]]);
        assert_eq!(
            parts[1].positions,
            [[0.0, 0.0, 6.0], [1.0, 0.0, 6.0], [0.0, 1.0, 6.0]]
        );
        // No volume of its own: the object whole.
        assert_eq!(with("").unwrap().len(), 1);
        let e = with("<volume firstid=\"1\" lastid=\"2\"/>").unwrap_err();
        assert_eq!(
            e,
            "Metadata/Slic3r_PE_model.config: object 4 has a volume of triangles 1..=2, but 2 triangles"
        );
        let e = with("<volume firstid=\"0\"/>").unwrap_err();
        assert!(e.ends_with(": no lastid"), "{e}");
    }

    #[test]
    fn xml_names_round_trip() {
        for s in ["plain", "a&b<c>\"d\" 'e'", "&amp; literal", "tab\there"] {
            let back = xml_unescape(&xml_escape(s));
            assert_eq!(back, s.replace('\t', "_"));
        }
        assert_eq!(xml_unescape("&#65;&#x42;&bogus;&"), "AB&bogus;&");
    }

    #[test]
    fn crc_of_a_known_string() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn zip_round_trips() {
        let z = zip(&[
            ("a.txt", b"hello hello hello".to_vec()),
            ("b/c", vec![7; 1000]),
        ]);
        let m = unzip_within(&z, &|_| true, u64::MAX).unwrap();
        assert_eq!(m["a.txt"], b"hello hello hello");
        assert_eq!(m["b/c"], vec![7; 1000]);
    }
}
