//! The two-sided distance of a cube's result from its full mesh, sampled,
//! and where it misses.

use glam::DVec3;

use super::block::{Topology, turned};
use super::caps::{SLIVER_VOXELS, slivers};
use super::{Ask, Region};
use crate::mesh::TriMesh;
use crate::mesh::bins::Bins;

/// The most samples a voxel apart on the result's triangles: at most this
/// many voxels lie between two samples along an edge or across a face.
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
}

/// The two-sided distance of the reduced block `after` from `before`
/// (binned in `bins`), sampled as the module documentation says.
pub(super) fn distances(
    before: &TriMesh,
    after: &TriMesh,
    bins: &Bins,
    topology: &Topology,
    ask: &Ask,
) -> Distances {
    let tol = ask.tolerance;
    let changed: Vec<[u32; 3]> = after
        .triangles
        .iter()
        .copied()
        .filter(|&t| !topology.has(t))
        .collect();
    let (to_full, mut far_triangles) =
        farthest_of_result(&changed, before, bins, tol, SPACING * ask.voxel);
    far_triangles.extend(slivers(&changed, before, SLIVER_VOXELS * ask.voxel));
    let (from_full, far_vertices) = farthest_of_full(before, after, tol);
    Distances {
        to_full,
        from_full,
        far_triangles,
        far_vertices,
    }
}

impl Distances {
    /// Whether the result is within the tolerance both ways, with no
    /// sliver.
    pub(super) fn passes(&self) -> bool {
        self.far_triangles.is_empty() && self.far_vertices.is_empty()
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

/// The farthest sample of `triangles` (over the vertices of `full`, the
/// result's triangles that are not `full`'s) from `full`, counted up to
/// twice `tol` (a figure past that is twice `tol`), and the triangles with
/// a sample past `tol`: each triangle's centroid, the inside points of its
/// edges (each edge once) and of its face, at most `spacing` apart. A
/// sample's search stops at the first triangle within `tol` (its own
/// cell's first), so the figure is an upper bound of the farthest sample's
/// distance: exact only past `tol`, where it fails.
fn farthest_of_result(
    triangles: &[[u32; 3]],
    full: &TriMesh,
    bins: &Bins,
    tol: f64,
    spacing: f64,
) -> (f64, Vec<[u32; 3]>) {
    let p = |i: u32| DVec3::from(full.positions[i as usize].map(f64::from));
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
                for i in 1..n {
                    let s = i as f64 / n as f64;
                    worst = worst.max(far(v[k].lerp(v[(k + 1) % 3], s)));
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
/// as in [`farthest_of_result`]; a vertex `mesh` keeps and the centroid of
/// a triangle it keeps are on it, and are not searched.
/// The far vertices come back too: those past `tol`, and the corners of
/// the triangles whose centroid is.
fn farthest_of_full(full: &TriMesh, mesh: &TriMesh, tol: f64) -> (f64, Vec<u32>) {
    let bins = Bins::new(mesh, 0.0, 1.0);
    let hint = std::cell::Cell::new(0);
    let far = |q: DVec3| distance(q, mesh, &bins, (2.0 * tol, tol), &hint).min(2.0 * tol);
    let p = |i: u32| DVec3::from(full.positions[i as usize].map(f64::from));
    let mut kept_vertex = vec![false; full.positions.len()];
    for &v in mesh.triangles.iter().flatten() {
        kept_vertex[v as usize] = true;
    }
    let mut kept: Vec<[u32; 3]> = mesh.triangles.iter().map(|&t| turned(t)).collect();
    kept.sort_unstable();
    let mut worst = 0.0f64;
    let mut misses = Vec::new();
    for i in (0..full.positions.len() as u32).filter(|&i| !kept_vertex[i as usize]) {
        let d = far(p(i));
        if d > tol {
            misses.push(i);
        }
        worst = worst.max(d);
    }
    let removed = full
        .triangles
        .iter()
        .filter(|&&t| kept.binary_search(&turned(t)).is_err());
    for t in removed {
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
