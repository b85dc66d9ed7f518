//! Mesh file formats printers and viewers use: binary STL, 3MF (unit
//! millimetre), OBJ, binary PLY, GLB (metres, +Y up, with normals and accessor
//! bounds). Writers are deterministic; readers weld bit-identical positions so
//! that what is checked is what a slicer sees.

use std::collections::HashMap;
use std::path::Path;

use glam::Vec3;

use super::TriMesh;
use crate::error::{Error, Result};
use crate::limits::Limits;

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
}

/// Positions and triangles as a reader found them, or what was wrong.
type Parsed = std::result::Result<(Vec<[f32; 3]>, Vec<[u32; 3]>), String>;

/// Reads any supported mesh file (STL, 3MF, OBJ, PLY), welding
/// bit-identical positions the same way for every format (as a slicer
/// does): triangles that collapse are kept, so the check counts them. The
/// limits are [`Limits::from_env`]'s.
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
    let bad = |m: String| Error::Invalid(format!("{}: {m}", path.display()));
    let format = MeshFormat::from_path(path)
        .ok_or_else(|| bad("unknown mesh format (use .stl, .3mf, .obj or .ply)".into()))?;
    let bytes = crate::limits::read_input(path, limits, None)?;
    let (positions, triangles) = match format {
        MeshFormat::Stl => parse_stl(&bytes).map_err(bad)?,
        MeshFormat::ThreeMf => parse_3mf(&bytes, limits.inflated_bytes).map_err(bad)?,
        MeshFormat::Obj => parse_obj(&bytes).map_err(bad)?,
        MeshFormat::Ply => parse_ply(&bytes).map_err(bad)?,
        MeshFormat::Glb => {
            return Err(bad(
                "reading GLB meshes back is not supported by check; use futurist inspect".into(),
            ));
        }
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
            "{which} has a coordinate that is not a finite number ({x}, {y}, {z})"
        )));
    }
    crate::limits::check_count(triangles.len(), limits.triangles, "triangles", "TRIANGLES")
        .map_err(|e| bad(e.to_string()))?;
    if let Some(t) = triangles
        .iter()
        .find(|t| t.iter().any(|&i| i as usize >= positions.len()))
    {
        return Err(bad(format!(
            "face {t:?} refers past the {} vertices",
            positions.len()
        )));
    }
    Ok(TriMesh::weld(&positions, &triangles))
}

/// Binary STL bytes: a fixed 80-byte header, facet normals from the winding.
/// Deterministic: the same mesh gives the same bytes.
pub fn stl_bytes(mesh: &TriMesh) -> Vec<u8> {
    let mut out = Vec::with_capacity(84 + mesh.triangles.len() * 50);
    let mut header = [b' '; 80];
    let tag = b"futurist binary STL, units: millimetres, +Z up";
    header[..tag.len()].copy_from_slice(tag);
    out.extend_from_slice(&header);
    out.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| glam::Vec3::from(mesh.positions[i as usize]));
        let n = (b - a).cross(c - a).normalize_or_zero();
        for v in [n, a, b, c] {
            for k in 0..3 {
                out.extend_from_slice(&v[k].to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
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
    Ok((corners, triangles))
}

fn obj_bytes(mesh: &TriMesh) -> Vec<u8> {
    use std::fmt::Write;
    let mut s = String::with_capacity(mesh.positions.len() * 36 + mesh.triangles.len() * 24);
    s.push_str("# futurist OBJ, units: millimetres, +Z up\n");
    for p in &mesh.positions {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    for t in &mesh.triangles {
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s.into_bytes()
}

fn parse_obj(bytes: &[u8]) -> Parsed {
    let text = std::str::from_utf8(bytes).map_err(|_| "OBJ is not UTF-8 text".to_string())?;
    let (mut v, mut f) = (Vec::new(), Vec::new());
    for (n, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                let c: Vec<f32> = w
                    .take(3)
                    .map(str::parse)
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|e| format!("line {}: {e}", n + 1))?;
                if c.len() != 3 {
                    return Err(format!("line {}: vertex needs x y z", n + 1));
                }
                v.push([c[0], c[1], c[2]]);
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
    Ok((v, f))
}

fn ply_bytes(mesh: &TriMesh) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment futurist, units: millimetres, +Z up\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        mesh.positions.len(),
        mesh.triangles.len()
    );
    let mut out = header.into_bytes();
    for p in &mesh.positions {
        for c in p {
            out.extend_from_slice(&c.to_le_bytes());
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
    /// Float properties per vertex (x, y, z first).
    vertex_props: usize,
}

fn ply_header(header: &str) -> std::result::Result<PlyHeader, String> {
    let (mut nv, mut nf, mut binary) = (0usize, 0usize, None);
    let mut vertex_props = 0usize;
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
            ["property", "float" | "float32", ..] if element == "vertex" => vertex_props += 1,
            ["property", t, ..] if element == "vertex" => {
                return Err(format!("PLY vertex property type {t} is not supported"));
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
    if vertex_props < 3 {
        return Err("PLY vertices need float x, y, z".into());
    }
    Ok(PlyHeader {
        vertices: nv,
        faces: nf,
        binary,
        vertex_props,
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
    // The header's counts are claims: reserve only what the body can hold.
    let (mut v, mut f) = (
        Vec::with_capacity(h.vertices.min(body.len() / (4 * h.vertex_props))),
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
    let rd = |at: usize| f32::from_le_bytes([body[at], body[at + 1], body[at + 2], body[at + 3]]);
    for _ in 0..h.vertices {
        need(at, 4 * h.vertex_props)?;
        v.push([rd(at), rd(at + 4), rd(at + 8)]);
        at += 4 * h.vertex_props;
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
    Ok((v, f))
}

/// An ASCII PLY body.
fn ply_ascii(text: &str, h: &PlyHeader) -> Parsed {
    // The header's counts are claims: reserve only what the body can hold.
    let (mut v, mut f) = (
        Vec::with_capacity(h.vertices.min(text.len() / 6)),
        Vec::with_capacity(h.faces.min(text.len() / 8)),
    );
    let mut lines = text.lines();
    for k in 0..h.vertices {
        let c: Vec<f32> = ply_numbers(lines.next(), 0, 3, "bad PLY vertex")?;
        let [x, y, z] = c[..] else {
            return Err(format!("PLY vertex {k} has {} coordinates, not 3", c.len()));
        };
        v.push([x, y, z]);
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
    Ok((v, f))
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

/// The entries of a ZIP archive (stored or deflated) whose names `want`
/// accepts. Nothing is inflated past the size the directory declares for
/// it, and the declared sizes together may not pass `limit` bytes: both are
/// checked before inflating, so a small archive cannot fill memory.
fn unzip(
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
    use std::fmt::Write;
    let mut model =
        String::with_capacity(mesh.positions.len() * 48 + mesh.triangles.len() * 40 + 512);
    model.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<model unit=\"millimeter\" xml:lang=\"en-US\" xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\">\n<metadata name=\"Application\">futurist</metadata>\n<resources>\n<object id=\"1\" type=\"model\">\n<mesh>\n<vertices>\n");
    for p in &mesh.positions {
        let _ = writeln!(
            model,
            "<vertex x=\"{}\" y=\"{}\" z=\"{}\"/>",
            p[0], p[1], p[2]
        );
    }
    model.push_str("</vertices>\n<triangles>\n");
    for t in &mesh.triangles {
        let _ = writeln!(
            model,
            "<triangle v1=\"{}\" v2=\"{}\" v3=\"{}\"/>",
            t[0], t[1], t[2]
        );
    }
    model.push_str("</triangles>\n</mesh>\n</object>\n</resources>\n<build>\n<item objectid=\"1\"/>\n</build>\n</model>\n");
    let types = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Types xmlns=\"http://schemas.openxmlformats.org/package/2006/content-types\"><Default Extension=\"rels\" ContentType=\"application/vnd.openxmlformats-package.relationships+xml\"/><Default Extension=\"model\" ContentType=\"application/vnd.ms-package.3dmanufacturing-3dmodel+xml\"/></Types>\n";
    let rels = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\"><Relationship Target=\"/3D/3dmodel.model\" Id=\"rel0\" Type=\"http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel\"/></Relationships>\n";
    zip(&[
        ("[Content_Types].xml", types.as_bytes().to_vec()),
        ("_rels/.rels", rels.as_bytes().to_vec()),
        ("3D/3dmodel.model", model.into_bytes()),
    ])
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

fn parse_3mf(bytes: &[u8], inflated: u64) -> Parsed {
    let entries = unzip(bytes, &|n| n.ends_with(".model"), inflated)?;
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
    let (mut v, mut f) = (Vec::new(), Vec::new());
    // The next '>' after each '<', found once for all the '<' before it (linear).
    let mut end = 0;
    for (i, _) in text.match_indices('<') {
        if end <= i {
            end = i + text[i..].find('>').ok_or("unterminated XML tag")?;
        }
        let tag = &text[i..end];
        let num = |n: &str| attr(tag, n).ok_or_else(|| format!("{}>: no {n}", excerpt(tag)));
        if tag.starts_with("<vertex ") {
            let c = |n: &str| -> std::result::Result<f32, String> {
                num(n)?
                    .parse::<f32>()
                    .map(|x| x * scale)
                    .map_err(|e| format!("3MF vertex {}: {n}: {e}", v.len()))
            };
            v.push([c("x")?, c("y")?, c("z")?]);
        } else if tag.starts_with("<triangle ") {
            let c = |n: &str| -> std::result::Result<u32, String> {
                num(n)?
                    .parse::<u32>()
                    .map_err(|e| format!("3MF triangle {}: {n}: {e}", f.len()))
            };
            f.push([c("v1")?, c("v2")?, c("v3")?]);
        }
    }
    Ok((v, f))
}

fn glb_bytes(mesh: &TriMesh) -> Vec<u8> {
    // Print frame (mm, +Z up) -> glTF (m, +Y up): (x, y, z) -> (x, z, -y) / 1000.
    let to_gltf = |p: [f32; 3]| Vec3::new(p[0], p[2], -p[1]) * 0.001;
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
    let mut bin: Vec<u8> = Vec::with_capacity(pos.len() * 24 + mesh.triangles.len() * 12);
    for p in &pos {
        bin.extend(p.to_array().iter().flat_map(|c| c.to_le_bytes()));
    }
    let nrm_at = bin.len();
    for n in &normals {
        bin.extend(n.to_array().iter().flat_map(|c| c.to_le_bytes()));
    }
    let idx_at = bin.len();
    for t in &mesh.triangles {
        bin.extend(t.iter().flat_map(|i| i.to_le_bytes()));
    }
    let doc = serde_json::json!({
        "asset": {"version": "2.0", "generator": "futurist"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "sculpture"}],
        "meshes": [{"name": "sculpture", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "mode": 4}]}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": nrm_at, "target": 34962},
            {"buffer": 0, "byteOffset": nrm_at, "byteLength": idx_at - nrm_at, "target": 34962},
            {"buffer": 0, "byteOffset": idx_at, "byteLength": bin.len() - idx_at, "target": 34963},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": pos.len(), "type": "VEC3", "min": lo.to_array(), "max": hi.to_array()},
            {"bufferView": 1, "componentType": 5126, "count": pos.len(), "type": "VEC3"},
            {"bufferView": 2, "componentType": 5125, "count": mesh.triangles.len() * 3, "type": "SCALAR"},
        ],
    });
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
            "PLY vertex 1 has 2 coordinates, not 3"
        );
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
        let m = unzip(&z, &|_| true, u64::MAX).unwrap();
        assert_eq!(m["a.txt"], b"hello hello hello");
        assert_eq!(m["b/c"], vec![7; 1000]);
    }
}
