//! Caps and slivers: a collapse along a row of nearly straight vertices
//! can leave a triangle with a corner all but on its long edge, which the
//! triangles beside it then touch.

use glam::DVec3;

use crate::mesh::TriMesh;
use crate::mesh::bins::BuildKeyHasher;

/// The triangles of `triangles` (over the vertices of `mesh`) with a
/// corner nearer than `height` to the line of the edge opposite it: a
/// collapse along a row of nearly straight vertices can leave one (a cap
/// with its corner all but on its long edge), and the triangles beside it
/// then touch at that corner, which MeshLab's self-intersection filter
/// selects.
pub(super) fn slivers(triangles: &[[u32; 3]], mesh: &TriMesh, height: f64) -> Vec<[u32; 3]> {
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    let thin = |t: &&[u32; 3]| {
        let v = t.map(p);
        let twice_area = (v[1] - v[0]).cross(v[2] - v[0]).length();
        let longest = (0..3)
            .map(|k| v[k].distance(v[(k + 1) % 3]))
            .fold(0.0, f64::max);
        twice_area < height * longest
    };
    triangles.iter().filter(thin).copied().collect()
}

/// Flips the long edge of every cap of `mesh` (a triangle with a corner
/// nearer than `height` to its opposite edge, between that edge's ends)
/// with the triangle across it, when that makes no edge twice: the cap and
/// its neighbour become two triangles that meet at the cap's corner, which
/// cover what they covered to within `height`. Caps whose long edge has no
/// triangle across it in `mesh` (a block's border) stay.
pub(super) fn flip_caps(mesh: &mut TriMesh, height: f64) {
    type Edges = std::collections::HashMap<(u32, u32), usize, BuildKeyHasher>;
    let mut edges: Edges =
        Edges::with_capacity_and_hasher(3 * mesh.triangles.len(), BuildKeyHasher::default());
    for (i, t) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            edges.insert((t[k], t[(k + 1) % 3]), i);
        }
    }
    for i in 0..mesh.triangles.len() {
        let Some([a, b, c]) = cap(mesh, mesh.triangles[i], height) else {
            continue;
        };
        let Some(&j) = edges.get(&(b, a)) else {
            continue;
        };
        let u = mesh.triangles[j];
        let d = u[(u.iter().position(|&v| v == b).unwrap_or(0) + 2) % 3];
        if d == c || edges.contains_key(&(c, d)) || edges.contains_key(&(d, c)) {
            continue;
        }
        for t in [[a, b, c], u] {
            for e in 0..3 {
                edges.remove(&(t[e], t[(e + 1) % 3]));
            }
        }
        mesh.triangles[i] = [c, a, d];
        mesh.triangles[j] = [c, d, b];
        for k in [i, j] {
            let t = mesh.triangles[k];
            for e in 0..3 {
                edges.insert((t[e], t[(e + 1) % 3]), k);
            }
        }
    }
}

/// `t` turned so that its third corner is a cap's (nearer than `height` to
/// the first two's edge, between them), if it has one.
fn cap(mesh: &TriMesh, t: [u32; 3], height: f64) -> Option<[u32; 3]> {
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    (0..3).find_map(|k| {
        let r = [t[k], t[(k + 1) % 3], t[(k + 2) % 3]];
        let [a, b, c] = r.map(p);
        let ab = b - a;
        let s = (c - a).dot(ab) / ab.length_squared().max(f64::MIN_POSITIVE);
        let twice_area = ab.cross(c - a).length();
        (s > 0.0 && s < 1.0 && twice_area < height * ab.length()).then_some(r)
    })
}

/// Corners nearer than this many voxels to their opposite edge's line make
/// a sliver (see `slivers`), which a block's reduction does not keep.
pub const SLIVER_VOXELS: f64 = 1e-2;
