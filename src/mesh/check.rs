//! Printability checks every written mesh must pass.
//!
//! A mesh is *printable* here when it is closed (every edge has exactly two
//! faces), 2-manifold (also at vertices: each vertex's faces form one fan),
//! consistently oriented (every directed edge is met once, in reverse, by its
//! neighbour), free of degenerate (repeated-index) triangles, and encloses a
//! positive volume with outward normals. Shells are counted: a shell of
//! positive volume is a *body*, one of negative volume a *cavity* (a void
//! inside a body). Not checked here: self-intersection and wall thickness.

use std::collections::HashMap;

use super::TriMesh;

/// What [`check`] found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MeshReport {
    /// Triangles.
    pub triangles: usize,
    /// Vertices referenced by triangles.
    pub vertices: usize,
    /// Edges with a single face.
    pub boundary_edges: usize,
    /// Edges with more than two faces, or met twice in the same direction.
    pub non_manifold_edges: usize,
    /// Vertices whose faces form more than one fan.
    pub non_manifold_vertices: usize,
    /// Triangles with a repeated vertex index or non-finite coordinates.
    pub degenerate_triangles: usize,
    /// Signed volume (model units cubed).
    pub volume: f64,
    /// Surface area (model units squared).
    pub area: f64,
    /// Connected shells.
    pub shells: usize,
    /// Shells of positive volume: separate solid pieces.
    pub bodies: usize,
    /// Shells of negative volume (voids), each inside a body's bounds.
    pub cavities: usize,
    /// Shells of negative volume not inside any body: inverted geometry.
    pub inverted_shells: usize,
    /// Bounding box minimum.
    pub bbox_min: [f32; 3],
    /// Bounding box maximum.
    pub bbox_max: [f32; 3],
}

impl MeshReport {
    /// Closed: no boundary edges.
    pub fn closed(&self) -> bool {
        self.boundary_edges == 0
    }

    /// 2-manifold at edges and vertices, no degenerate triangles.
    pub fn manifold(&self) -> bool {
        self.non_manifold_edges == 0
            && self.non_manifold_vertices == 0
            && self.degenerate_triangles == 0
    }

    /// Outward: positive total volume and no inverted shell.
    pub fn outward(&self) -> bool {
        self.volume > 0.0 && self.inverted_shells == 0
    }

    /// All the above and at least one triangle.
    pub fn printable(&self) -> bool {
        self.triangles > 0 && self.closed() && self.manifold() && self.outward()
    }

    /// The first failed check, in words, or `None` when printable.
    pub fn failure(&self) -> Option<String> {
        if self.triangles == 0 {
            return Some("the mesh is empty: it has no triangles".into());
        }
        let counts = [
            (self.boundary_edges, "boundary edges (not closed)"),
            (self.degenerate_triangles, "degenerate triangles"),
            (
                self.non_manifold_edges,
                "non-manifold or inconsistently oriented edges",
            ),
            (self.non_manifold_vertices, "non-manifold vertices"),
        ];
        if let Some((n, what)) = counts.iter().find(|(n, _)| *n > 0) {
            return Some(format!("{n} {what}"));
        }
        if !self.outward() {
            return Some(format!(
                "not outward-facing (volume {:.3}, {} inverted shells)",
                self.volume, self.inverted_shells
            ));
        }
        None
    }
}

/// One connected shell of a mesh.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Shell {
    /// Triangles in the shell.
    pub triangles: usize,
    /// Signed volume (positive: a body; negative: a cavity or inverted).
    pub volume: f64,
    /// Centroid of the enclosed volume.
    pub centroid: [f64; 3],
    /// Bounding box minimum.
    pub bbox_min: [f32; 3],
    /// Bounding box maximum.
    pub bbox_max: [f32; 3],
}

/// The connected shells of `mesh` (triangles sharing vertices), in order of
/// their first triangle.
pub fn shells(mesh: &TriMesh) -> Vec<Shell> {
    shells_of(mesh, &in_range(mesh))
}

/// Which triangles have all three indices in range.
fn in_range(mesh: &TriMesh) -> Vec<bool> {
    let n = mesh.positions.len();
    mesh.triangles
        .iter()
        .map(|t| t.iter().all(|&v| (v as usize) < n))
        .collect()
}

/// The shells of `mesh` and, for every vertex, the index of its shell in
/// that list (`u32::MAX` for vertices no triangle uses).
pub fn vertex_shells(mesh: &TriMesh) -> (Vec<Shell>, Vec<u32>) {
    let n = mesh.positions.len();
    let valid = in_range(mesh);
    let list = shells_of(mesh, &valid);
    let mut parent: Vec<u32> = (0..n as u32).collect();
    union_triangles(mesh, &valid, &mut parent);
    let mut shell_of_root: HashMap<u32, u32> = HashMap::new();
    let mut per_vertex = vec![u32::MAX; n];
    for (ti, t) in mesh.triangles.iter().enumerate() {
        if !valid[ti] {
            continue;
        }
        let root = find(&mut parent, t[0]);
        let next = shell_of_root.len() as u32;
        let s = *shell_of_root.entry(root).or_insert(next);
        for &v in t {
            per_vertex[v as usize] = s;
        }
    }
    (list, per_vertex)
}

/// Joins, in the vertex union-find `parent`, the vertices of every triangle
/// marked `valid`: afterwards [`find`] names each connected region.
pub(crate) fn union_triangles(mesh: &TriMesh, valid: &[bool], parent: &mut [u32]) {
    for (ti, t) in mesh.triangles.iter().enumerate() {
        if valid[ti] {
            let r0 = find(parent, t[0]);
            for &v in &t[1..] {
                let r = find(parent, v);
                if r != r0 {
                    parent[r as usize] = r0;
                }
            }
        }
    }
}

fn shells_of(mesh: &TriMesh, valid: &[bool]) -> Vec<Shell> {
    let tris = &mesh.triangles;
    let mut parent: Vec<u32> = (0..mesh.positions.len() as u32).collect();
    union_triangles(mesh, valid, &mut parent);
    // Each root vertex's shell, by vertex number.
    let mut shell_of: Vec<u32> = vec![u32::MAX; mesh.positions.len()];
    let mut out: Vec<Shell> = Vec::new();
    let mut moment: Vec<glam::DVec3> = Vec::new();
    for (ti, t) in tris.iter().enumerate() {
        if !valid[ti] {
            continue;
        }
        let root = find(&mut parent, t[0]);
        if shell_of[root as usize] == u32::MAX {
            shell_of[root as usize] = out.len() as u32;
            out.push(Shell {
                triangles: 0,
                volume: 0.0,
                centroid: [0.0; 3],
                bbox_min: [f32::INFINITY; 3],
                bbox_max: [f32::NEG_INFINITY; 3],
            });
            moment.push(glam::DVec3::ZERO);
        }
        let s = shell_of[root as usize] as usize;
        let [a, b, c] = t.map(|i| glam::Vec3::from(mesh.positions[i as usize]).as_dvec3());
        let v = a.dot(b.cross(c)) / 6.0;
        out[s].triangles += 1;
        out[s].volume += v;
        moment[s] += v * (a + b + c) / 4.0;
        for p in [a, b, c] {
            let p = p.as_vec3();
            out[s].bbox_min = glam::Vec3::from(out[s].bbox_min).min(p).to_array();
            out[s].bbox_max = glam::Vec3::from(out[s].bbox_max).max(p).to_array();
        }
    }
    for (sh, m) in out.iter_mut().zip(moment) {
        if sh.volume != 0.0 {
            sh.centroid = (m / sh.volume).to_array();
        }
    }
    out
}

/// The root of `x` in the union-find `parent` (with path halving).
pub(crate) fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

/// Checks a mesh. Linear time and memory in the triangle count.
pub fn check(mesh: &TriMesh) -> MeshReport {
    let tris = &mesh.triangles;
    let (valid, degenerate) = valid_triangles(mesh);
    // The edges and the fans around vertices beside the shells (each pass
    // is sequential inside).
    let ((edges, fans), shell_list) = rayon::join(
        || {
            let edges = pair_edges(tris, &valid, mesh.positions.len());
            let fans = vertex_fans(mesh.positions.len(), tris, &valid, &edges.twin);
            (edges, fans)
        },
        || shells_of(mesh, &valid),
    );
    let bodies: Vec<&Shell> = shell_list.iter().filter(|s| s.volume > 0.0).collect();
    let inside_a_body = |s: &Shell| {
        bodies.iter().any(|b| {
            (0..3).all(|k| b.bbox_min[k] <= s.bbox_min[k] && s.bbox_max[k] <= b.bbox_max[k])
        })
    };
    let negatives: Vec<&Shell> = shell_list.iter().filter(|s| s.volume <= 0.0).collect();
    let cavities = negatives
        .iter()
        .filter(|s| s.volume < 0.0 && inside_a_body(s))
        .count();
    let (bbox_min, bbox_max) = mesh.bounds();
    MeshReport {
        triangles: tris.len(),
        vertices: fans.referenced,
        boundary_edges: edges.boundary,
        non_manifold_edges: edges.non_manifold,
        non_manifold_vertices: fans.non_manifold,
        degenerate_triangles: degenerate,
        volume: shell_list.iter().map(|s| s.volume).sum(),
        area: mesh.area(),
        shells: shell_list.len(),
        bodies: bodies.len(),
        cavities,
        inverted_shells: negatives.len() - cavities,
        bbox_min,
        bbox_max,
    }
}

/// Whether every triangle is usable (as the check counts them): the mesh
/// can be walked without a bad index or a non-finite corner.
pub fn all_valid(mesh: &TriMesh) -> bool {
    use rayon::prelude::*;
    mesh.triangles.par_iter().all(|t| usable(mesh, t))
}

/// Whether triangle `t` is usable: indices in range, three distinct,
/// finite corners.
fn usable(mesh: &TriMesh, t: &[u32; 3]) -> bool {
    let n = mesh.positions.len();
    t.iter().all(|&v| (v as usize) < n)
        && t[0] != t[1]
        && t[1] != t[2]
        && t[0] != t[2]
        && t.iter()
            .all(|&v| mesh.positions[v as usize].iter().all(|c| c.is_finite()))
}

/// Which triangles are usable (indices in range, three distinct, finite
/// corners), and how many are not.
fn valid_triangles(mesh: &TriMesh) -> (Vec<bool>, usize) {
    let valid: Vec<bool> = mesh.triangles.iter().map(|t| usable(mesh, t)).collect();
    let degenerate = valid.iter().filter(|v| !**v).count();
    (valid, degenerate)
}

/// No twin: the corner's edge is a boundary or a non-manifold edge.
const NONE: u32 = u32::MAX;

/// How the valid triangles' edges pair up.
struct EdgePairs {
    /// For each corner (triangle*3 + slot), the corner of the opposite
    /// directed edge, or [`NONE`].
    twin: Vec<u32>,
    /// Edges with a single face.
    boundary: usize,
    /// Edges with more than two faces, or two in the same direction.
    non_manifold: usize,
}

/// Edge pairing by bucketing: each corner (triangle*3 + slot) names the
/// directed edge t[slot] -> t[slot+1], filed under its lower vertex (a
/// counting sort, 4 bytes a corner), and each vertex's few corners sorted
/// by the other end put an undirected edge's faces side by side. A good
/// edge has exactly two, in opposite directions, and they are each other's
/// twin.
fn pair_edges(tris: &[[u32; 3]], valid: &[bool], vertices: usize) -> EdgePairs {
    let ends = |c: u32| {
        let t = tris[c as usize / 3];
        let s = c as usize % 3;
        (t[s], t[(s + 1) % 3])
    };
    let corners = || {
        tris.iter()
            .enumerate()
            .filter(|(ti, _)| valid[*ti])
            .flat_map(|(ti, _)| (0..3).map(move |s| (ti * 3 + s) as u32))
    };
    // A valid triangle's corners are all below `vertices`.
    let top = vertices;
    let mut start = vec![0u32; top + 1];
    for c in corners() {
        let (a, b) = ends(c);
        start[a.min(b) as usize + 1] += 1;
    }
    for v in 0..top {
        start[v + 1] += start[v];
    }
    let mut filed = vec![0u32; start[top] as usize];
    let mut fill = start.clone();
    for c in corners() {
        let (a, b) = ends(c);
        let f = &mut fill[a.min(b) as usize];
        filed[*f as usize] = c;
        *f += 1;
    }
    drop(fill);
    let mut twin = vec![NONE; tris.len() * 3];
    let (mut boundary, mut non_manifold) = (0, 0);
    let other = |c: u32| {
        let (a, b) = ends(c);
        a.max(b)
    };
    for v in 0..top {
        let bucket = &mut filed[start[v] as usize..start[v + 1] as usize];
        // Stable: each edge's corners stay in increasing order.
        bucket.sort_by_key(|&c| other(c));
        let mut i = 0;
        while i < bucket.len() {
            let mut j = i + 1;
            while j < bucket.len() && other(bucket[j]) == other(bucket[i]) {
                j += 1;
            }
            match j - i {
                1 => boundary += 1,
                2 if ends(bucket[i]).0 != ends(bucket[i + 1]).0 => {
                    twin[bucket[i] as usize] = bucket[i + 1];
                    twin[bucket[i + 1] as usize] = bucket[i];
                }
                _ => non_manifold += 1,
            }
            i = j;
        }
    }
    EdgePairs {
        twin,
        boundary,
        non_manifold,
    }
}

/// What walking the fans around vertices found.
struct Fans {
    /// Vertices referenced by valid triangles.
    referenced: usize,
    /// Vertices whose faces form more than one fan.
    non_manifold: usize,
}

/// Vertex fans: from corner c at v in (v, x, y), the edge y -> v (corner
/// c+2) has as twin the corner of v in the next triangle around v.
fn vertex_fans(n: usize, tris: &[[u32; 3]], valid: &[bool], twin: &[u32]) -> Fans {
    let mut cycles = vec![0u32; n];
    let mut referenced = vec![false; n];
    let mut seen = vec![false; tris.len() * 3];
    for start in 0..tris.len() * 3 {
        let ti = start / 3;
        if !valid[ti] || seen[start] {
            continue;
        }
        let v = tris[ti][start % 3];
        referenced[v as usize] = true;
        cycles[v as usize] += 1;
        let mut c = start;
        loop {
            seen[c] = true;
            let prev_corner = (c / 3) * 3 + (c % 3 + 2) % 3;
            match twin[prev_corner] {
                next if next != NONE && !seen[next as usize] => c = next as usize,
                _ => break,
            }
        }
    }
    Fans {
        referenced: referenced.iter().filter(|&&r| r).count(),
        non_manifold: cycles.iter().filter(|&&c| c > 1).count(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit cube, outward, 12 triangles.
    pub(crate) fn cube(offset: [f32; 3]) -> TriMesh {
        let mut positions = Vec::new();
        for i in 0..8u32 {
            positions.push([
                (i & 1) as f32 + offset[0],
                ((i >> 1) & 1) as f32 + offset[1],
                ((i >> 2) & 1) as f32 + offset[2],
            ]);
        }
        let triangles = vec![
            [0, 2, 1],
            [1, 2, 3], // z = 0
            [4, 5, 6],
            [5, 7, 6], // z = 1
            [0, 1, 4],
            [1, 5, 4], // y = 0
            [2, 6, 3],
            [3, 6, 7], // y = 1
            [0, 4, 2],
            [2, 4, 6], // x = 0
            [1, 3, 5],
            [3, 7, 5], // x = 1
        ];
        TriMesh {
            positions,
            triangles,
        }
    }

    #[test]
    fn cube_is_printable_with_unit_volume() {
        let r = check(&cube([0.0; 3]));
        assert!(r.printable(), "{r:?}");
        assert!((r.volume - 1.0).abs() < 1e-9);
        assert!((r.area - 6.0).abs() < 1e-9);
        assert_eq!((r.shells, r.bodies), (1, 1));
    }

    #[test]
    fn faults_are_each_reported() {
        let mut open = cube([0.0; 3]);
        open.triangles.pop();
        let r = check(&open);
        assert!(!r.closed() && r.failure().unwrap().contains("boundary"));

        let mut flipped = cube([0.0; 3]);
        flipped.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        let r = check(&flipped);
        assert!(r.closed() && r.manifold() && !r.outward());

        let mut one_flipped = cube([0.0; 3]);
        one_flipped.triangles[0].swap(1, 2);
        assert!(!check(&one_flipped).manifold());

        // Two cubes sharing only vertex 7/0: a non-manifold vertex.
        let a = cube([0.0; 3]);
        let mut b = cube([1.0; 3]);
        let mut m = a.clone();
        let base = m.positions.len() as u32;
        b.triangles.iter_mut().for_each(|t| {
            t.iter_mut()
                .for_each(|v| *v = if *v == 0 { 7 } else { *v + base })
        });
        m.positions.extend(b.positions);
        m.triangles.extend(b.triangles);
        let r = check(&m);
        assert_eq!(r.non_manifold_vertices, 1, "{r:?}");
        assert!(!r.printable());
    }

    #[test]
    fn shells_bodies_and_cavities() {
        let mut m = cube([0.0; 3]);
        m.append(&cube([5.0, 0.0, 0.0]));
        let r = check(&m);
        assert_eq!((r.shells, r.bodies, r.cavities), (2, 2, 0));
        assert!(r.printable());
    }
}
