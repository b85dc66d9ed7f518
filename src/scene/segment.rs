//! Splitting skinned meshes into rigid-ish segments by dominant joint: the
//! thesis's "segmented runner model", made automatically from any rig.
//!
//! Each triangle goes to the joint with the largest summed weight over its
//! three vertices (ties to the lower joint index). Each segment keeps its
//! vertices' skinning and morphs, so it moves as the skin does, and is closed
//! by the same hole filling as any open surface (the cut rims are loops).

use std::collections::BTreeMap;

use super::repair::close;
use super::{Mesh, Part, Scene};

impl Scene {
    /// A scene whose skinned parts are split into one part per dominant joint,
    /// named `part/joint`. Rigid parts are kept as they are.
    pub fn split_by_joints(&self) -> Scene {
        let mut meshes: Vec<Mesh> = Vec::new();
        let mut parts: Vec<Part> = Vec::new();
        for part in &self.parts {
            let mesh = &self.meshes[part.mesh];
            let Some(skin) = part.skin.filter(|_| !mesh.influences.is_empty()) else {
                meshes.push(mesh.clone());
                parts.push(Part {
                    mesh: meshes.len() - 1,
                    ..part.clone()
                });
                continue;
            };
            let mut groups: BTreeMap<u16, Vec<[u32; 3]>> = BTreeMap::new();
            for t in &mesh.triangles {
                let mut sum: BTreeMap<u16, f32> = BTreeMap::new();
                for &v in t {
                    let inf = &mesh.influences[v as usize];
                    for k in 0..inf.count as usize {
                        *sum.entry(inf.joints[k]).or_default() += inf.weights[k];
                    }
                }
                let joint = sum
                    .iter()
                    .fold(None, |best: Option<(u16, f32)>, (&j, &w)| match best {
                        Some((_, bw)) if bw >= w => best,
                        _ => Some((j, w)),
                    })
                    .map_or(0, |(j, _)| j);
                groups.entry(joint).or_default().push(*t);
            }
            for (joint, tris) in groups {
                let mut used: Vec<u32> = tris.iter().flatten().copied().collect();
                used.sort_unstable();
                used.dedup();
                let mut remap = vec![u32::MAX; mesh.positions.len()];
                for (new, &old) in used.iter().enumerate() {
                    remap[old as usize] = new as u32;
                }
                let mut triangles: Vec<[u32; 3]> =
                    tris.iter().map(|t| t.map(|i| remap[i as usize])).collect();
                let repair = close(used.len(), used.len(), &mut triangles);
                let pick = |i: &u32| *i as usize;
                let node = self.skins[skin].joints[joint as usize];
                meshes.push(Mesh {
                    name: format!("{}/{}", mesh.name, self.nodes[node].name),
                    positions: used.iter().map(|i| mesh.positions[pick(i)]).collect(),
                    influences: used.iter().map(|i| mesh.influences[pick(i)]).collect(),
                    targets: mesh
                        .targets
                        .iter()
                        .map(|t| used.iter().map(|i| t[pick(i)]).collect())
                        .collect(),
                    default_weights: mesh.default_weights.clone(),
                    triangles,
                    repair,
                });
                parts.push(Part {
                    name: format!("{}/{}", part.name, self.nodes[node].name),
                    node: part.node,
                    mesh: meshes.len() - 1,
                    skin: Some(skin),
                    span: part.span.clone(),
                });
            }
        }
        Scene {
            nodes: self.nodes.clone(),
            meshes,
            skins: self.skins.clone(),
            parts,
            clips: self.clips.clone(),
            warnings: self.warnings.clone(),
            source: self.source.clone(),
        }
    }
}
