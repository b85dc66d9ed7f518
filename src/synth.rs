//! Procedural animated glTF, for the demo and the tests: closed shapes on
//! keyframed tracks, written as real GLB bytes so that they go through the
//! same loader as any artist's file.

use std::collections::HashMap;

use serde_json::{Value, json};

/// A closed, outward-wound indexed triangle surface.
#[derive(Debug, Clone)]
pub struct Shape {
    /// Vertex positions (metres).
    pub positions: Vec<[f32; 3]>,
    /// Triangle indices.
    pub indices: Vec<u32>,
}

impl Shape {
    /// Icosphere of `radius` with `subdivisions` (0 = icosahedron, 4 = 5120 triangles).
    pub fn icosphere(radius: f32, subdivisions: u32) -> Self {
        let t = (1.0 + 5f32.sqrt()) / 2.0;
        let mut pos: Vec<glam::Vec3> = [
            [-1.0, t, 0.0],
            [1.0, t, 0.0],
            [-1.0, -t, 0.0],
            [1.0, -t, 0.0],
            [0.0, -1.0, t],
            [0.0, 1.0, t],
            [0.0, -1.0, -t],
            [0.0, 1.0, -t],
            [t, 0.0, -1.0],
            [t, 0.0, 1.0],
            [-t, 0.0, -1.0],
            [-t, 0.0, 1.0],
        ]
        .iter()
        .map(|p| glam::Vec3::from(*p).normalize())
        .collect();
        let mut tris: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..subdivisions {
            let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
            let mut next = Vec::with_capacity(tris.len() * 4);
            for t in &tris {
                let mut m = [0u32; 3];
                for k in 0..3 {
                    let (a, b) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
                    m[k] = *mid.entry((a, b)).or_insert_with(|| {
                        pos.push(((pos[a as usize] + pos[b as usize]) * 0.5).normalize());
                        (pos.len() - 1) as u32
                    });
                }
                next.extend([
                    [t[0], m[0], m[2]],
                    [t[1], m[1], m[0]],
                    [t[2], m[2], m[1]],
                    m,
                ]);
            }
            tris = next;
        }
        Self {
            positions: pos.iter().map(|p| (*p * radius).to_array()).collect(),
            indices: tris.into_iter().flatten().collect(),
        }
    }

    /// Axis-aligned box with the given half extents, centred on the origin.
    pub fn cuboid(half: [f32; 3]) -> Self {
        let positions = (0..8u32)
            .map(|i| {
                [
                    if i & 1 == 0 { -half[0] } else { half[0] },
                    if i & 2 == 0 { -half[1] } else { half[1] },
                    if i & 4 == 0 { -half[2] } else { half[2] },
                ]
            })
            .collect();
        let indices = vec![
            0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4,
            6, 1, 3, 5, 3, 7, 5,
        ];
        Self { positions, indices }
    }

    /// Enclosed volume (for tests against the polyhedron, not the ideal sphere).
    pub fn volume(&self) -> f64 {
        self.indices
            .chunks_exact(3)
            .map(|t| {
                let [a, b, c] = [t[0], t[1], t[2]]
                    .map(|i| glam::Vec3::from(self.positions[i as usize]).as_dvec3());
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }
}

/// Keyframes for one object.
#[derive(Debug, Clone)]
pub struct Track {
    /// Key times (s), increasing.
    pub times: Vec<f32>,
    /// Translation per key, if animated.
    pub translations: Option<Vec<[f32; 3]>>,
    /// Rotation (x, y, z, w) per key, if animated.
    pub rotations: Option<Vec<[f32; 4]>>,
    /// "LINEAR" or "STEP".
    pub interpolation: &'static str,
}

/// A shape, where it rests, and how it moves.
#[derive(Debug, Clone)]
pub struct Object {
    /// Node name.
    pub name: String,
    /// Geometry.
    pub shape: Shape,
    /// Rest translation.
    pub translation: [f32; 3],
    /// Animation, if any.
    pub track: Option<Track>,
}

#[derive(Default)]
struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    fn push(
        &mut self,
        bytes: &[u8],
        count: usize,
        ty: &str,
        component: u32,
        minmax: Option<(Vec<f32>, Vec<f32>)>,
    ) -> usize {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len()}));
        self.data.extend_from_slice(bytes);
        let mut acc = json!({"bufferView": self.views.len() - 1, "componentType": component, "count": count, "type": ty});
        if let Some((lo, hi)) = minmax {
            acc["min"] = json!(lo);
            acc["max"] = json!(hi);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    fn floats(&mut self, v: &[f32], width: usize, ty: &str, with_bounds: bool) -> usize {
        let bytes: Vec<u8> = v.iter().flat_map(|f| f.to_le_bytes()).collect();
        let bounds = with_bounds.then(|| {
            let mut lo = vec![f32::INFINITY; width];
            let mut hi = vec![f32::NEG_INFINITY; width];
            for c in v.chunks_exact(width) {
                for k in 0..width {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
            (lo, hi)
        });
        self.push(&bytes, v.len() / width, ty, 5126, bounds)
    }
}

/// GLB bytes of a scene with one node per object and one clip "motion".
pub fn glb(objects: &[Object]) -> Vec<u8> {
    let mut bin = Bin::default();
    let (mut nodes, mut meshes, mut channels, mut samplers) = (vec![], vec![], vec![], vec![]);
    for (i, o) in objects.iter().enumerate() {
        let flat: Vec<f32> = o.shape.positions.iter().flatten().copied().collect();
        let pos = bin.floats(&flat, 3, "VEC3", true);
        let idx_bytes: Vec<u8> = o
            .shape
            .indices
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let idx = bin.push(&idx_bytes, o.shape.indices.len(), "SCALAR", 5125, None);
        meshes.push(json!({"name": o.name, "primitives": [{"attributes": {"POSITION": pos}, "indices": idx}]}));
        nodes.push(json!({"name": o.name, "mesh": i, "translation": o.translation}));
        if let Some(t) = &o.track {
            let input = bin.floats(&t.times, 1, "SCALAR", true);
            if let Some(tr) = &t.translations {
                let out = bin.floats(
                    &tr.iter().flatten().copied().collect::<Vec<_>>(),
                    3,
                    "VEC3",
                    false,
                );
                samplers
                    .push(json!({"input": input, "output": out, "interpolation": t.interpolation}));
                channels.push(json!({"sampler": samplers.len() - 1, "target": {"node": i, "path": "translation"}}));
            }
            if let Some(r) = &t.rotations {
                let out = bin.floats(
                    &r.iter().flatten().copied().collect::<Vec<_>>(),
                    4,
                    "VEC4",
                    false,
                );
                samplers
                    .push(json!({"input": input, "output": out, "interpolation": t.interpolation}));
                channels.push(json!({"sampler": samplers.len() - 1, "target": {"node": i, "path": "rotation"}}));
            }
        }
    }
    while bin.data.len() % 4 != 0 {
        bin.data.push(0);
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "futurist synth"},
        "scene": 0,
        "scenes": [{"nodes": (0..objects.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "buffers": [{"byteLength": bin.data.len()}],
        "bufferViews": bin.views,
        "accessors": bin.accessors,
    });
    if !channels.is_empty() {
        doc["animations"] = json!([{"name": "motion", "channels": channels, "samplers": samplers}]);
    }
    crate::mesh::formats::glb_container(&doc, &bin.data)
}

/// A bar `length` long with a square section `thickness` wide, centred on
/// the origin along +X, turning `turns` of a turn about the vertical axis
/// (+Y) through its own centre over `seconds`, at an even rate (rotation
/// keys a quarter turn or less apart, so each interpolates the short way).
pub fn spinning_bar(length: f32, thickness: f32, turns: f32, seconds: f32) -> Object {
    let segments = (turns.abs() * 4.0).ceil().max(1.0) as usize;
    let times: Vec<f32> = (0..=segments)
        .map(|k| seconds * k as f32 / segments as f32)
        .collect();
    let rotations = (0..=segments)
        .map(|k| {
            let half = std::f32::consts::PI * turns * k as f32 / segments as f32;
            [0.0, half.sin(), 0.0, half.cos()]
        })
        .collect();
    Object {
        name: "bar".into(),
        shape: Shape::cuboid([0.5 * length, 0.5 * thickness, 0.5 * thickness]),
        translation: [0.0; 3],
        track: Some(Track {
            times,
            translations: None,
            rotations: Some(rotations),
            interpolation: "LINEAR",
        }),
    }
}

/// A ball bouncing along +x with decaying hops: parabolic arcs keyed at 60 Hz.
pub fn bouncing_ball() -> Vec<u8> {
    let (mut times, mut tr) = (Vec::new(), Vec::new());
    let hops = [(0.0f32, 0.8f32, 1.0f32), (0.8, 1.4, 0.55), (1.4, 1.8, 0.25)];
    for k in 0..=108 {
        let t = k as f32 / 60.0;
        let (a, b, h) = hops
            .iter()
            .copied()
            .find(|&(a, b, _)| t >= a && t <= b)
            .unwrap_or((1.8, 1.8, 0.0));
        let u = if b > a { (t - a) / (b - a) } else { 0.0 };
        times.push(t);
        tr.push([t * 1.6, 0.25 + 4.0 * h * u * (1.0 - u), 0.0]);
    }
    glb(&[Object {
        name: "ball".into(),
        shape: Shape::icosphere(0.25, 4),
        translation: [0.0; 3],
        track: Some(Track {
            times,
            translations: Some(tr),
            rotations: None,
            interpolation: "LINEAR",
        }),
    }])
}
