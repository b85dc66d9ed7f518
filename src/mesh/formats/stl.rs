//! Binary STL (written) and binary or ASCII STL (read): triangles only, no
//! colour, millimetres by convention. The 80-byte header is fixed, so the
//! same mesh gives the same bytes; facet normals come from the winding.

use super::records::Records;
use super::{Format, NO_COLOUR, Part, RawPart, Rgb};
use crate::error::{At, Error, MeshReadError, Result};
use crate::limits::Limits;
use crate::mesh::TriMesh;

/// The STL format.
pub(super) struct Stl;

impl Format for Stl {
    fn extensions(&self) -> &'static [&'static str] {
        &["stl"]
    }

    fn write(&self, mesh: &TriMesh) -> Vec<u8> {
        stl_bytes(mesh)
    }

    fn records<'a>(&self, mesh: &'a TriMesh) -> Option<Records<'a>> {
        Some(stl_records(mesh))
    }

    fn holds_colour(&self) -> bool {
        false
    }

    fn write_coloured(&self, _: &TriMesh, _: &[Rgb], _: Rgb) -> Result<Vec<u8>> {
        Err(Error::Invalid(NO_COLOUR.into()))
    }

    fn write_parts(&self, _: &[Part]) -> Result<Vec<u8>> {
        Err(Error::Invalid(
            "STL holds one uncoloured solid: write one STL per part (see band_paths), or use .3mf, .glb, .ply or .obj".into(),
        ))
    }

    fn read(&self, bytes: &[u8], _: &Limits) -> std::result::Result<Vec<RawPart>, MeshReadError> {
        let corners = parse_stl(bytes)?;
        let triangles = (0..corners.len() as u32 / 3)
            .map(|f| [3 * f, 3 * f + 1, 3 * f + 2])
            .collect();
        Ok(vec![RawPart::whole(corners, triangles, None)])
    }

    fn vertex(&self, index: usize) -> At {
        At::Corner {
            facet: index / 3 + 1,
            corner: index % 3 + 1,
        }
    }
}

/// A rule an STL file breaks.
fn bad(rule: impl Into<String>) -> MeshReadError {
    MeshReadError::new(Some(super::MeshFormat::Stl), rule)
}

/// Binary STL bytes: a fixed 80-byte header, facet normals from the winding.
/// Deterministic: the same mesh gives the same bytes.
pub fn stl_bytes(mesh: &TriMesh) -> Vec<u8> {
    stl_records(mesh).bytes()
}

/// The binary STL of `mesh` as records: the 84-byte header, then a facet
/// of 50 bytes per triangle (its normal from the winding, its corners, 0 in
/// the attribute bytes).
pub(super) fn stl_records(mesh: &TriMesh) -> Records<'_> {
    let mut header = vec![b' '; 80];
    let tag = b"futurist binary STL, units: millimetres, +Z up";
    header[..tag.len()].copy_from_slice(tag);
    header.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    Records::new(header).run(mesh.triangles.len(), 50, |i, f| {
        let t = mesh.triangles[i];
        let [a, b, c] = t.map(|i| glam::Vec3::from(mesh.positions[i as usize]));
        let n = (b - a).cross(c - a).normalize_or_zero();
        for (v, at) in [n, a, b, c].into_iter().zip((0..48).step_by(12)) {
            for k in 0..3 {
                f[at + 4 * k..at + 4 * k + 4].copy_from_slice(&v[k].to_le_bytes());
            }
        }
    })
}

/// A binary or ASCII STL's corners, three per facet.
fn parse_stl(bytes: &[u8]) -> std::result::Result<Vec<[f32; 3]>, MeshReadError> {
    let binary_len = bytes
        .get(80..84)
        .map(|b| 84 + 50 * u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    if binary_len == Some(bytes.len()) {
        let f32_at = |at: usize| {
            f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
        };
        return Ok((84..bytes.len())
            .step_by(50)
            .flat_map(|f| (1..4).map(move |v| f + 12 * v))
            .map(|at| [0, 1, 2].map(|k| f32_at(at + 4 * k)))
            .collect());
    }
    if bytes.starts_with(b"solid")
        && let Ok(text) = std::str::from_utf8(bytes)
    {
        return ascii_corners(text);
    }
    Err(bad(match binary_len {
        Some(n) => format!(
            "not an STL: binary header says {n} bytes, file has {}",
            bytes.len()
        ),
        None => "not an STL: too short".into(),
    }))
}

/// The corners of an ASCII STL's `vertex` lines.
fn ascii_corners(text: &str) -> std::result::Result<Vec<[f32; 3]>, MeshReadError> {
    let mut corners = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        if w.next() == Some("vertex") {
            let v: Vec<f32> = w
                .map(str::parse)
                .collect::<std::result::Result<_, _>>()
                .map_err(|e| bad(format!("bad vertex line {line:?}: {e}")).at(At::Line(n + 1)))?;
            let [x, y, z] = v[..] else {
                return Err(bad(format!("bad vertex line {line:?}")).at(At::Line(n + 1)));
            };
            corners.push([x, y, z]);
        }
    }
    if !corners.len().is_multiple_of(3) {
        return Err(bad("ASCII STL facet without three vertices"));
    }
    Ok(corners)
}
