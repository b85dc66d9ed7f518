//! The two-sided distance of a cube's result from its full mesh, sampled,
//! and where it misses.

use glam::DVec3;

use super::block::{Topology, turned};
use super::caps::{SLIVER_VOXELS, slivers};
use super::cubes::Reference;
use super::{Ask, Region};
use crate::mesh::TriMesh;
use crate::mesh::bins::Bins;

/// The most samples a voxel apart across the result's triangles' faces:
/// at most this many voxels lie between two samples there (along an edge,
/// at most the tolerance).
pub const SPACING: f64 = 1.0;

/// How far a reduced block is measured from its full mesh both ways, and
/// where it is farther than the tolerance or left a sliver.
pub(super) struct Distances {
    /// The farthest sample of the result from the full mesh (mm).
    pub(super) to_full: f64,
    /// The farthest sample of the full mesh from the result (mm).
    pub(super) from_full: f64,
    /// Triangles of the result with a sample past the tolerance, and its
    /// slivers.
    far_triangles: Vec<[u32; 3]>,
    /// Vertices of the full mesh past the tolerance from the result (or
    /// with a triangle whose centroid is).
    far_vertices: Vec<u32>,
    /// In the second pass, the full mesh's points (vertices and centroids)
    /// past the tolerance from the result.
    far_points: Vec<DVec3>,
}

/// The two-sided distance of the reduced block `after` from the full
/// mesh, sampled as the module documentation says. In the first pass
/// (`full` is `None`) the full mesh is the block's own, `before` (binned in
/// `bins`). In the second, `before` is the first's result and `full` the
/// full mesh's triangles around it: each sample of the changed triangles
/// is measured against them, and each of their points (vertices and
/// centroids) within the tolerance of a triangle of `before` that `after`
/// removed against `after`. The first pass put every point of the full
/// mesh within the tolerance of a triangle of its result; a kept one still
/// has it, and a removed one's block measured it here.
pub(super) fn distances(
    (before, bins): (&TriMesh, &Bins),
    after: &TriMesh,
    full: Option<&Reference>,
    topology: &Topology,
    ask: &Ask,
) -> Distances {
    let tol = ask.tolerance;
    let moved = moved(before, after);
    let changed = changed(after, topology, &moved);
    let (mesh, mesh_bins) = full.map_or((before, bins), |r| (&r.mesh, &r.bins));
    let spacing = SPACING * ask.voxel;
    let (to_full, mut far_triangles) =
        farthest_of_result(&changed, &after.positions, mesh, mesh_bins, tol, spacing);
    far_triangles.extend(slivers(&changed, after, SLIVER_VOXELS * ask.voxel));
    let mut far = Distances {
        to_full,
        from_full: 0.0,
        far_triangles,
        far_vertices: Vec::new(),
        far_points: Vec::new(),
    };
    match full {
        None => (far.from_full, far.far_vertices) = farthest_of_full(before, after, &moved, tol),
        Some(r) => {
            let removed = TriMesh {
                positions: before.positions.clone(),
                triangles: removed(before, after, &moved),
            };
            (far.from_full, far.far_points) = farthest_covered(&r.mesh, &removed, after, tol);
        }
    }
    far
}

/// Which vertices of `before` the reduction `after` moved.
fn moved(before: &TriMesh, after: &TriMesh) -> Vec<bool> {
    before
        .positions
        .iter()
        .zip(&after.positions)
        .map(|(a, b)| a != b)
        .collect()
}

/// The triangles of `after` that are not triangles of the block
/// (`topology`) where they were: new, or with a moved corner.
fn changed(after: &TriMesh, topology: &Topology, moved: &[bool]) -> Vec<[u32; 3]> {
    after
        .triangles
        .iter()
        .copied()
        .filter(|&t| !topology.has(t) || t.iter().any(|&v| moved[v as usize]))
        .collect()
}

/// The triangles of `before` that `after` does not keep where they were.
fn removed(before: &TriMesh, after: &TriMesh, moved: &[bool]) -> Vec<[u32; 3]> {
    let mut kept: Vec<[u32; 3]> = after
        .triangles
        .iter()
        .filter(|t| t.iter().all(|&v| !moved[v as usize]))
        .map(|&t| turned(t))
        .collect();
    kept.sort_unstable();
    before
        .triangles
        .iter()
        .copied()
        .filter(|&t| kept.binary_search(&turned(t)).is_err())
        .collect()
}

/// The farthest point (vertex or centroid) of `full` from `mesh` among
/// those within `tol` of `removed`, counted as in [`farthest_of_result`],
/// and those past `tol`.
fn farthest_covered(
    full: &TriMesh,
    removed: &TriMesh,
    mesh: &TriMesh,
    tol: f64,
) -> (f64, Vec<DVec3>) {
    if removed.triangles.is_empty() {
        return (0.0, Vec::new());
    }
    let (near_bins, bins) = (Bins::new(removed, 0.0, 1.0), Bins::new(mesh, 0.0, 1.0));
    let (hint, near_hint) = (std::cell::Cell::new(0), std::cell::Cell::new(0));
    let region = super::Region::of(removed, removed.triangles.iter().flatten().copied(), tol);
    let inside = |q: DVec3| q.cmpge(region.lo).all() && q.cmple(region.hi).all();
    let p = |i: u32| DVec3::from(full.positions[i as usize].map(f64::from));
    let centroids = full.triangles.iter().map(|t| {
        let [a, b, c] = t.map(p);
        (a + b + c) / 3.0
    });
    let points = (0..full.positions.len() as u32).map(p).chain(centroids);
    let mut worst = 0.0f64;
    let mut misses = Vec::new();
    for q in points.filter(|&q| inside(q)) {
        if distance(q, removed, &near_bins, (tol, tol), &near_hint) > tol {
            continue;
        }
        let d = distance(q, mesh, &bins, (2.0 * tol, tol), &hint).min(2.0 * tol);
        if d > tol {
            misses.push(q);
        }
        worst = worst.max(d);
    }
    (worst, misses)
}

impl Distances {
    /// Whether the result is within the tolerance both ways, with no
    /// sliver.
    pub(super) fn passes(&self) -> bool {
        self.far_triangles.is_empty() && self.far_vertices.is_empty() && self.far_points.is_empty()
    }

    /// Locks the vertices of `before` (binned in `bins`) where the result
    /// missed: the far full vertices, and every full vertex in the box
    /// (grown by twice `tol`) of a far triangle of the result, so that the
    /// next round keeps the full mesh there; whether any was not locked
    /// before.
    pub(super) fn lock_misses(
        &self,
        before: &TriMesh,
        bins: &Bins,
        margin: f64,
        lock: &mut [bool],
    ) -> bool {
        let mut more = false;
        let mut set = |v: u32| {
            more |= !lock[v as usize];
            lock[v as usize] = true;
        };
        for &v in &self.far_vertices {
            set(v);
        }
        let m = DVec3::splat(margin);
        for &q in &self.far_points {
            let region = Region {
                lo: q - m,
                hi: q + m,
            };
            region.each_vertex(before, bins, &mut set);
        }
        for t in &self.far_triangles {
            Region::of(before, t.iter().copied(), margin).each_vertex(before, bins, &mut set);
        }
        more
    }
}

/// The distance from `q` to the nearest triangle of `mesh` (binned in
/// `bins`) among those in the cells within `reach` of it, stopping at the
/// first within `enough`; infinite when none is listed there. The triangle
/// in `hint` (the last search's find, as samples come in order along a
/// triangle) is tried first, and the find is left there.
fn distance(
    q: DVec3,
    mesh: &TriMesh,
    bins: &Bins,
    (reach, enough): (f64, f64),
    hint: &std::cell::Cell<u32>,
) -> f64 {
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    let to = |t: u32| {
        let [a, b, c] = mesh.triangles[t as usize].map(p);
        point_triangle(q, a, b, c)
    };
    let first = mesh
        .triangles
        .get(hint.get() as usize)
        .map_or(f64::INFINITY, |_| to(hint.get()));
    if first <= enough {
        return first;
    }
    let mut best = first;
    let r = DVec3::splat(reach);
    bins.until_near(q, q - r, q + r, |t| {
        best = best.min(to(t));
        if best <= enough {
            hint.set(t);
        }
        best <= enough
    });
    best
}

/// The farthest sample of `triangles` (the result's changed triangles,
/// over the vertices `corners`) from `full`, counted up to twice `tol` (a
/// figure past that is twice `tol`), and the triangles with a sample past
/// `tol`: each triangle's centroid, the inside points of its edges (each
/// edge once) at most `tol` apart (a long edge across a crease of the full
/// mesh is farthest from it inside, where samples a voxel apart missed
/// it by half the tolerance), and of its face at most `spacing` apart. A
/// sample's search stops at the first triangle within `tol` (its own
/// cell's first), so the figure is an upper bound of the farthest sample's
/// distance: exact only past `tol`, where it fails.
fn farthest_of_result(
    triangles: &[[u32; 3]],
    corners: &[[f32; 3]],
    full: &TriMesh,
    bins: &Bins,
    tol: f64,
    spacing: f64,
) -> (f64, Vec<[u32; 3]>) {
    let p = |i: u32| DVec3::from(corners[i as usize].map(f64::from));
    let hint = std::cell::Cell::new(0);
    let far = |q: DVec3| distance(q, full, bins, (2.0 * tol, tol), &hint).min(2.0 * tol);
    let mut worst_of_all = 0.0f64;
    let mut misses = Vec::new();
    for t in triangles {
        let mut worst = 0.0f64;
        let v = t.map(p);
        let longest = (0..3)
            .map(|k| v[k].distance(v[(k + 1) % 3]))
            .fold(0.0, f64::max);
        let n = ((longest / spacing).ceil() as usize).max(3);
        worst = worst.max(far((v[0] + v[1] + v[2]) / 3.0));
        for k in 0..3 {
            if t[k] < t[(k + 1) % 3] {
                let (a, b) = (v[k], v[(k + 1) % 3]);
                let m = ((a.distance(b) / tol).ceil() as usize).max(2);
                for i in 1..m {
                    worst = worst.max(far(a.lerp(b, i as f64 / m as f64)));
                }
            }
        }
        for i in 1..n {
            for j in 1..n - i {
                let (a, b) = (i as f64 / n as f64, j as f64 / n as f64);
                worst = worst.max(far(v[0] * (1.0 - a - b) + v[1] * a + v[2] * b));
            }
        }
        if worst > tol {
            misses.push(*t);
        }
        worst_of_all = worst_of_all.max(worst);
    }
    (worst_of_all, misses)
}

/// The farthest vertex or triangle centroid of `full` from `mesh`, counted
/// as in [`farthest_of_result`]; a vertex `mesh` keeps unmoved and the
/// centroid of a triangle it keeps unmoved are on it, and are not searched.
/// The far vertices come back too: those past `tol`, and the corners of
/// the triangles whose centroid is.
fn farthest_of_full(full: &TriMesh, mesh: &TriMesh, moved: &[bool], tol: f64) -> (f64, Vec<u32>) {
    let bins = Bins::new(mesh, 0.0, 1.0);
    let hint = std::cell::Cell::new(0);
    let far = |q: DVec3| distance(q, mesh, &bins, (2.0 * tol, tol), &hint).min(2.0 * tol);
    let p = |i: u32| DVec3::from(full.positions[i as usize].map(f64::from));
    let mut kept_vertex = vec![false; full.positions.len()];
    for &v in mesh.triangles.iter().flatten() {
        kept_vertex[v as usize] = !moved[v as usize];
    }
    let mut worst = 0.0f64;
    let mut misses = Vec::new();
    for i in (0..full.positions.len() as u32).filter(|&i| !kept_vertex[i as usize]) {
        let d = far(p(i));
        if d > tol {
            misses.push(i);
        }
        worst = worst.max(d);
    }
    for t in removed(full, mesh, moved) {
        let [a, b, c] = t.map(p);
        let d = far((a + b + c) / 3.0);
        if d > tol {
            misses.extend(t);
        }
        worst = worst.max(d);
    }
    (worst, misses)
}

/// The distance from `q` to the triangle `a b c` (Ericson's closest point
/// by Voronoi regions).
pub fn point_triangle(q: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (ab, ac, aq) = (b - a, c - a, q - a);
    let (d1, d2) = (ab.dot(aq), ac.dot(aq));
    if d1 <= 0.0 && d2 <= 0.0 {
        return aq.length();
    }
    let bq = q - b;
    let (d3, d4) = (ab.dot(bq), ac.dot(bq));
    if d3 >= 0.0 && d4 <= d3 {
        return bq.length();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return q.distance(a + ab * (d1 / (d1 - d3)));
    }
    let cq = q - c;
    let (d5, d6) = (ab.dot(cq), ac.dot(cq));
    if d6 >= 0.0 && d5 <= d6 {
        return cq.length();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return q.distance(a + ac * (d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return q.distance(b + (c - b) * w);
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        // Degenerate: the nearest of its corners.
        return aq.length().min(bq.length()).min(cq.length());
    }
    let (v, w) = (vb / denom, vc / denom);
    q.distance(a + ab * v + ac * w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_triangle_distances() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        let d = |q: [f64; 3]| point_triangle(DVec3::from(q), a, b, c);
        assert!((d([0.25, 0.25, 2.0]) - 2.0).abs() < 1e-12);
        assert!((d([-1.0, -1.0, 0.0]) - 2f64.sqrt()).abs() < 1e-12);
        assert!((d([0.5, -3.0, 4.0]) - 5.0).abs() < 1e-12);
        assert!((d([1.0, 1.0, 0.0]) - 0.5f64.sqrt()).abs() < 1e-12);
        assert!((d([3.0, 0.0, 0.0]) - 2.0).abs() < 1e-12);
    }
}
