//! Wavefront OBJ: `v x y z` vertices (with `r g b` after them, 0..1, when
//! coloured), `f` faces (polygons as fans; `/` texture and normal indices
//! and negative indices are read), `o name` groups for parts. Other
//! statements are read past. Written text is deterministic: Rust's shortest
//! round-trip float form, six decimals for colour channels.

use super::{Format, MeshFormat, Part, RawPart, Rgb, one_line_name, push_fan, unit_channel};
use crate::error::{At, MeshReadError, Result};
use crate::limits::Limits;
use crate::mesh::TriMesh;

/// The OBJ format.
pub(super) struct Obj;

impl Format for Obj {
    fn extensions(&self) -> &'static [&'static str] {
        &["obj"]
    }

    fn write(&self, mesh: &TriMesh) -> Vec<u8> {
        obj_text(&[(None, mesh, None)])
    }

    fn write_coloured(&self, mesh: &TriMesh, colours: &[Rgb], _: Rgb) -> Result<Vec<u8>> {
        Ok(obj_text(&[(None, mesh, Some(colours))]))
    }

    fn write_parts(&self, parts: &[Part]) -> Result<Vec<u8>> {
        let per_vertex = super::part_colours(parts);
        Ok(obj_text(
            &parts
                .iter()
                .zip(&per_vertex)
                .map(|(p, c)| (Some(p.name.as_str()), p.mesh, Some(&c[..])))
                .collect::<Vec<_>>(),
        ))
    }

    fn read(&self, bytes: &[u8], _: &Limits) -> std::result::Result<Vec<RawPart>, MeshReadError> {
        let (positions, triangles, colours) = parse_obj(bytes)?;
        Ok(vec![RawPart::whole(positions, triangles, colours)])
    }

    fn vertex(&self, index: usize) -> At {
        At::Vertex {
            index: index + 1,
            from_one: true,
        }
    }
}

/// A rule an OBJ file breaks, at line `line` (from 1).
fn bad(line: usize, rule: impl Into<String>) -> MeshReadError {
    MeshReadError::new(Some(MeshFormat::Obj), rule).at(At::Line(line))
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

/// An OBJ's positions, triangles, and vertex colours when every vertex has
/// them.
type ObjMesh = (Vec<[f32; 3]>, Vec<[u32; 3]>, Option<Vec<Rgb>>);

fn parse_obj(bytes: &[u8]) -> std::result::Result<ObjMesh, MeshReadError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        MeshReadError::new(Some(MeshFormat::Obj), "OBJ is not UTF-8 text")
            .at(At::Byte(e.valid_up_to() as u64))
    })?;
    let (mut v, mut f) = (Vec::new(), Vec::new());
    // `v x y z r g b` colours, while every vertex so far has them.
    let mut colours = Some(Vec::new());
    for (n, line) in (1..).zip(text.lines()) {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                let c: Vec<f32> = w
                    .by_ref()
                    .take(3)
                    .map(str::parse)
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|e: std::num::ParseFloatError| bad(n, e.to_string()))?;
                let [x, y, z] = c[..] else {
                    return Err(bad(n, "vertex needs x y z"));
                };
                v.push([x, y, z]);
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
                    .map(|tok| face_index(tok, v.len()).map_err(|e| bad(n, e)))
                    .collect::<std::result::Result<_, _>>()?;
                push_fan(&idx, &mut f);
            }
            _ => {}
        }
    }
    Ok((v, f, colours))
}

/// A face's vertex `tok` (`i`, `i/t`, `i/t/n`, `i//n`; negative: from the
/// end of the `seen` vertices so far) as an index from 0.
fn face_index(tok: &str, seen: usize) -> std::result::Result<u32, String> {
    let i: i64 = tok
        .split('/')
        .next()
        .unwrap_or("")
        .parse()
        .map_err(|e: std::num::ParseIntError| e.to_string())?;
    let i = if i < 0 { seen as i64 + i } else { i - 1 };
    u32::try_from(i).map_err(|_| format!("bad index {tok}"))
}
