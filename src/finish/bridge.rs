//! Bridging: tubes that join separate bodies into one piece, first along
//! the parts' motion between their copies, then straight between the nearest
//! points of bodies still apart (along a spanning tree of their centroids).
//!
//! Guarantees: stops when the solid has one body, or after three rounds of
//! straight tubes, saying how many bodies remain.

use glam::Vec3;

use super::Finishing;
use crate::error::{Error, Result};
use crate::mesh::TriMesh;
use crate::mesh::check::{Shell, shells, vertex_shells};
use crate::vdb::LevelSet;

/// Spheres of `radius` every `radius / 2` along each polyline.
fn tube_spheres(paths: &[Vec<Vec3>], radius: f32) -> Vec<[f32; 3]> {
    let step = 0.5 * radius;
    let mut out = Vec::new();
    for path in paths {
        let Some(&first) = path.first() else { continue };
        out.push(first.to_array());
        let mut carry = 0.0;
        for w in path.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = a.distance(b);
            let mut s = step - carry;
            while s <= len {
                out.push(a.lerp(b, s / len).to_array());
                s += step;
            }
            carry = len - (s - step);
        }
        if let Some(&last) = path.last() {
            out.push(last.to_array());
        }
    }
    out
}

/// A level set of tubes of `radius` along `paths`.
///
/// # Errors
/// No paths, or an OpenVDB failure.
pub fn tubes(paths: &[Vec<Vec3>], radius: f32, voxel: f64, half_width: f32) -> Result<LevelSet> {
    let centres = tube_spheres(paths, radius);
    if centres.is_empty() {
        return Err(Error::Invalid("no bridge paths".into()));
    }
    let radii = vec![radius; centres.len()];
    LevelSet::from_spheres(&centres, &radii, voxel, half_width)
}

/// What bridging did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct BridgeReport {
    /// Bodies before bridging.
    pub bodies_before: usize,
    /// Bodies after.
    pub bodies_after: usize,
    /// Tubes along motion paths.
    pub path_tubes: usize,
    /// Straight tubes between the nearest points of bodies left apart.
    pub gap_tubes: usize,
    /// Tube radius (mm).
    pub radius_mm: f32,
}

fn bodies(mesh: &TriMesh) -> Vec<Shell> {
    shells(mesh)
        .into_iter()
        .filter(|s| s.volume > 0.0)
        .collect()
}

/// Straight segments joining bodies along a minimum spanning tree of their
/// centroids, each between the nearest sampled surface points of the pair.
fn gap_segments(mesh: &TriMesh) -> Vec<Vec<Vec3>> {
    let (all, shell_of) = vertex_shells(mesh);
    let mut verts: Vec<Vec<Vec3>> = vec![Vec::new(); all.len()];
    for (v, &s) in shell_of.iter().enumerate() {
        if s != u32::MAX {
            verts[s as usize].push(Vec3::from(mesh.positions[v]));
        }
    }
    let body_ids: Vec<usize> = (0..all.len()).filter(|&i| all[i].volume > 0.0).collect();
    if body_ids.len() < 2 {
        return Vec::new();
    }
    let samples: Vec<Vec<Vec3>> = body_ids
        .iter()
        .map(|&i| {
            let v = &verts[i];
            let stride = (v.len() / 400).max(1);
            v.iter().step_by(stride).copied().collect()
        })
        .collect();
    let centroid: Vec<Vec3> = body_ids
        .iter()
        .map(|&i| glam::DVec3::from(all[i].centroid).as_vec3())
        .collect();
    // Prim's algorithm on centroid distances.
    let n = body_ids.len();
    let mut in_tree = vec![false; n];
    let mut best = vec![(f32::INFINITY, 0usize); n];
    in_tree[0] = true;
    for j in 1..n {
        best[j] = (centroid[0].distance(centroid[j]), 0);
    }
    let mut out = Vec::new();
    for _ in 1..n {
        let Some(j) = (0..n)
            .filter(|&j| !in_tree[j])
            .min_by(|&a, &b| best[a].0.total_cmp(&best[b].0))
        else {
            break;
        };
        in_tree[j] = true;
        let i = best[j].1;
        let (mut pa, mut pb, mut d) = (Vec3::ZERO, Vec3::ZERO, f32::INFINITY);
        for &a in &samples[i] {
            for &b in &samples[j] {
                let e = a.distance_squared(b);
                if e < d {
                    (pa, pb, d) = (a, b, e);
                }
            }
        }
        out.push(vec![pa, pb]);
        for k in 0..n {
            if !in_tree[k] {
                let e = centroid[j].distance(centroid[k]);
                if e < best[k].0 {
                    best[k] = (e, j);
                }
            }
        }
    }
    out
}

/// Joins the bodies of the solid into one with tubes of `radius`: first
/// along the motion `paths` (print mm), then, for bodies still apart,
/// straight tubes between their nearest points along a spanning tree. Tubes
/// are fused with a fillet of `blend` (0: sharp).
///
/// # Errors
/// An OpenVDB failure.
pub fn bridge(
    state: &mut Finishing,
    paths: &[Vec<Vec3>],
    radius: f32,
    blend: f32,
) -> Result<BridgeReport> {
    let (voxel, hw) = (state.voxel(), state.level_set().half_width());
    let mut report = BridgeReport {
        bodies_before: bodies(state.mesh()?).len(),
        radius_mm: radius,
        ..Default::default()
    };
    if report.bodies_before > 1 && !paths.is_empty() {
        state.union(tubes(paths, radius, voxel, hw)?, blend)?;
        report.path_tubes = paths.len();
    }
    for _ in 0..3 {
        // No segments: one body (or none) is left.
        let segs = gap_segments(state.mesh()?);
        if segs.is_empty() {
            break;
        }
        report.gap_tubes += segs.len();
        state.union(tubes(&segs, radius, voxel, hw)?, blend)?;
    }
    report.bodies_after = bodies(state.mesh()?).len();
    Ok(report)
}
