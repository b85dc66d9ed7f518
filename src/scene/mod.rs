//! The animated scene: nodes, meshes, skins, clips, and the parts that move.
//!
//! A [`Scene`] is loaded once from glTF ([`load_path`], [`load_slice`]), FBX
//! (`fbx`, through ufbx: metres and +Y up), BVH motion capture (`bvh`, a body
//! given by `body`) or a mesh sequence (a file per frame, see `sequence.rs`: a part per run
//! of corresponding frames, each frame a morph target, and [`Part::span`]
//! the times the part exists), through [`open`], and is then read-only.
//! [`Scene::pose`] evaluates a clip at a time; a [`Pose`] gives every part's
//! surface in world space (metres, +Y up, as glTF has it).
//!
//! Guarantees: every index, count and float in the file was validated at load,
//! so posing cannot panic; a part's solid triangles reference only its own
//! posed points. Compressed glTF is read: `KHR_mesh_quantization`'s integer
//! attributes, `EXT_meshopt_compression` bufferViews and
//! `KHR_draco_mesh_compression` primitives (decoded first, then checked as
//! plain data; see `compressed`). A file is read as strictly as the Khronos
//! glTF-Validator: what it reports as an error is refused ([`checks`]), except
//! the errors listed in [`checks::HARMLESS`], which cannot change the geometry
//! or the motion.
//! Limits: only the POSITION morph attribute is used; any other required
//! extension is refused by name.

mod body;
mod bvh;
pub mod checks;
mod compressed;
mod container;
mod fbx;
mod gltf;
mod open;
mod repair;
mod sample;
mod segment;
mod sequence;

pub use self::gltf::{display_name, load_path, load_path_with, load_slice, load_slice_with};
pub use bvh::BvhError;
pub use open::{Body, InputKind, ReadOptions, Source, open};
pub use repair::Repair;
pub use sample::{Channel, Clip, Interpolation, Property};
pub use sequence::{CHUNK, FrameAt, RunSummary, SequenceSummary, Span, is_sequence_folder};

use glam::{Mat4, Quat, Vec3};
use rayon::prelude::*;

/// One node of the glTF scene graph.
#[derive(Debug, Clone)]
pub struct Node {
    /// The node's name, or `node<i>`.
    pub name: String,
    /// Rest translation.
    pub translation: Vec3,
    /// Rest rotation.
    pub rotation: Quat,
    /// Rest scale.
    pub scale: Vec3,
    /// Parent node, if any.
    pub parent: Option<usize>,
    /// Child nodes.
    pub children: Vec<usize>,
    /// Morph weights set on the node (override the mesh's defaults).
    pub weights: Option<Vec<f32>>,
}

/// Skin influences of one vertex: up to eight joints (JOINTS_0/1, WEIGHTS_0/1),
/// weights renormalised to sum to one; an all-zero vertex has `count == 0`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Influence {
    /// Indices into the skin's joint list.
    pub joints: [u16; 8],
    /// Weights, summing to 1 over `..count`.
    pub weights: [f32; 8],
    /// Number of used slots.
    pub count: u8,
}

/// A glTF mesh, all its triangle primitives merged and welded into one
/// indexed surface.
#[derive(Debug, Clone)]
pub struct Mesh {
    /// The mesh's name, or `mesh<i>`.
    pub name: String,
    /// Welded rest positions.
    pub positions: Vec<Vec3>,
    /// Per welded vertex skin influences (empty when the mesh has none).
    pub influences: Vec<Influence>,
    /// Morph target POSITION deltas, one array per target (each `positions.len()` long).
    pub targets: Vec<Vec<Vec3>>,
    /// The mesh's default morph weights.
    pub default_weights: Vec<f32>,
    /// The surface triangles (welded indices).
    pub triangles: Vec<[u32; 3]>,
    /// What welding and hole filling did; its fill loops close the surface.
    pub repair: Repair,
}

impl Mesh {
    /// Triangles of the closed solid: the surface plus the fans that fill its
    /// holes. Fan centres are points `positions.len() + k` of a posed part.
    pub fn solid_triangles(&self) -> impl Iterator<Item = [u32; 3]> + '_ {
        self.triangles
            .iter()
            .copied()
            .chain(self.repair.fill_triangles(self.positions.len() as u32))
    }

    /// Number of triangles of [`Mesh::solid_triangles`].
    pub fn solid_triangle_count(&self) -> usize {
        self.triangles.len() + self.repair.fill_triangle_count()
    }
}

/// A skin: joints and their inverse bind matrices.
#[derive(Debug, Clone)]
pub struct Skin {
    /// Joint nodes.
    pub joints: Vec<usize>,
    /// Inverse bind matrix per joint (identity when the file has none).
    pub inverse_bind: Vec<Mat4>,
}

/// Something that is drawn and moves on its own: one node with a mesh.
#[derive(Debug, Clone)]
pub struct Part {
    /// Node name (or mesh name when the node has none).
    pub name: String,
    /// The node that instances the mesh.
    pub node: usize,
    /// Index into [`Scene::meshes`].
    pub mesh: usize,
    /// Index into [`Scene::skins`] when skinned.
    pub skin: Option<usize>,
    /// When the part exists (a mesh sequence's run of frames); `None`:
    /// always. Techniques skip a part at a time outside it
    /// ([`Scene::present`]).
    pub span: Option<Span>,
}

/// An animated glTF scene, validated and ready to pose.
#[derive(Debug, Clone)]
pub struct Scene {
    /// All nodes.
    pub nodes: Vec<Node>,
    /// Meshes (only those instanced by a part are loaded).
    pub meshes: Vec<Mesh>,
    /// Skins.
    pub skins: Vec<Skin>,
    /// Parts of the default scene, in scene-graph order.
    pub parts: Vec<Part>,
    /// Animation clips.
    pub clips: Vec<Clip>,
    /// Things skipped or changed at load (point/line primitives, …).
    pub warnings: Vec<String>,
    /// The format read and what was converted on the way.
    pub source: Source,
}

/// Local transforms and morph weights of every node at one time.
#[derive(Debug, Clone)]
pub struct Pose {
    /// World matrix of every node.
    pub world: Vec<Mat4>,
    /// Morph weights per node (empty where the node has no override or animation).
    pub weights: Vec<Option<Vec<f32>>>,
}

impl Scene {
    /// Finds a clip by exact name or by index (`"0"`, `"1"`, …).
    ///
    /// # Errors
    /// No such clip; the message lists the clips there are.
    pub fn find_clip(&self, key: &str) -> crate::Result<usize> {
        if let Some(i) = self.clips.iter().position(|c| c.name == key) {
            return Ok(i);
        }
        if let Ok(i) = key.parse::<usize>()
            && i < self.clips.len()
        {
            return Ok(i);
        }
        let names: Vec<String> = self
            .clips
            .iter()
            .enumerate()
            .map(|(i, c)| format!("{i}:{}", c.name))
            .collect();
        Err(crate::Error::Invalid(format!(
            "no clip '{key}' (clips: {})",
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            }
        )))
    }

    /// Evaluates clip `clip` (or the rest pose for `None`) at `time` seconds.
    /// Times outside the clip's keys hold the first or last key.
    pub fn pose(&self, clip: Option<usize>, time: f32) -> Pose {
        let mut t: Vec<Vec3> = self.nodes.iter().map(|n| n.translation).collect();
        let mut r: Vec<Quat> = self.nodes.iter().map(|n| n.rotation).collect();
        let mut s: Vec<Vec3> = self.nodes.iter().map(|n| n.scale).collect();
        let mut weights: Vec<Option<Vec<f32>>> =
            self.nodes.iter().map(|n| n.weights.clone()).collect();
        if let Some(c) = clip.and_then(|c| self.clips.get(c)) {
            for ch in &c.channels {
                let v = ch.sample(time);
                match ch.property {
                    Property::Translation => t[ch.node] = Vec3::new(v[0], v[1], v[2]),
                    Property::Scale => s[ch.node] = Vec3::new(v[0], v[1], v[2]),
                    Property::Rotation => {
                        r[ch.node] = Quat::from_xyzw(v[0], v[1], v[2], v[3]).normalize()
                    }
                    Property::Weights => weights[ch.node] = Some(v),
                }
            }
        }
        // Parents before children: the loader checked the graph is a forest.
        let mut world = vec![Mat4::IDENTITY; self.nodes.len()];
        let mut stack: Vec<usize> = (0..self.nodes.len())
            .filter(|&i| self.nodes[i].parent.is_none())
            .collect();
        while let Some(i) = stack.pop() {
            let local = Mat4::from_scale_rotation_translation(s[i], r[i], t[i]);
            world[i] = match self.nodes[i].parent {
                Some(p) => world[p] * local,
                None => local,
            };
            stack.extend(self.nodes[i].children.iter().copied());
        }
        Pose { world, weights }
    }

    /// A function giving welded vertex `i` of part `part` at `pose`, world
    /// space (morphs, then skinning or the node transform).
    pub fn vertex_poser<'a>(
        &'a self,
        part: usize,
        pose: &'a Pose,
    ) -> impl Fn(usize) -> Vec3 + Sync + 'a {
        let p = &self.parts[part];
        let mesh = &self.meshes[p.mesh];
        let weights: Vec<f32> = pose.weights[p.node]
            .clone()
            .unwrap_or_else(|| mesh.default_weights.clone());
        let node_world = pose.world[p.node];
        let joint_mats: Vec<Mat4> = match p.skin {
            Some(si) if !mesh.influences.is_empty() => {
                let skin = &self.skins[si];
                skin.joints
                    .iter()
                    .zip(&skin.inverse_bind)
                    .map(|(&j, ibm)| pose.world[j] * *ibm)
                    .collect()
            }
            _ => Vec::new(),
        };
        move |i: usize| {
            let mut v = mesh.positions[i];
            for (k, target) in mesh.targets.iter().enumerate() {
                let w = weights.get(k).copied().unwrap_or(0.0);
                if w != 0.0 {
                    v += w * target[i];
                }
            }
            if joint_mats.is_empty() {
                return node_world.transform_point3(v);
            }
            let inf = &mesh.influences[i];
            if inf.count == 0 {
                return node_world.transform_point3(v);
            }
            let mut m = Mat4::ZERO;
            for k in 0..inf.count as usize {
                m += joint_mats[inf.joints[k] as usize] * inf.weights[k];
            }
            m.transform_point3(v)
        }
    }

    /// [`Scene::posed_points`] of each `(part, time)` of `wanted`, in its
    /// order, posing the scene once per distinct time (a pose costs the
    /// node count, so one per stamp would cost parts × nodes a frame).
    pub fn posed_many(&self, clip: Option<usize>, wanted: &[(usize, f32)]) -> Vec<Vec<Vec3>> {
        self.map_posed(clip, wanted, |_, pts| pts)
    }

    /// `f(k, points)` for each `(part, time)` `wanted[k]`, in its order, where
    /// `points` are [`Scene::posed_points`]; the scene is posed once per
    /// distinct time, in parallel.
    pub fn map_posed<T: Send>(
        &self,
        clip: Option<usize>,
        wanted: &[(usize, f32)],
        f: impl Fn(usize, Vec<Vec3>) -> T + Sync,
    ) -> Vec<T> {
        let mut order: Vec<usize> = (0..wanted.len()).collect();
        order.sort_by(|&a, &b| wanted[a].1.total_cmp(&wanted[b].1));
        let runs: Vec<&[usize]> = order
            .chunk_by(|&a, &b| wanted[a].1.to_bits() == wanted[b].1.to_bits())
            .collect();
        let done: Vec<Vec<(usize, T)>> = runs
            .par_iter()
            .map(|run| {
                let pose = self.pose(clip, wanted[run[0]].1);
                run.iter()
                    .map(|&k| (k, f(k, self.posed_points(wanted[k].0, &pose))))
                    .collect()
            })
            .collect();
        let mut slots: Vec<Option<T>> = (0..wanted.len()).map(|_| None).collect();
        for (k, v) in done.into_iter().flatten() {
            slots[k] = Some(v);
        }
        slots.into_iter().flatten().collect()
    }

    /// Points of part `part`'s closed solid at `pose`, world space: the posed
    /// welded vertices followed by one centre point per filled hole.
    pub fn posed_points(&self, part: usize, pose: &Pose) -> Vec<Vec3> {
        let mesh = &self.meshes[self.parts[part].mesh];
        let f = self.vertex_poser(part, pose);
        let mut pts: Vec<Vec3> = (0..mesh.positions.len())
            .into_par_iter()
            .with_min_len(1024)
            .map(&f)
            .collect();
        mesh.repair.append_fill_centres(&mut pts);
        pts
    }
}
