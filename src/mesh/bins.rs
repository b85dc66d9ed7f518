//! Triangles binned in a uniform grid, for the local searches the checks make
//! (pairs of triangles that may cross, rays that may hit). Each triangle is
//! listed in every cell its bounding box touches; cells are kept sorted by
//! key, so a query is a binary search per cell.

use glam::{DVec3, UVec3};
use rayon::prelude::*;

use super::TriMesh;

/// The cell of a grid from `lo` in cells of `cell`, `dims` of them, that
/// holds `q` (clamped into the grid).
fn cell_index(lo: DVec3, cell: f64, dims: UVec3, q: DVec3) -> UVec3 {
    ((q - lo) / cell)
        .max(DVec3::ZERO)
        .floor()
        .as_uvec3()
        .min(dims - UVec3::ONE)
}

/// A uniform grid over a mesh's triangles.
pub struct Bins {
    lo: DVec3,
    cell: f64,
    dims: UVec3,
    /// (cell key, triangle), sorted.
    pub entries: Vec<(u64, u32)>,
    /// Each triangle's bounding box.
    pub boxes: Vec<(DVec3, DVec3)>,
}

impl Bins {
    /// Bins `mesh` in cells of at least `min_cell` and `per_size` times the
    /// mean triangle size (and at least 1/512 of the mesh's extent), larger
    /// still if the listing would pass 16 entries per triangle: memory stays
    /// linear in the mesh.
    pub fn new(mesh: &TriMesh, min_cell: f64, per_size: f64) -> Self {
        let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
        let boxes: Vec<(DVec3, DVec3)> = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(p);
                (a.min(b).min(c), a.max(b).max(c))
            })
            .collect();
        let (lo, hi) = boxes.iter().fold(
            (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
            |(a, b), bx| (a.min(bx.0), b.max(bx.1)),
        );
        let (lo, hi) = if boxes.is_empty() {
            (DVec3::ZERO, DVec3::ONE)
        } else {
            (lo, hi)
        };
        let extent = (hi - lo).max(DVec3::splat(1e-9));
        let mean_size = boxes.iter().map(|b| (b.1 - b.0).max_element()).sum::<f64>()
            / boxes.len().max(1) as f64;
        // Bounded memory: a few huge triangles among many small ones (a base
        // plate under fine detail) would list each huge one in most cells, so
        // the cells grow until the listing fits a budget of entries.
        let budget = 16 * boxes.len() as u64 + (1 << 20);
        let mut cell = min_cell
            .max(per_size * mean_size)
            .max(extent.max_element() / 512.0);
        let dims = loop {
            let dims = (extent / cell).floor().as_uvec3() + UVec3::ONE;
            let listed: u64 = boxes
                .iter()
                .map(|b| {
                    let span = cell_index(lo, cell, dims, b.1) - cell_index(lo, cell, dims, b.0)
                        + UVec3::ONE;
                    u64::from(span.x) * u64::from(span.y) * u64::from(span.z)
                })
                .sum();
            if listed <= budget || dims == UVec3::ONE {
                break dims;
            }
            cell *= 2.0;
        };
        let mut bins = Self {
            lo,
            cell,
            dims,
            entries: Vec::new(),
            boxes,
        };
        let mut entries: Vec<(u64, u32)> = Vec::with_capacity(bins.boxes.len() * 2);
        for (ti, b) in bins.boxes.iter().enumerate() {
            let (c0, c1) = (bins.cell_of(b.0), bins.cell_of(b.1));
            for z in c0.z..=c1.z {
                for y in c0.y..=c1.y {
                    for x in c0.x..=c1.x {
                        entries.push((bins.key(UVec3::new(x, y, z)), ti as u32));
                    }
                }
            }
        }
        entries.par_sort_unstable();
        bins.entries = entries;
        bins
    }

    /// The cell holding `q` (clamped into the grid).
    pub fn cell_of(&self, q: DVec3) -> UVec3 {
        cell_index(self.lo, self.cell, self.dims, q)
    }

    /// The sort key of a cell.
    pub fn key(&self, c: UVec3) -> u64 {
        (u64::from(c.z) * u64::from(self.dims.y) + u64::from(c.y)) * u64::from(self.dims.x)
            + u64::from(c.x)
    }

    /// Calls `f` with every triangle listed in a cell that the box
    /// `lo..=hi` touches (a triangle may come more than once).
    pub fn for_each_near(&self, lo: DVec3, hi: DVec3, mut f: impl FnMut(u32)) {
        let (c0, c1) = (self.cell_of(lo), self.cell_of(hi));
        for z in c0.z..=c1.z {
            for y in c0.y..=c1.y {
                for x in c0.x..=c1.x {
                    let k = self.key(UVec3::new(x, y, z));
                    let start = self.entries.partition_point(|e| e.0 < k);
                    for e in self.entries[start..].iter().take_while(|e| e.0 == k) {
                        f(e.1);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_huge_triangle_among_small_ones_stays_bounded() {
        // 20 000 small triangles along a diagonal, plus a few spanning all of it.
        let mut mesh = TriMesh::default();
        for k in 0..20_000u32 {
            let o = k as f32 * 0.01;
            let v = mesh.positions.len() as u32;
            mesh.positions
                .extend([[o, o, o], [o + 0.01, o, o], [o, o + 0.01, o]]);
            mesh.triangles.push([v, v + 1, v + 2]);
        }
        for _ in 0..4 {
            let v = mesh.positions.len() as u32;
            mesh.positions
                .extend([[0.0, 0.0, 200.0], [200.0, 0.0, 0.0], [0.0, 200.0, 0.0]]);
            mesh.triangles.push([v, v + 1, v + 2]);
        }
        let bins = Bins::new(&mesh, 0.01, 1.0);
        assert!(
            bins.entries.len() as u64 <= 16 * 20_004 + (1 << 20),
            "{} entries",
            bins.entries.len()
        );
        // Every triangle is still found near its own box.
        for (t, b) in bins.boxes.iter().enumerate() {
            let mut seen = false;
            bins.for_each_near(b.0, b.1, |o| seen |= o as usize == t);
            assert!(seen, "triangle {t} lost");
        }
    }
}
