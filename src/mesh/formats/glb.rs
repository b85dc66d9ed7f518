//! Binary glTF (written only): metres, +Y up, a node per mesh with normals
//! (area-weighted, per vertex) and accessor bounds; colour as `COLOR_0`
//! (float RGB in linear light, as glTF defines it, converted from and back
//! to the same 8-bit sRGB) or as one material per part. Reading a GLB is
//! the scene loader's work (`futurist inspect`), not a mesh reader's.

use glam::Vec3;
use serde_json::{Value, json};

use super::{Format, MeshFormat, Part, RawPart, Rgb};
use crate::colour::palette::srgb_to_linear;
use crate::error::{MeshReadError, Result};
use crate::limits::Limits;
use crate::mesh::TriMesh;

/// The GLB format.
pub(super) struct Glb;

impl Format for Glb {
    fn extensions(&self) -> &'static [&'static str] {
        &["glb"]
    }

    fn write(&self, mesh: &TriMesh) -> Vec<u8> {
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

    /// `COLOR_0` and a white material so that it shows.
    fn write_coloured(&self, mesh: &TriMesh, colours: &[Rgb], _: Rgb) -> Result<Vec<u8>> {
        Ok(glb_file(
            &[GlbMesh {
                name: "sculpture",
                mesh,
                colours: Some(colours),
                material: Some(0),
            }],
            &[glb_material("vertex colour", [1.0; 3])],
            None,
        ))
    }

    /// A node per part under one root node, each with its mesh and a
    /// material of its colour.
    fn write_parts(&self, parts: &[Part]) -> Result<Vec<u8>> {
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
        let materials: Vec<Value> = parts
            .iter()
            .map(|p| glb_material(&p.name, p.colour.map(srgb_to_linear)))
            .collect();
        Ok(glb_file(&meshes, &materials, Some("sculpture")))
    }

    fn reads(&self) -> bool {
        false
    }

    fn read(&self, _: &[u8], _: &Limits) -> std::result::Result<Vec<RawPart>, MeshReadError> {
        Err(MeshReadError::new(
            Some(MeshFormat::Glb),
            "reading GLB meshes back is not supported by check; use futurist inspect",
        ))
    }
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
fn glb_material(name: &str, rgb: [f32; 3]) -> Value {
    json!({
        "name": name,
        "pbrMetallicRoughness": {
            "baseColorFactor": [rgb[0], rgb[1], rgb[2], 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 0.9,
        },
    })
}

/// The binary buffer of a GLB and the views and accessors into it, as
/// meshes are added.
#[derive(Default)]
struct Buffers {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Buffers {
    /// Appends `vectors` (VEC3 floats) as a vertex-attribute view and its
    /// accessor, with `extra` (bounds) in the accessor; its index.
    fn vec3s(&mut self, vectors: &[Vec3], extra: Option<(Vec3, Vec3)>) -> usize {
        let start = self.bin.len();
        for v in vectors {
            self.bin
                .extend(v.to_array().iter().flat_map(|c| c.to_le_bytes()));
        }
        self.view(start, 34962);
        let mut accessor = json!({"bufferView": self.views.len() - 1, "componentType": 5126, "count": vectors.len(), "type": "VEC3"});
        if let Some((lo, hi)) = extra {
            accessor["min"] = json!(lo.to_array());
            accessor["max"] = json!(hi.to_array());
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// Appends `triangles` as an index view and its accessor; its index.
    fn indices(&mut self, triangles: &[[u32; 3]]) -> usize {
        let start = self.bin.len();
        for t in triangles {
            self.bin.extend(t.iter().flat_map(|i| i.to_le_bytes()));
        }
        self.view(start, 34963);
        self.accessors.push(json!({"bufferView": self.views.len() - 1, "componentType": 5125, "count": triangles.len() * 3, "type": "SCALAR"}));
        self.accessors.len() - 1
    }

    /// A buffer view of what `bin` gained since `start`.
    fn view(&mut self, start: usize, target: u32) {
        self.views.push(json!({"buffer": 0, "byteOffset": start, "byteLength": self.bin.len() - start, "target": target}));
    }

    /// Appends mesh `m` (print frame in, glTF frame out); its glTF mesh.
    fn mesh(&mut self, m: &GlbMesh) -> Value {
        // Print frame (mm, +Z up) -> glTF (m, +Y up): (x, y, z) -> (x, z, -y) / 1000.
        let to_gltf = |p: [f32; 3]| Vec3::new(p[0], p[2], -p[1]) * 0.001;
        let mesh = m.mesh;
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
        let bounds = pos.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(a, b), &p| (a.min(p), b.max(p)),
        );
        self.bin.reserve(pos.len() * 36 + mesh.triangles.len() * 12);
        let position = self.vec3s(&pos, Some(bounds));
        let normal = self.vec3s(&normals, None);
        let mut attributes = json!({"POSITION": position, "NORMAL": normal});
        if let Some(c) = m.colours {
            let linear: Vec<Vec3> = c
                .iter()
                .map(|c| Vec3::from(c.map(srgb_to_linear)))
                .collect();
            attributes["COLOR_0"] = json!(self.vec3s(&linear, None));
        }
        let indices = self.indices(&mesh.triangles);
        let mut primitive = json!({"attributes": attributes, "indices": indices, "mode": 4});
        if let Some(k) = m.material {
            primitive["material"] = json!(k);
        }
        json!({"name": m.name, "primitives": [primitive]})
    }
}

/// A GLB of `meshes` (print frame in, glTF frame out), a node each: the
/// scene's nodes, or the children of one node named `root`.
fn glb_file(meshes: &[GlbMesh], materials: &[Value], root: Option<&str>) -> Vec<u8> {
    let mut buffers = Buffers::default();
    let gltf_meshes: Vec<Value> = meshes.iter().map(|m| buffers.mesh(m)).collect();
    let mut nodes: Vec<Value> = meshes
        .iter()
        .enumerate()
        .map(|(k, m)| json!({"mesh": k, "name": m.name}))
        .collect();
    if let Some(name) = root {
        nodes.insert(
            0,
            json!({"name": name, "children": (1..=meshes.len()).collect::<Vec<_>>()}),
        );
    }
    let scene: Vec<usize> = if root.is_some() {
        vec![0]
    } else {
        (0..meshes.len()).collect()
    };
    let Buffers {
        bin,
        views,
        accessors,
    } = buffers;
    let mut doc = json!({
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
        doc["materials"] = json!(materials);
    }
    glb_container(&doc, &bin)
}

/// A GLB file: the JSON chunk and the BIN chunk, each padded to 4 bytes
/// (JSON with spaces, BIN with zeros), behind the 12-byte header. No BIN
/// chunk when `bin` is empty.
pub fn glb_container(json: &Value, bin: &[u8]) -> Vec<u8> {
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
