//! Bridging: tubes that join separate bodies into one piece, first along
//! the parts' motion between their copies, then straight between the nearest
//! points of bodies still apart (along a spanning tree of the gaps between
//! them).
//!
//! Guarantees: a motion tube is laid only where it joins two bodies not yet
//! joined (its ends in different bodies), the shortest paths first; straight
//! tubes join every body left in one round, each sunk half a radius into
//! both bodies it joins; stops when the solid has one body, after a round
//! that joined nothing (tubes too thin for the voxel), or after three rounds
//! of straight tubes, saying how many bodies remain (the finishing stage
//! then stands them on a base). Bodies are counted on the cleaned
//! mesh, so a speck under the dust floor is removed, never bridged.
//!
//! Cost: each round is one union and one meshing of the solid; the
//! spanning tree is quadratic in the number of bodies (box distances; the
//! gaps of coarse samples only between bodies whose boxes are near), the
//! nearest points linear in it (at most [`SAMPLES`] points a body).

use glam::Vec3;

use super::Finishing;
use crate::error::{Error, Result};
use crate::mesh::TriMesh;
use crate::mesh::check::vertex_shells;
use crate::progress::Progress;
use crate::vdb::LevelSet;

/// Most surface points a body is represented by, for the nearest points of
/// two bodies and which body a point is in.
pub const SAMPLES: usize = 400;

/// Rounds of straight tubes before bridging gives up (the base takes over).
const ROUNDS: usize = 3;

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
    /// Bodies before bridging (with `pieces`, thickening thin walls may
    /// merge some of them).
    pub bodies_before: usize,
    /// Bodies after.
    pub bodies_after: usize,
    /// Tubes along motion paths.
    pub path_tubes: usize,
    /// Straight tubes between the nearest points of bodies left apart.
    pub gap_tubes: usize,
    /// Tubes could not join every body: the sculpture was stood on a base
    /// (see the report's `base`) with a strut from every body above it.
    pub on_base: bool,
    /// Tube radius (mm).
    pub radius_mm: f32,
}

/// The bodies of a mesh (shells enclosing volume; cavities left out): a
/// sample of each one's surface points and its bounding box.
struct Bodies {
    samples: Vec<Vec<Vec3>>,
    boxes: Vec<(Vec3, Vec3)>,
}

impl Bodies {
    fn of(mesh: &TriMesh) -> Self {
        let (all, shell_of) = vertex_shells(mesh);
        let mut verts: Vec<Vec<Vec3>> = vec![Vec::new(); all.len()];
        for (v, &s) in shell_of.iter().enumerate() {
            if s != u32::MAX && all[s as usize].volume > 0.0 {
                verts[s as usize].push(Vec3::from(mesh.positions[v]));
            }
        }
        let (mut samples, mut boxes) = (Vec::new(), Vec::new());
        for (shell, v) in all.iter().zip(verts) {
            if shell.volume <= 0.0 || v.is_empty() {
                continue;
            }
            let stride = v.len().div_ceil(SAMPLES).max(1);
            samples.push(v.into_iter().step_by(stride).collect());
            boxes.push((Vec3::from(shell.bbox_min), Vec3::from(shell.bbox_max)));
        }
        Self { samples, boxes }
    }

    fn len(&self) -> usize {
        self.samples.len()
    }

    /// The body whose sampled surface point is nearest `p`.
    fn nearest_body(&self, p: Vec3) -> usize {
        let mut best = (f32::INFINITY, 0);
        for (i, s) in self.samples.iter().enumerate() {
            // A body whose box is farther than the best point cannot win.
            let (lo, hi) = self.boxes[i];
            if p.clamp(lo, hi).distance_squared(p) >= best.0 {
                continue;
            }
            for q in s {
                let d = q.distance_squared(p);
                if d < best.0 {
                    best = (d, i);
                }
            }
        }
        best.1
    }

    /// The nearest sampled points of bodies `i` and `j`.
    fn nearest_points(&self, i: usize, j: usize) -> (Vec3, Vec3) {
        let (mut pa, mut pb, mut d) = (Vec3::ZERO, Vec3::ZERO, f32::INFINITY);
        for &a in &self.samples[i] {
            for &b in &self.samples[j] {
                let e = a.distance_squared(b);
                if e < d {
                    (pa, pb, d) = (a, b, e);
                }
            }
        }
        (pa, pb)
    }
}

/// The gap between two boxes (0 where they overlap): never more than the
/// gap between what they hold.
fn box_gap(a: (Vec3, Vec3), b: (Vec3, Vec3)) -> f32 {
    (b.0 - a.1).max(a.0 - b.1).max(Vec3::ZERO).length()
}

/// The gap between the coarse samples ([`COARSE`] points a body) of two
/// bodies.
fn coarse_gap(a: &[Vec3], b: &[Vec3]) -> f32 {
    let (sa, sb) = (a.len().div_ceil(COARSE), b.len().div_ceil(COARSE));
    let mut d = f32::INFINITY;
    for &p in a.iter().step_by(sa.max(1)) {
        for &q in b.iter().step_by(sb.max(1)) {
            d = d.min(p.distance_squared(q));
        }
    }
    d.sqrt()
}

/// Points a body is represented by when the spanning tree weighs a gap.
const COARSE: usize = 48;

/// A disjoint-set forest over `n` items.
struct Sets(Vec<usize>);

impl Sets {
    fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] != i {
            self.0[i] = self.0[self.0[i]];
            i = self.0[i];
        }
        i
    }

    /// Joins the sets of `a` and `b`; false if they were one already.
    fn join(&mut self, a: usize, b: usize) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        self.0[ra.max(rb)] = ra.min(rb);
        ra != rb
    }
}

/// The motion paths that join bodies not yet joined: shortest first, a path
/// kept when its two ends lie in bodies that the paths kept so far do not
/// already join (a spanning forest of the bodies along the motion).
fn joining_paths(bodies: &Bodies, paths: &[Vec<Vec3>]) -> Vec<Vec<Vec3>> {
    let length = |p: &Vec<Vec3>| p.windows(2).map(|w| w[0].distance(w[1])).sum::<f32>();
    let mut order: Vec<(f32, usize)> = paths
        .iter()
        .enumerate()
        .filter(|(_, p)| p.len() >= 2)
        .map(|(k, p)| (length(p), k))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut sets = Sets((0..bodies.len()).collect());
    let mut out = Vec::new();
    for (_, k) in order {
        let p = &paths[k];
        let (a, b) = (p[0], p[p.len() - 1]);
        if sets.join(bodies.nearest_body(a), bodies.nearest_body(b)) {
            out.push(p.clone());
        }
    }
    out
}

/// Straight segments joining all the bodies along a minimum spanning tree
/// of the gaps between them (Prim's algorithm on the gaps between coarse
/// samples, weighed only for bodies whose boxes are nearer than the best
/// gap so far), each between the nearest sampled surface points of the
/// pair, lengthened by `sink` into both.
fn gap_segments(bodies: &Bodies, sink: f32) -> Vec<Vec<Vec3>> {
    let n = bodies.len();
    if n < 2 {
        return Vec::new();
    }
    let mut in_tree = vec![false; n];
    let mut best = vec![(f32::INFINITY, 0usize); n];
    let mut out = Vec::new();
    let mut j = 0;
    for _ in 1..n {
        in_tree[j] = true;
        let mut next = None;
        for k in (0..n).filter(|&k| !in_tree[k]) {
            if box_gap(bodies.boxes[j], bodies.boxes[k]) < best[k].0 {
                let e = coarse_gap(&bodies.samples[j], &bodies.samples[k]);
                if e < best[k].0 {
                    best[k] = (e, j);
                }
            }
            if next.is_none_or(|m: usize| best[k].0 < best[m].0) {
                next = Some(k);
            }
        }
        let Some(k) = next else { break };
        let (a, b) = bodies.nearest_points(best[k].1, k);
        let d = (b - a).normalize_or_zero() * sink;
        out.push(vec![a - d, b + d]);
        j = k;
    }
    out
}

/// Joins the bodies of the solid into one with tubes of `radius`: first
/// along the motion `paths` (print mm; asked for only when there are
/// several bodies), then, for bodies still apart, straight tubes between
/// their nearest points. Tubes are fused with a fillet of `blend` (0:
/// sharp).
///
/// # Errors
/// An OpenVDB failure, or cancellation.
pub fn bridge(
    state: &mut Finishing,
    paths: &dyn Fn() -> Vec<Vec<Vec3>>,
    radius: f32,
    blend: f32,
    progress: &Progress,
) -> Result<BridgeReport> {
    let (voxel, hw) = (state.voxel(), state.level_set().half_width());
    let mut bodies = Bodies::of(state.mesh()?);
    let mut report = BridgeReport {
        bodies_before: bodies.len(),
        radius_mm: radius,
        ..Default::default()
    };
    if bodies.len() > 1 {
        progress.begin("finish");
        let along = joining_paths(&bodies, &paths());
        if !along.is_empty() {
            report.path_tubes = along.len();
            state.union(tubes(&along, radius, voxel, hw)?, blend)?;
            progress.checkpoint()?;
            bodies = Bodies::of(state.mesh()?);
        }
    }
    for _ in 0..ROUNDS {
        let segs = gap_segments(&bodies, 0.5 * radius);
        if segs.is_empty() {
            break;
        }
        let apart = bodies.len();
        report.gap_tubes += segs.len();
        state.union(tubes(&segs, radius, voxel, hw)?, blend)?;
        progress.checkpoint()?;
        bodies = Bodies::of(state.mesh()?);
        // Tubes too thin to survive meshing do no better a second time.
        if bodies.len() >= apart {
            break;
        }
    }
    report.bodies_after = bodies.len();
    Ok(report)
}

/// The number of bodies of `mesh` (shells enclosing volume).
pub fn count_bodies(mesh: &TriMesh) -> usize {
    Bodies::of(mesh).len()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube_bodies(corners: &[[f32; 3]]) -> Bodies {
        Bodies {
            samples: corners
                .iter()
                .map(|&c| {
                    let c = Vec3::from(c);
                    vec![c, c + Vec3::ONE]
                })
                .collect(),
            boxes: corners
                .iter()
                .map(|&c| (Vec3::from(c), Vec3::from(c) + Vec3::ONE))
                .collect(),
        }
    }

    /// Four unit boxes in a row and one off to the side: the tree joins
    /// each to its nearest neighbour, one segment fewer than bodies, each
    /// between the facing corners and sunk into both.
    #[test]
    fn the_spanning_tree_joins_neighbours_by_their_gaps() {
        let b = cube_bodies(&[
            [0.0, 0.0, 0.0],
            [6.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
            [9.0, 0.0, 0.0],
            [3.0, 5.0, 0.0],
        ]);
        let segs = gap_segments(&b, 0.5);
        assert_eq!(segs.len(), 4);
        let total: f32 = segs.iter().map(|s| s[0].distance(s[1])).sum();
        // Gaps of 2 between neighbours in the row (corner to corner: the
        // samples are the corners), 4 up to the side box, each plus 2 x 0.5.
        let row = Vec3::new(1.0, 1.0, 1.0).distance(Vec3::new(3.0, 0.0, 0.0));
        let side = Vec3::new(4.0, 1.0, 1.0).distance(Vec3::new(3.0, 5.0, 0.0));
        assert!((total - (3.0 * row + side + 4.0)).abs() < 1e-4, "{total}");
        assert!(gap_segments(&cube_bodies(&[[0.0; 3]]), 0.5).is_empty());
    }

    /// Of paths between the same two bodies only the shortest is kept; a
    /// path within one body is dropped.
    #[test]
    fn motion_paths_are_kept_only_where_they_join() {
        let b = cube_bodies(&[[0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [10.0, 0.0, 0.0]]);
        let long = vec![
            Vec3::splat(0.5),
            Vec3::new(3.0, 4.0, 0.5),
            Vec3::new(5.5, 0.5, 0.5),
        ];
        let short = vec![Vec3::splat(0.5), Vec3::new(5.5, 0.5, 0.5)];
        let inside = vec![Vec3::splat(0.2), Vec3::splat(0.8)];
        let next = vec![Vec3::new(5.5, 0.5, 0.5), Vec3::new(10.5, 0.5, 0.5)];
        let kept = joining_paths(&b, &[long, inside, short.clone(), next.clone()]);
        assert_eq!(kept, vec![short, next]);
    }
}
