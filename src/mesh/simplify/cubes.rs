//! The cubes a mesh is reduced in (its triangles by the cube their first
//! vertex is in), and for the second pass the full mesh's triangles around
//! a block of the first's result.

use glam::DVec3;
use rayon::prelude::*;

use super::block::local_mesh;
use crate::mesh::TriMesh;
use crate::mesh::bins::Bins;

/// A mesh's triangles by the cube of a grid their first vertex is in.
pub(super) struct Cubes<'a> {
    /// The mesh cut.
    pub(super) mesh: &'a TriMesh,
    /// The cubes' edge (mm).
    edge: f64,
    /// The grid's offset (mm): a point `x` is in cube `floor((x + shift) /
    /// edge)`.
    shift: f64,
    /// Each cube's key ([`Cubes::key`]), ascending.
    keys: Vec<u64>,
    /// Each cube's triangles, in the order of `keys`.
    pub(super) blocks: Vec<Vec<u32>>,
    /// The mesh's longest edge (mm): a triangle lies within it of its first
    /// vertex.
    longest: f64,
}

impl<'a> Cubes<'a> {
    /// The triangles of `mesh` by cube of edge `edge` on a grid offset by
    /// `shift`, cubes in order of their coordinates.
    pub(super) fn of(mesh: &'a TriMesh, edge: f64, shift: f64) -> Self {
        let mut cubes = Self {
            mesh,
            edge,
            shift,
            keys: Vec::new(),
            blocks: Vec::new(),
            longest: 0.0,
        };
        let mut keyed: Vec<(u64, u32)> = mesh
            .triangles
            .par_iter()
            .enumerate()
            .map(|(i, t)| (cubes.key(cubes.cube(at(mesh, t[0]))), i as u32))
            .collect();
        keyed.par_sort_unstable();
        for run in keyed.chunk_by(|a, b| a.0 == b.0) {
            cubes.keys.push(run[0].0);
            cubes.blocks.push(run.iter().map(|e| e.1).collect());
        }
        cubes.longest = mesh
            .triangles
            .par_iter()
            .map(|t| {
                let v = t.map(|i| at(mesh, i));
                (0..3)
                    .map(|k| v[k].distance(v[(k + 1) % 3]))
                    .fold(0.0, f64::max)
            })
            .reduce(|| 0.0, f64::max);
        cubes
    }

    /// The cube holding `q`.
    fn cube(&self, q: DVec3) -> [i64; 3] {
        q.to_array()
            .map(|x| ((x + self.shift) / self.edge).floor() as i64)
    }

    /// The distance (mm) from `q` to the nearest face of the grid's cubes.
    pub(super) fn to_face(&self, q: [f32; 3]) -> f64 {
        q.iter()
            .map(|&x| {
                let m = (f64::from(x) + self.shift).rem_euclid(self.edge);
                m.min(self.edge - m)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// A cube's key: its coordinates, 21 bits each, z most significant.
    fn key(&self, c: [i64; 3]) -> u64 {
        let c = c.map(|x| (x + (1 << 20)) as u64 & ((1 << 21) - 1));
        (c[2] << 42) | (c[1] << 21) | c[0]
    }

    /// The triangles of the mesh that come within `margin` of the box of
    /// `local`'s vertices (and some farther), as a mesh of their own,
    /// binned.
    pub(super) fn around(&self, local: &TriMesh, margin: f64) -> Reference {
        let (lo, hi) =
            local
                .positions
                .iter()
                .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), q| {
                    let q = DVec3::from(q.map(f64::from));
                    (lo.min(q), hi.max(q))
                });
        let grow = DVec3::splat(margin + self.longest);
        let (lo, hi) = (lo - grow, hi + grow);
        let (a, b) = (self.cube(lo), self.cube(hi));
        let mut tris = Vec::new();
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                for x in a[0]..=b[0] {
                    let Ok(k) = self.keys.binary_search(&self.key([x, y, z])) else {
                        continue;
                    };
                    tris.extend(self.blocks[k].iter().copied().filter(|&t| {
                        let q = at(self.mesh, self.mesh.triangles[t as usize][0]);
                        q.cmpge(lo).all() && q.cmple(hi).all()
                    }));
                }
            }
        }
        let (mesh, _) = local_mesh(self.mesh, &tris);
        let bins = Bins::new(&mesh, 0.0, 1.0);
        Reference { mesh, bins }
    }
}

/// Vertex `i` of `mesh`, in `f64`.
fn at(mesh: &TriMesh, i: u32) -> DVec3 {
    DVec3::from(mesh.positions[i as usize].map(f64::from))
}

/// The full mesh's triangles around a block, and their bins.
pub(super) struct Reference {
    /// The triangles, over their own vertices.
    pub(super) mesh: TriMesh,
    /// Their bins.
    pub(super) bins: Bins,
}

/// What a block's result is measured against.
pub(super) enum Pass<'a> {
    /// The first pass, over the full mesh: the block's own full triangles.
    First,
    /// The second, over the first's result: the full mesh's triangles
    /// around the block, found by the first pass's cubes.
    Seams(&'a Cubes<'a>),
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wavy sheet of `n` × `n` squares of side `h`, two triangles each.
    fn sheet(n: u32, h: f32) -> TriMesh {
        let mut positions = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let (x, y) = (i as f32 * h, j as f32 * h);
                positions.push([x, y, (0.3 * x).sin() + (0.2 * y).cos()]);
            }
        }
        let at = |i: u32, j: u32| j * (n + 1) + i;
        let mut triangles = Vec::new();
        for j in 0..n {
            for i in 0..n {
                triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        TriMesh {
            positions,
            triangles,
        }
    }

    /// Brute force beside the cubes: every triangle with a point within
    /// `margin` of the box of a shifted block of the mesh is in `around`.
    #[test]
    fn around_holds_every_triangle_near_the_block() {
        let mesh = sheet(60, 0.5);
        let cubes = Cubes::of(&mesh, 4.0, 0.0);
        let shifted = Cubes::of(&mesh, 4.0, 2.0);
        let margin = 0.3;
        let key = |p: [[f32; 3]; 3]| p.map(|q| q.map(f32::to_bits));
        for block in &shifted.blocks {
            let (local, _) = local_mesh(&mesh, block);
            let near = cubes.around(&local, margin);
            let mut found: Vec<_> = near
                .mesh
                .triangles
                .iter()
                .map(|t| key(t.map(|i| near.mesh.positions[i as usize])))
                .collect();
            found.sort_unstable();
            let (lo, hi) = local.positions.iter().fold(
                (DVec3::INFINITY, DVec3::NEG_INFINITY),
                |(lo, hi), q| {
                    let q = DVec3::from(q.map(f64::from));
                    (lo.min(q), hi.max(q))
                },
            );
            let (lo, hi) = (lo - DVec3::splat(margin), hi + DVec3::splat(margin));
            for t in &mesh.triangles {
                let p = t.map(|i| mesh.positions[i as usize]);
                let touches = p.iter().any(|q| {
                    let q = DVec3::from(q.map(f64::from));
                    q.cmpge(lo).all() && q.cmple(hi).all()
                });
                if touches {
                    assert!(found.binary_search(&key(p)).is_ok(), "{p:?} missed");
                }
            }
        }
    }
}
