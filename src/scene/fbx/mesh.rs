//! FBX meshes: faces triangulated over the control points, then welded and
//! closed as glTF's are; skin deformers as skins; blend channels as morph
//! targets.

use std::collections::HashMap;

use glam::{Mat4, Vec3};

use super::{invalid, mat4, vec3};
use crate::error::Result;
use crate::limits::{self, Limits};
use crate::scene::repair::{close, weld};
use crate::scene::{Influence, Mesh, Skin, display_name};

/// The meshes nodes instance, with what the parts and clips need of them.
pub(super) struct Built {
    /// Loaded meshes.
    pub meshes: Vec<Mesh>,
    /// One skin per loaded skinned mesh.
    pub skins: Vec<Skin>,
    /// ufbx mesh `typed_id` → index into `meshes`.
    pub of_mesh: HashMap<u32, usize>,
    /// Skin of each loaded mesh.
    pub skin_of_mesh: Vec<Option<usize>>,
    /// The blend channels (ufbx `typed_id`s) behind each mesh's targets, in order.
    pub channels: Vec<Vec<u32>>,
}

/// Reads every mesh a node instances; one without triangles is skipped
/// with a warning.
pub(super) fn meshes(
    root: &ufbx::Scene,
    limits: &Limits,
    warnings: &mut Vec<String>,
) -> Result<Built> {
    let mut built = Built {
        meshes: Vec::new(),
        skins: Vec::new(),
        of_mesh: HashMap::new(),
        skin_of_mesh: Vec::new(),
        channels: Vec::new(),
    };
    let mut triangles = 0usize;
    for m in root.meshes.as_ref().iter() {
        let instances = m.element.instances.len();
        if instances == 0 {
            continue;
        }
        triangles = triangles.saturating_add(m.num_triangles.saturating_mul(instances));
        limits::check_count(
            triangles,
            limits.triangles,
            "triangles in the scene's parts (or more)",
            "TRIANGLES",
        )?;
        let name = mesh_name(m);
        let mut gathered = gather(m, &name, warnings)?;
        if gathered.triangles.is_empty() {
            warnings.push(format!("mesh '{name}' has no triangles; skipped"));
            continue;
        }
        let skin = skin(m, &name, &mut gathered, warnings)?;
        let (defaults, channels) = blend(m, &name, &mut gathered, limits, warnings)?;
        let slot = built.meshes.len();
        built.of_mesh.insert(m.element.typed_id, slot);
        built.skin_of_mesh.push(skin.map(|s| {
            built.skins.push(s);
            built.skins.len() - 1
        }));
        built.channels.push(channels);
        built.meshes.push(gathered.into_mesh(name, defaults));
    }
    Ok(built)
}

fn mesh_name(m: &ufbx::Mesh) -> String {
    let name: &str = &m.element.name;
    if name.is_empty() {
        format!("mesh{}", m.element.typed_id)
    } else {
        display_name(name)
    }
}

/// A mesh's control points, triangles, influences and targets, before welding.
struct Gathered {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    influences: Vec<Influence>,
    targets: Vec<Vec<Vec3>>,
}

impl Gathered {
    /// Welds coincident points, then closes what is still open (as glTF's).
    fn into_mesh(self, name: String, default_weights: Vec<f32>) -> Mesh {
        let input_vertices = self.positions.len();
        let (reps, remap) = weld(&self.positions);
        let mut tris: Vec<[u32; 3]> = self
            .triangles
            .iter()
            .map(|t| t.map(|i| remap[i as usize]))
            .collect();
        let repair = close(input_vertices, reps.len(), &mut tris);
        let pick = |v: &[Vec3]| reps.iter().map(|&i| v[i]).collect::<Vec<Vec3>>();
        Mesh {
            name,
            positions: pick(&self.positions),
            influences: if self.influences.is_empty() {
                Vec::new()
            } else {
                reps.iter().map(|&i| self.influences[i]).collect()
            },
            targets: self.targets.iter().map(|t| pick(t)).collect(),
            default_weights,
            triangles: tris,
            repair,
        }
    }
}

/// Control points and the triangles of every face of three corners or more.
fn gather(m: &ufbx::Mesh, name: &str, warnings: &mut Vec<String>) -> Result<Gathered> {
    let positions: Vec<Vec3> = m.vertices.as_ref().iter().map(|&v| vec3(v)).collect();
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        return Err(invalid(format!(
            "mesh '{name}' vertex {i} has a coordinate that is not a finite number"
        )));
    }
    let corners: &[u32] = &m.vertex_indices;
    let mut triangles = Vec::with_capacity(m.num_triangles);
    let mut buf: Vec<u32> = Vec::new();
    let mut skipped = 0usize;
    for f in m.faces.as_ref().iter() {
        if f.num_indices < 3 {
            skipped += 1;
            continue;
        }
        buf.resize((f.num_indices as usize - 2) * 3, 0);
        let face = ufbx::Face {
            index_begin: f.index_begin,
            num_indices: f.num_indices,
        };
        let n = ufbx::triangulate_face(&mut buf, m, face) as usize;
        for t in buf[..(n * 3).min(buf.len())].chunks_exact(3) {
            let corner = |k: u32| corners.get(k as usize).copied();
            let (Some(a), Some(b), Some(c)) = (corner(t[0]), corner(t[1]), corner(t[2])) else {
                return Err(invalid(format!(
                    "mesh '{name}' has a face corner out of range"
                )));
            };
            if [a, b, c].iter().any(|&v| v as usize >= positions.len()) {
                return Err(invalid(format!(
                    "mesh '{name}' has a vertex index out of range"
                )));
            }
            triangles.push([a, b, c]);
        }
    }
    if skipped > 0 {
        warnings.push(format!(
            "mesh '{name}': {skipped} faces of fewer than three corners (points, lines) skipped"
        ));
    }
    Ok(Gathered {
        positions,
        triangles,
        influences: Vec::new(),
        targets: Vec::new(),
    })
}

/// The mesh's first skin deformer as a [`Skin`], its weights into
/// `into.influences`: the eight largest a vertex, renormalised.
fn skin(
    m: &ufbx::Mesh,
    name: &str,
    into: &mut Gathered,
    warnings: &mut Vec<String>,
) -> Result<Option<Skin>> {
    let Some(deformer) = m.skin_deformers.as_ref().first() else {
        return Ok(None);
    };
    if m.skin_deformers.len() > 1 {
        warnings.push(format!(
            "mesh '{name}': {} skin deformers, only the first is used",
            m.skin_deformers.len()
        ));
    }
    if !matches!(
        deformer.skinning_method,
        ufbx::SkinningMethod::Linear | ufbx::SkinningMethod::Rigid
    ) {
        warnings.push(format!(
            "mesh '{name}': dual-quaternion skinning is read as linear skinning"
        ));
    }
    let clusters = deformer.clusters.as_ref();
    if clusters.len() > usize::from(u16::MAX) {
        return Err(invalid(format!(
            "mesh '{name}' has {} skin clusters",
            clusters.len()
        )));
    }
    let (joints, inverse_bind) = joints(clusters, name)?;
    let vertices = deformer.vertices.as_ref();
    let weights = deformer.weights.as_ref();
    let n = into.positions.len();
    if vertices.len() < n {
        return Err(invalid(format!(
            "mesh '{name}' skin has weights for {} of its {n} vertices",
            vertices.len()
        )));
    }
    let mut over = 0usize;
    let mut influences = Vec::with_capacity(n);
    for (v, sv) in vertices[..n].iter().enumerate() {
        let begin = sv.weight_begin as usize;
        let Some(list) = weights.get(begin..begin.saturating_add(sv.num_weights as usize)) else {
            return Err(invalid(format!(
                "mesh '{name}' vertex {v} skin weights out of range"
            )));
        };
        let (inf, dropped) = influence(list, clusters.len())
            .ok_or_else(|| invalid(format!("mesh '{name}' vertex {v} has a bad skin weight")))?;
        over += usize::from(dropped);
        influences.push(inf);
    }
    if over > 0 {
        warnings.push(format!(
            "mesh '{name}': {over} vertices have more than 8 skin influences; the 8 largest are kept"
        ));
    }
    into.influences = influences;
    Ok(Some(Skin {
        joints,
        inverse_bind,
    }))
}

/// Each cluster's bone (a node index) and its geometry-to-bone matrix, the
/// inverse bind.
fn joints(
    clusters: &[ufbx::Ref<ufbx::SkinCluster>],
    name: &str,
) -> Result<(Vec<usize>, Vec<Mat4>)> {
    let mut joints = Vec::with_capacity(clusters.len());
    let mut inverse_bind = Vec::with_capacity(clusters.len());
    for (k, c) in clusters.iter().enumerate() {
        let Some(bone) = c.bone_node.as_ref() else {
            return Err(invalid(format!(
                "mesh '{name}' skin cluster {k} has no bone"
            )));
        };
        let ibm = mat4(&c.geometry_to_bone);
        if !ibm.is_finite() {
            return Err(invalid(format!(
                "mesh '{name}' skin cluster {k} has a bind matrix that is not finite"
            )));
        }
        joints.push(bone.element.typed_id as usize);
        inverse_bind.push(ibm);
    }
    Ok((joints, inverse_bind))
}

/// One vertex's weights: positive ones, the eight largest, summing to one;
/// `true` when some were dropped. `None` for a cluster out of range or a
/// weight that is not finite.
fn influence(list: &[ufbx::SkinWeight], clusters: usize) -> Option<(Influence, bool)> {
    let mut all: Vec<(u32, f64)> = Vec::with_capacity(list.len());
    for w in list {
        if w.cluster_index as usize >= clusters || !w.weight.is_finite() {
            return None;
        }
        if w.weight > 0.0 {
            all.push((w.cluster_index, w.weight));
        }
    }
    all.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let dropped = all.len() > 8;
    all.truncate(8);
    let sum: f64 = all.iter().map(|w| w.1).sum();
    let mut inf = Influence::default();
    if sum > 0.0 {
        for (k, &(j, w)) in all.iter().enumerate() {
            inf.joints[k] = j as u16;
            inf.weights[k] = (w / sum) as f32;
        }
        inf.count = all.len() as u8;
    }
    Some((inf, dropped))
}

/// Every blend channel of the mesh's blend deformers as a morph target (its
/// full shape), with the channels' weights as defaults.
fn blend(
    m: &ufbx::Mesh,
    name: &str,
    into: &mut Gathered,
    limits: &Limits,
    warnings: &mut Vec<String>,
) -> Result<(Vec<f32>, Vec<u32>)> {
    let channels: Vec<&ufbx::BlendChannel> = m
        .blend_deformers
        .as_ref()
        .iter()
        .flat_map(|d| d.channels.as_ref().iter().map(|c| &**c))
        .filter(|c| c.target_shape.is_some())
        .collect();
    let n = into.positions.len();
    let bytes = (channels.len() as u64).saturating_mul(n as u64 * 12);
    if bytes > limits.inflated_bytes {
        return Err(limits::exceeded(
            &format!(
                "invalid FBX: mesh '{name}' has {} blend shapes of {n} vertices ({} MB)",
                channels.len(),
                bytes >> 20
            ),
            format!("{} MB", limits.inflated_bytes >> 20),
            "INFLATED_MB",
        ));
    }
    let mut defaults = Vec::with_capacity(channels.len());
    let mut ids = Vec::with_capacity(channels.len());
    for c in channels {
        let Some(shape) = c.target_shape.as_ref() else {
            continue;
        };
        if c.keyframes.len() > 1 {
            warnings.push(format!(
                "mesh '{name}': blend channel '{}' has {} in-between shapes; only its full shape is used",
                display_name(&c.element.name),
                c.keyframes.len() - 1
            ));
        }
        into.targets.push(deltas(shape, n, name)?);
        let w = c.weight as f32;
        if !w.is_finite() {
            return Err(invalid(format!(
                "mesh '{name}' has a blend weight that is not finite"
            )));
        }
        defaults.push(w);
        ids.push(c.element.typed_id);
    }
    Ok((defaults, ids))
}

/// A blend shape's position offsets over `n` vertices (zero where it has none).
fn deltas(shape: &ufbx::BlendShape, n: usize, name: &str) -> Result<Vec<Vec3>> {
    let mut out = vec![Vec3::ZERO; n];
    let offsets = shape.position_offsets.as_ref();
    let weights = shape.offset_weights.as_ref();
    for (k, &v) in shape.offset_vertices.as_ref().iter().enumerate() {
        let (Some(slot), Some(&d)) = (out.get_mut(v as usize), offsets.get(k)) else {
            return Err(invalid(format!(
                "mesh '{name}' blend shape '{}' moves a vertex out of range",
                display_name(&shape.element.name)
            )));
        };
        let w = weights.get(k).copied().unwrap_or(1.0) as f32;
        *slot = vec3(d) * w;
        if !slot.is_finite() {
            return Err(invalid(format!(
                "mesh '{name}' blend shape '{}' has an offset that is not finite",
                display_name(&shape.element.name)
            )));
        }
    }
    Ok(out)
}
