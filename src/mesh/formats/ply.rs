//! Stanford PLY. Written: binary little-endian, `float x y z` (and `uchar
//! red green blue` when coloured) vertices, `list uchar uint
//! vertex_indices` faces. Read: ASCII or binary little-endian, any scalar
//! vertex properties (x, y, z float or double; red, green, blue uchar,
//! float or double, 0..1 for the floats), polygon faces as fans, elements
//! after the faces read past. The header's counts are claims: nothing is
//! reserved past what the body can hold.

use super::records::Records;
use super::{Format, MeshFormat, Part, RawPart, Rgb, push_fan, unit_channel};
use crate::error::{At, MeshReadError, Result};
use crate::limits::Limits;
use crate::mesh::TriMesh;

/// The PLY format.
pub(super) struct Ply;

impl Format for Ply {
    fn extensions(&self) -> &'static [&'static str] {
        &["ply"]
    }

    fn write(&self, mesh: &TriMesh) -> Vec<u8> {
        ply_with(mesh, None)
    }

    fn records<'a>(&self, mesh: &'a TriMesh) -> Option<Records<'a>> {
        Some(ply_records(mesh, None))
    }

    fn write_coloured(&self, mesh: &TriMesh, colours: &[Rgb], _: Rgb) -> Result<Vec<u8>> {
        Ok(ply_with(mesh, Some(colours)))
    }

    /// One mesh, its vertices coloured by part.
    fn write_parts(&self, parts: &[Part]) -> Result<Vec<u8>> {
        let colours = super::part_colours(parts).concat();
        Ok(ply_with(&super::joined(parts), Some(&colours)))
    }

    fn read(&self, bytes: &[u8], _: &Limits) -> std::result::Result<Vec<RawPart>, MeshReadError> {
        let (positions, triangles, colours) = parse_ply(bytes)?;
        Ok(vec![RawPart::whole(positions, triangles, colours)])
    }
}

/// A rule a PLY file breaks.
fn bad(rule: impl Into<String>) -> MeshReadError {
    MeshReadError::new(Some(MeshFormat::Ply), rule)
}

/// Binary PLY bytes, with `uchar red green blue` after `x y z` when there
/// are colours (one per vertex).
fn ply_with(mesh: &TriMesh, colours: Option<&[Rgb]>) -> Vec<u8> {
    ply_records(mesh, colours).bytes()
}

/// Binary PLY as records: the header, a vertex record (12 bytes, 15 with
/// colour) per vertex, a face record (13 bytes) per triangle.
fn ply_records<'a>(mesh: &'a TriMesh, colours: Option<&'a [Rgb]>) -> Records<'a> {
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
    let vertex = if colours.is_some() { 15 } else { 12 };
    Records::new(header.into_bytes())
        .run(mesh.positions.len(), vertex, move |k, out| {
            for (c, at) in mesh.positions[k].iter().zip([0, 4, 8]) {
                out[at..at + 4].copy_from_slice(&c.to_le_bytes());
            }
            if let Some(c) = colours {
                out[12..15].copy_from_slice(&c[k]);
            }
        })
        .run(mesh.triangles.len(), 13, |k, out| {
            out[0] = 3;
            for (i, at) in mesh.triangles[k].iter().zip([1, 5, 9]) {
                out[at..at + 4].copy_from_slice(&i.to_le_bytes());
            }
        })
}

/// A PLY's positions, triangles, and vertex colours when every vertex has
/// them.
type PlyMesh = (Vec<[f32; 3]>, Vec<[u32; 3]>, Option<Vec<Rgb>>);

fn parse_ply(bytes: &[u8]) -> std::result::Result<PlyMesh, MeshReadError> {
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .ok_or_else(|| bad("PLY without end_header"))?
        + 11;
    let header = std::str::from_utf8(&bytes[..end])
        .map_err(|e| bad("PLY header is not text").at(At::Byte(e.valid_up_to() as u64)))?;
    let h = ply_header(header)?;
    if h.binary {
        ply_binary(&bytes[end..], end, &h)
    } else {
        let text = std::str::from_utf8(&bytes[end..]).map_err(|e| {
            bad("PLY body is not text").at(At::Byte((end + e.valid_up_to()) as u64))
        })?;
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

/// A PLY header as it is read, line by line.
#[derive(Default)]
struct HeaderScan {
    vertices: usize,
    faces: usize,
    binary: Option<bool>,
    vertex_sizes: Vec<usize>,
    xyz: [Option<(usize, bool)>; 3],
    rgb: [Option<(usize, PlyChannel)>; 3],
    /// The element whose properties follow.
    element: &'static str,
    /// Whether the face element has begun.
    seen_face: bool,
}

impl HeaderScan {
    /// Reads one header line.
    fn line(&mut self, line: &str) -> std::result::Result<(), String> {
        let w: Vec<&str> = line.split_whitespace().collect();
        match (w.as_slice(), self.element) {
            (["format", "ascii", ..], _) => self.binary = Some(false),
            (["format", "binary_little_endian", ..], _) => self.binary = Some(true),
            (["format", f, ..], _) => {
                return Err(format!(
                    "PLY format {f} is not supported (futurist reads ascii and binary_little_endian)"
                ));
            }
            (["element", "vertex", n], _) => {
                self.vertices = n
                    .parse()
                    .map_err(|_| format!("bad PLY vertex count {n:?}"))?;
                self.element = "vertex";
            }
            (["element", "face", n], _) => {
                self.faces = n.parse().map_err(|_| format!("bad PLY face count {n:?}"))?;
                self.element = "face";
                self.seen_face = true;
            }
            (["element", name, ..], _) if !self.seen_face => {
                return Err(format!(
                    "PLY element {name} before the faces is not supported (futurist reads vertex and face)"
                ));
            }
            (["element", ..], _) => self.element = "ignored",
            (["property", "list", ..], "vertex") => {
                return Err("PLY vertex list properties are not supported".into());
            }
            (["property", t, name, ..], "vertex") => self.vertex_property(t, name)?,
            (
                [
                    "property",
                    "list",
                    "uchar" | "uint8",
                    "int" | "uint" | "int32" | "uint32",
                    "vertex_indices" | "vertex_index",
                ],
                "face",
            ) => {}
            (["property", ..], "face") => {
                return Err(format!(
                    "PLY face property {line:?} is not supported (futurist reads one list uchar int vertex_indices)"
                ));
            }
            _ => {}
        }
        Ok(())
    }

    /// Reads vertex property `name` of type `t`.
    fn vertex_property(&mut self, t: &str, name: &str) -> std::result::Result<(), String> {
        let size =
            ply_size(t).ok_or_else(|| format!("PLY vertex property type {t} is not supported"))?;
        let k = self.vertex_sizes.len();
        if let Some(axis) = ["x", "y", "z"].iter().position(|a| *a == name) {
            if size < 4 {
                return Err(format!("PLY vertex {name} is {t}, not float or double"));
            }
            self.xyz[axis] = Some((k, size == 8));
        }
        if let Some(channel) = ["red", "green", "blue"].iter().position(|c| *c == name) {
            self.rgb[channel] = match t {
                "uchar" | "uint8" => Some(PlyChannel::Byte),
                "float" | "float32" => Some(PlyChannel::Float),
                "double" | "float64" => Some(PlyChannel::Double),
                _ => None,
            }
            .map(|c| (k, c));
        }
        self.vertex_sizes.push(size);
        Ok(())
    }
}

fn ply_header(header: &str) -> std::result::Result<PlyHeader, MeshReadError> {
    let mut scan = HeaderScan::default();
    for (n, line) in (1..).zip(header.lines()) {
        scan.line(line).map_err(|e| bad(e).at(At::Line(n)))?;
    }
    let binary = scan
        .binary
        .ok_or_else(|| bad("PLY header has no format line"))?;
    let [Some(x), Some(y), Some(z)] = scan.xyz else {
        return Err(bad("PLY vertices need float x, y, z"));
    };
    Ok(PlyHeader {
        vertices: scan.vertices,
        faces: scan.faces,
        binary,
        vertex_sizes: scan.vertex_sizes,
        xyz: [x, y, z],
        rgb: match scan.rgb {
            [Some(r), Some(g), Some(b)] => Some([r, g, b]),
            _ => None,
        },
    })
}

/// A binary little-endian PLY body, `start` bytes into the file.
fn ply_binary(
    body: &[u8],
    start: usize,
    h: &PlyHeader,
) -> std::result::Result<PlyMesh, MeshReadError> {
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
            Err(bad("PLY body is truncated").at(At::Byte((start + body.len()) as u64)))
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
        let idx: Vec<u32> = body[at..at + 4 * k]
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        at += 4 * k;
        push_fan(&idx, &mut f);
    }
    Ok((v, f, colours))
}

/// An ASCII PLY body.
fn ply_ascii(text: &str, h: &PlyHeader) -> std::result::Result<PlyMesh, MeshReadError> {
    // The header's counts are claims: reserve only what the body can hold.
    let (mut v, mut f) = (
        Vec::with_capacity(h.vertices.min(text.len() / 6)),
        Vec::with_capacity(h.faces.min(text.len() / 8)),
    );
    let mut colours = h.rgb.map(|_| Vec::with_capacity(v.capacity()));
    let mut lines = text.lines();
    let n = h.vertex_sizes.len();
    for k in 0..h.vertices {
        let vertex = At::Vertex {
            index: k,
            from_one: false,
        };
        let words: Vec<&str> = lines
            .next()
            .ok_or_else(|| bad("PLY truncated"))?
            .split_whitespace()
            .collect();
        if words.len() < n {
            return Err(bad(format!(
                "has {} values, not the {n} its properties say",
                words.len()
            ))
            .at(vertex));
        }
        let c = |(i, double): (usize, bool)| {
            let parsed = if double {
                words[i].parse::<f64>().map(|c| c as f32).ok()
            } else {
                words[i].parse::<f32>().ok()
            };
            parsed.ok_or_else(|| bad("is not a number").at(vertex.clone()))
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
        let face = |rule: &str| bad(rule).at(At::Face(k));
        let idx: Vec<u32> = lines
            .next()
            .ok_or_else(|| bad("PLY truncated"))?
            .split_whitespace()
            .map(str::parse)
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| face("has an index that is not a whole number from 0"))?;
        if idx.first().is_none_or(|&n| n as usize != idx.len() - 1) {
            return Err(face("does not hold the number of indices its count says"));
        }
        push_fan(&idx[1..], &mut f);
    }
    Ok((v, f, colours))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The message of a PLY reader's error.
    fn refused(bytes: &[u8]) -> String {
        parse_ply(bytes).unwrap_err().to_string()
    }

    #[test]
    fn a_ply_header_that_lies_gets_an_error_not_an_abort() {
        let huge = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000000\n\
                    property float x\nproperty float y\nproperty float z\n\
                    element face 1000000000000000\nproperty list uchar int vertex_indices\n\
                    end_header\n";
        let mut bytes = huge.as_bytes().to_vec();
        bytes.extend([0u8; 24]);
        assert_eq!(
            refused(&bytes),
            format!("byte {}: PLY body is truncated", bytes.len())
        );
        let ascii = huge.replace("binary_little_endian", "ascii");
        assert_eq!(refused(ascii.as_bytes()), "PLY truncated");
    }

    #[test]
    fn an_ascii_ply_vertex_short_of_coordinates_is_an_error() {
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
                    property float z\nelement face 0\nproperty list uchar int vertex_indices\n\
                    end_header\n0 0 0\n1 2\n";
        let e = parse_ply(text.as_bytes()).unwrap_err();
        assert_eq!(
            e.at,
            Some(At::Vertex {
                index: 1,
                from_one: false
            })
        );
        assert_eq!(
            e.to_string(),
            "vertex 1 (counting from 0, as its triangles do) has 2 values, not the 3 its properties say"
        );
    }

    #[test]
    fn a_ply_header_error_names_its_line() {
        let text =
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar int x\nend_header\n";
        let e = parse_ply(text.as_bytes()).unwrap_err();
        assert_eq!(e.format, Some(MeshFormat::Ply));
        assert_eq!(
            e.to_string(),
            "line 4: PLY vertex list properties are not supported"
        );
    }
}
