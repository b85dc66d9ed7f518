//! Mesh file formats printers and viewers use: binary STL, 3MF (unit
//! millimetre), OBJ, binary PLY, GLB (metres, +Y up, with normals and accessor
//! bounds). Writers are deterministic; readers weld bit-identical positions so
//! that what is checked is what a slicer sees.
//!
//! Colour ([`MeshFormat::coloured_bytes`], [`MeshFormat::parts_bytes`]):
//! every format but STL holds it. GLB stores `COLOR_0` as float RGB in
//! linear light, 3MF a materials-extension colour group, PLY `uchar red
//! green blue`, OBJ the common `v x y z r g b`. Several parts in one file:
//! a 3MF object whose mesh holds every part, with PrusaSlicer's volume
//! ranges beside it, a GLB node per part, OBJ `o` groups, and for PLY one
//! mesh coloured by part. Readers accept all of this: [`read_mesh`] reads
//! past the colours, [`read_mesh_coloured`] returns them per vertex (PLY,
//! OBJ, 3MF colour groups and base materials); [`read_mesh_parts`] gives a
//! 3MF's parts one by one (its objects, its components, or the volumes of
//! `Metadata/Slic3r_PE_model.config`). A reader's error is a
//! [`MeshReadError`]: the file, the format, where, and the rule broken.
//!
//! Each format is one file of this folder implementing the private
//! `Format` trait and one line of the `formats!` list in `mod.rs`, which
//! makes its [`MeshFormat`] variant. Each file's docs give its format's guarantees and limits; 3MF's
//! ZIP container is in `package.rs`.

use std::path::{Path, PathBuf};

use super::TriMesh;
use crate::error::{At, Error, MeshReadError, Result};
use crate::limits::Limits;

pub use crate::colour::palette::Rgb;
pub use glb::glb_container;
pub use stl::stl_bytes;
pub use threemf::unzip;

mod package;
mod records;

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

/// What a mesh file format does, one implementation per file of this
/// folder. Meshes are in the print frame (millimetres, +Z up).
trait Format: Sync {
    /// Its file extensions, lowercase.
    fn extensions(&self) -> &'static [&'static str];

    /// The file bytes of `mesh`.
    fn write(&self, mesh: &TriMesh) -> Vec<u8>;

    /// The file of `mesh` as fixed-size records after a header, for a
    /// format that can be written a piece at a time (the same bytes as
    /// `write`); `None` for one whose bytes are made whole.
    fn records<'a>(&self, _mesh: &'a TriMesh) -> Option<records::Records<'a>> {
        None
    }

    /// Whether it holds vertex colours; one that does not is never asked
    /// to write them or parts.
    fn holds_colour(&self) -> bool {
        true
    }

    /// The file bytes of `mesh` with `colours`, one per vertex (checked),
    /// and `base`, the colour for readers that ignore per-vertex colour.
    fn write_coloured(&self, mesh: &TriMesh, colours: &[Rgb], base: Rgb) -> Result<Vec<u8>>;

    /// The file bytes of `parts` (at least one, when the format holds
    /// colour), each in its colour.
    fn write_parts(&self, parts: &[Part]) -> Result<Vec<u8>>;

    /// Whether it can be read back as a mesh.
    fn reads(&self) -> bool {
        true
    }

    /// The parts of a file's `bytes`, read within `limits`: a format of
    /// one solid gives one part without a name. Indices and coordinates are
    /// checked after, by the caller.
    fn read(
        &self,
        bytes: &[u8],
        limits: &Limits,
    ) -> std::result::Result<Vec<RawPart>, MeshReadError>;

    /// How an error names vertex `index` (counting from 0 across the
    /// positions `read` gave).
    fn vertex(&self, index: usize) -> At {
        At::Vertex {
            index,
            from_one: false,
        }
    }
}

/// The formats: each line makes a [`MeshFormat`] variant (its docs above
/// it) and names the module (a file of this folder, declared here) and the
/// [`Format`] in it that implements the variant. A new format is a new file
/// and a new line here.
macro_rules! formats {
    ($($(#[doc = $doc:literal])* $variant:ident => $module:ident::$format:ident,)*) => {
        $(mod $module;)*

        /// A mesh format, chosen by file extension.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
        #[serde(rename_all = "lowercase")]
        pub enum MeshFormat {
            $($(#[doc = $doc])* $variant,)*
        }

        impl MeshFormat {
            /// Every format, in the order they are listed.
            pub const ALL: &[MeshFormat] = &[$(MeshFormat::$variant),*];

            /// The format's implementation.
            fn format(self) -> &'static dyn Format {
                match self {
                    $(MeshFormat::$variant => &$module::$format,)*
                }
            }
        }
    };
}

formats! {
    /// Binary STL (millimetres by convention).
    Stl => stl::Stl,
    /// 3D Manufacturing Format, unit millimetre.
    ThreeMf => threemf::ThreeMf,
    /// Wavefront OBJ.
    Obj => obj::Obj,
    /// Stanford PLY, binary little-endian.
    Ply => ply::Ply,
    /// Binary glTF, metres, +Y up.
    Glb => glb::Glb,
}

/// Why colour cannot go into a format that holds none (STL), and what to
/// do instead.
pub const NO_COLOUR: &str = "STL holds no colour: write .3mf, .glb, .ply or .obj, or use `colour` bands N (one STL per band)";

impl MeshFormat {
    /// The format for a path's extension, if it is a mesh format.
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Self::ALL
            .iter()
            .copied()
            .find(|f| f.format().extensions().contains(&ext.as_str()))
    }

    /// File bytes of `mesh` (print frame, millimetres, +Z up).
    pub fn bytes(self, mesh: &TriMesh) -> Vec<u8> {
        self.format().write(mesh)
    }

    /// Writes the file of `mesh` into a new file at `path` (the bytes of
    /// [`MeshFormat::bytes`]). STL and PLY are streamed: made and written a
    /// megabyte piece at a time, so a large mesh's file is never held
    /// whole beside the mesh; the other formats' bytes are made whole first.
    ///
    /// # Errors
    /// File system errors.
    pub fn write_file(self, mesh: &TriMesh, path: &Path) -> Result<()> {
        match self.format().records(mesh) {
            Some(r) => r.write_to(path),
            None => super::export::write_new(path, &self.bytes(mesh)),
        }
    }

    /// Whether the format holds vertex colours (all but STL).
    pub fn holds_colour(self) -> bool {
        // What a format that cannot is told: [`NO_COLOUR`].
        self.format().holds_colour()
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
        self.format().write_coloured(mesh, colours, base)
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
    ///   user picks an extruder per part. (Components without this config
    ///   give an object per part, each dropped.)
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
        let format = self.format();
        // A format without colour refuses parts in its own words.
        if format.holds_colour() && parts.is_empty() {
            return Err(Error::Invalid("no parts to write".into()));
        }
        format.write_parts(parts)
    }
}

/// Each part's colour, once per vertex.
fn part_colours(parts: &[Part]) -> Vec<Vec<Rgb>> {
    parts
        .iter()
        .map(|p| vec![p.colour; p.mesh.positions.len()])
        .collect()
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

/// A name on one line, for formats whose names end at the line's end:
/// control characters as `_`.
fn one_line_name(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_control() { '_' } else { c })
        .collect()
}

/// Appends the fan triangulation of polygon `idx` to `f`.
fn push_fan(idx: &[u32], f: &mut Vec<[u32; 3]>) {
    for j in 2..idx.len() {
        f.push([idx[0], idx[j - 1], idx[j]]);
    }
}

/// A colour channel of 0..1 as 8 bits; none when it is not a number.
fn unit_channel(v: f64) -> Option<u8> {
    v.is_finite()
        .then(|| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// One mesh as a reader found it: a name (none: the file's stem), positions
/// and triangles (indices into this part's positions), and each triangle's
/// corner colours when every corner has one.
#[derive(Debug)]
struct RawPart {
    name: Option<String>,
    positions: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    colours: Option<Vec<[Rgb; 3]>>,
}

impl RawPart {
    /// The one part of a file of one solid, with its per-vertex colours
    /// as corner colours (none when a corner's vertex has none: an index
    /// out of range, refused later).
    fn whole(
        positions: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
        colours: Option<Vec<Rgb>>,
    ) -> Self {
        let colours = colours.and_then(|colours| {
            triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| colours.get(i as usize).copied());
                    Some([a?, b?, c?])
                })
                .collect()
        });
        RawPart {
            name: None,
            positions,
            triangles,
            colours,
        }
    }
}

/// Reads any supported mesh file (STL, 3MF, OBJ, PLY), welding
/// bit-identical positions the same way for every format (as a slicer
/// does): triangles that collapse are kept, so the check counts them. A 3MF
/// of several objects (or of components) gives all of them in one mesh.
/// The limits are [`Limits::from_env`]'s.
///
/// # Errors
/// Unknown extension, unreadable or malformed file ([`Error::MeshRead`]),
/// a [`Limits`] passed.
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
        .map(|p| {
            let name = p.name.unwrap_or_default();
            (name, TriMesh::weld(&p.positions, &p.triangles))
        })
        .collect())
}

/// The parts of a mesh file, named, their coordinates finite, their
/// indices in range and their triangles within `limits`.
fn read_parts(path: &Path, limits: &Limits) -> Result<Vec<RawPart>> {
    let Some(format) = MeshFormat::from_path(path) else {
        let readable: Vec<String> = MeshFormat::ALL
            .iter()
            .filter(|f| f.format().reads())
            .flat_map(|f| f.format().extensions().iter().map(|e| format!(".{e}")))
            .collect();
        let (last, rest) = readable.split_last().expect("a format that reads");
        let rule = format!("unknown mesh format (use {} or {last})", rest.join(", "));
        return Err(MeshReadError::new(None, rule).path(path).into());
    };
    let bytes = crate::limits::read_input(path, limits, None)?;
    let mut parts = format
        .format()
        .read(&bytes, limits)
        .map_err(|e| e.path(path))?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    for p in &mut parts {
        p.name = p
            .name
            .take()
            .or_else(|| stem.clone())
            .or(Some(String::new()));
    }
    checked(format, &parts).map_err(|e| e.path(path))?;
    let total: usize = parts.iter().map(|p| p.triangles.len()).sum();
    crate::limits::check_count(total, limits.triangles, "triangles", "TRIANGLES")
        .map_err(|e| MeshReadError::new(Some(format), e.to_string()).path(path))?;
    Ok(parts)
}

/// `Ok` when every part's coordinates are finite and its triangles'
/// indices in range.
fn checked(format: MeshFormat, parts: &[RawPart]) -> std::result::Result<(), MeshReadError> {
    let several = parts.len() > 1;
    for part in parts {
        let (positions, triangles) = (&part.positions, &part.triangles);
        let bad = |rule: String, at: At| {
            let e = MeshReadError::new(Some(format), rule).at(at);
            match (&part.name, several) {
                // Which part, when there are several (3MF objects).
                (Some(name), true) => e.object(name.clone()),
                _ => e,
            }
        };
        if let Some(i) = positions
            .iter()
            .position(|p| p.iter().any(|c| !c.is_finite()))
        {
            let [x, y, z] = positions[i];
            return Err(bad(
                format!("has a coordinate that is not a finite number ({x}, {y}, {z})"),
                format.format().vertex(i),
            ));
        }
        if let Some(k) = triangles
            .iter()
            .position(|t| t.iter().any(|&i| i as usize >= positions.len()))
        {
            return Err(bad(
                format!(
                    "{:?} refers past the {} vertices",
                    triangles[k],
                    positions.len()
                ),
                At::Triangle(k),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every format's file is its bytes, the streamed ones (STL, PLY) over
    /// several pieces.
    #[test]
    fn a_written_file_is_the_formats_bytes() {
        let s = crate::synth::Shape::icosphere(10.0, 6);
        let mesh = TriMesh {
            positions: s.positions,
            triangles: s
                .indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect(),
        };
        assert!(mesh.triangles.len() * 50 > 2 * records::PIECE);
        let dir = tempfile::tempdir().unwrap();
        for &f in MeshFormat::ALL {
            let path = dir
                .path()
                .join(format!("ball.{}", f.format().extensions()[0]));
            f.write_file(&mesh, &path).unwrap();
            assert_eq!(std::fs::read(&path).unwrap(), f.bytes(&mesh), "{f:?}");
        }
    }
}
