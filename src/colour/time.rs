//! The time of every output vertex: when the animation put the surface it
//! lies on there.
//!
//! The sources are the plan's own solids, with a time at every corner
//! ([`crate::technique::SolidTime`]): a copy's or a block's one time, a
//! sweep's sample times (so a point on a swept wall gets the instant the
//! surface passed it, interpolated across the interval), and for motion
//! elasticity the surface particles where the advection left them, each at
//! its lagged time. A vertex takes the time of the nearest point of the
//! nearest source triangle within `reach` (barycentric on that triangle);
//! where several sources lie within `tie` of the nearest (copies whose
//! surfaces coincide to within the mesher's half voxel, as a looping walk's
//! first and last), the latest of them, as the bands choose.
//!
//! # Guarantees and limits
//! - Exact where the output lies on a source surface: the nearest source
//!   triangle is found among every triangle whose box comes within the
//!   distance, not sampled.
//! - Where no source is within reach (bridging tubes, a base, filled
//!   cavities' walls, thickened walls beyond the reach), a vertex takes the
//!   time of the nearest timed vertex along the mesh's edges, so a tube
//!   shades from the time at one end to the time at the other. A body with
//!   no timed vertex at all takes the range's start.
//! - Where copies' surfaces meet, the crease is where the two nearest
//!   surfaces swap, to within the mesher's vertex placement (a fraction of
//!   a voxel).
//! - Same mesh and sources = same times, on any number of threads.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::mesh::TriMesh;
use crate::mesh::bins::Bins;
use crate::technique::Plan;

/// Triangles (or single points) with a time at every corner.
#[derive(Debug, Clone, Default)]
pub struct Sources {
    mesh: TriMesh,
    times: Vec<f32>,
}

impl Sources {
    /// Every solid of `plan`, with its times.
    pub fn from_plan(plan: &Plan) -> Self {
        let mut out = Sources::default();
        for (i, s) in plan.solids.iter().enumerate() {
            let base = out.mesh.positions.len() as u32;
            let n = (s.points.len() / 3) as u32;
            out.mesh
                .positions
                .extend(s.points.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
            out.times.extend((0..n).map(|k| plan.time_of(i, k)));
            out.mesh.triangles.extend(
                s.triangles
                    .chunks_exact(3)
                    .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
            );
        }
        out
    }

    /// Points, each with its time (motion elasticity's particles).
    pub fn from_points(points: &[Vec3], times: &[f32]) -> Self {
        Sources {
            mesh: TriMesh {
                positions: points.iter().map(|p| p.to_array()).collect(),
                triangles: (0..points.len() as u32).map(|i| [i, i, i]).collect(),
            },
            times: times.to_vec(),
        }
    }

    /// Source triangles.
    pub fn len(&self) -> usize {
        self.mesh.triangles.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.mesh.triangles.is_empty()
    }

    /// The time at the point of triangle `t` nearest `q`, and its distance.
    fn nearest_on(&self, t: u32, q: DVec3) -> (f64, f32) {
        let tri = self.mesh.triangles[t as usize];
        let [a, b, c] = tri.map(|i| DVec3::from(self.mesh.positions[i as usize].map(f64::from)));
        let (p, w) = closest_on_triangle(q, a, b, c);
        let [ta, tb, tc] = tri.map(|i| f64::from(self.times[i as usize]));
        (p.distance(q), (w[0] * ta + w[1] * tb + w[2] * tc) as f32)
    }
}

/// The time of every vertex of `mesh` (see the module's doc): from the
/// nearest source within `reach` (mm) — the latest of those within `tie`
/// (mm) of the nearest —, else along the mesh from the nearest timed
/// vertex; `fallback` for a body with none.
pub fn vertex_times(
    mesh: &TriMesh,
    sources: &Sources,
    reach: f64,
    tie: f64,
    fallback: f32,
) -> Vec<f32> {
    if sources.is_empty() {
        return vec![fallback; mesh.positions.len()];
    }
    let bins = Bins::new(&sources.mesh, reach, 1.0);
    let direct: Vec<Option<f32>> = mesh
        .positions
        .par_iter()
        .map_init(Vec::new, |near: &mut Vec<(f64, f32)>, p| {
            let q = DVec3::from(p.map(f64::from));
            let r = DVec3::splat(reach);
            near.clear();
            bins.for_each_near(q - r, q + r, |t| {
                let (lo, hi) = bins.boxes[t as usize];
                let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
                if (lo - q).max(q - hi).max(DVec3::ZERO).length_squared() > reach * reach {
                    return;
                }
                let (d, time) = sources.nearest_on(t, q);
                if d <= reach {
                    near.push((d, time));
                }
            });
            // The latest of the surfaces within `tie` of the nearest: where
            // two copies' surfaces lie closer than the mesher can tell
            // apart, the later one (as the bands have it), not a speckle
            // of both. A maximum: the same whatever order cells list
            // triangles in.
            let nearest = near.iter().map(|n| n.0).fold(f64::INFINITY, f64::min);
            near.iter()
                .filter(|n| n.0 <= nearest + tie)
                .map(|n| n.1)
                .reduce(f32::max)
        })
        .collect();
    spread_along_edges(mesh, direct, fallback)
}

/// A heap entry: distance along edges, vertex, time it carries.
#[derive(PartialEq)]
struct Front(f64, u32, f32);

impl Eq for Front {}

impl Ord for Front {
    fn cmp(&self, o: &Self) -> Ordering {
        // Smallest distance first, then the lowest vertex.
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

impl PartialOrd for Front {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Gives every vertex without a time the time of the nearest timed vertex
/// along the mesh's edges (Dijkstra from all timed vertices at once).
fn spread_along_edges(mesh: &TriMesh, direct: Vec<Option<f32>>, fallback: f32) -> Vec<f32> {
    if direct.iter().all(Option::is_some) {
        return direct.into_iter().map(|t| t.unwrap_or(fallback)).collect();
    }
    let n = mesh.positions.len();
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in &mesh.triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
        }
    }
    let pos = |i: u32| Vec3::from(mesh.positions[i as usize]);
    let mut dist = vec![f64::INFINITY; n];
    let mut time = vec![fallback; n];
    let mut heap = BinaryHeap::new();
    for (i, t) in direct.iter().enumerate() {
        if let Some(t) = t {
            dist[i] = 0.0;
            time[i] = *t;
            heap.push(Front(0.0, i as u32, *t));
        }
    }
    while let Some(Front(d, v, t)) = heap.pop() {
        if d > dist[v as usize] {
            continue;
        }
        for &w in &neighbours[v as usize] {
            let nd = d + f64::from(pos(v).distance(pos(w)));
            if nd < dist[w as usize] {
                dist[w as usize] = nd;
                time[w as usize] = t;
                heap.push(Front(nd, w, t));
            }
        }
    }
    time
}

/// The point of triangle `abc` nearest `p`, with its barycentric weights
/// (Ericson, Real-Time Collision Detection, 5.1.5); degenerate triangles
/// (a point, a segment) give their nearest corner or edge point.
fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, [f64; 3]) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0]);
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, [0.0, 1.0 - w, w]);
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        return (a, [1.0, 0.0, 0.0]);
    }
    let (v, w) = (vb / denom, vc / denom);
    (a + ab * v + ac * w, [1.0 - v - w, v, w])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_point_of_a_triangle_and_its_weights() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        let (p, w) = closest_on_triangle(DVec3::new(0.25, 0.25, 3.0), a, b, c);
        assert!(p.distance(DVec3::new(0.25, 0.25, 0.0)) < 1e-12);
        assert!((w[0] - 0.5).abs() < 1e-12 && (w[1] - 0.25).abs() < 1e-12);
        let (p, w) = closest_on_triangle(DVec3::new(2.0, -1.0, 0.0), a, b, c);
        assert_eq!((p, w), (b, [0.0, 1.0, 0.0]));
        let (p, _) = closest_on_triangle(DVec3::new(1.0, 1.0, 0.0), a, b, c);
        assert!(p.distance(DVec3::new(0.5, 0.5, 0.0)) < 1e-12);
        // A point source.
        let (p, w) = closest_on_triangle(DVec3::ONE, a, a, a);
        assert_eq!((p, w), (a, [1.0, 0.0, 0.0]));
    }

    #[test]
    fn times_interpolate_along_a_swept_wall_and_spread_past_the_reach() {
        // A wall from x = 0 (t = 0) to x = 10 (t = 1), and a mesh strip
        // along it that goes on to x = 20, beyond any source.
        let sources = Sources {
            mesh: TriMesh {
                positions: vec![[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                triangles: vec![[0, 1, 2]],
            },
            times: vec![0.0, 1.0, 0.0],
        };
        let xs = [0.0f32, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0];
        let mut mesh = TriMesh::default();
        for &x in &xs {
            mesh.positions.push([x, 0.0, 0.1]);
            mesh.positions.push([x, 0.1, 0.1]);
        }
        for k in 0..xs.len() as u32 - 1 {
            let (a, b, c, d) = (2 * k, 2 * k + 1, 2 * k + 2, 2 * k + 3);
            mesh.triangles.push([a, c, b]);
            mesh.triangles.push([b, c, d]);
        }
        let t = vertex_times(&mesh, &sources, 0.5, 0.0, -1.0);
        for (k, &x) in xs.iter().enumerate().take(5) {
            assert!((t[2 * k] - x / 10.0).abs() < 1e-5, "{x}: {}", t[2 * k]);
        }
        // Past the wall's end: the time of the last timed vertex.
        assert!((t[10] - 1.0).abs() < 1e-5 && (t[12] - 1.0).abs() < 1e-5);
        assert_eq!(t, vertex_times(&mesh, &sources, 0.5, 0.0, -1.0));
    }
}
