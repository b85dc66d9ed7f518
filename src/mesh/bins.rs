//! Triangles binned in a uniform grid, for the local searches the checks make
//! (pairs of triangles that may cross, rays that may hit). Each triangle is
//! listed in every cell its bounding box touches; cells are kept sorted by
//! key, so a query is a binary search per cell.

use glam::{DVec3, UVec3};
use rayon::prelude::*;

use super::TriMesh;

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
    /// Bins `mesh` in cells of at least `min_cell` (and at least 1/512 of the
    /// mesh's extent, so the grid stays bounded).
    pub fn new(mesh: &TriMesh, min_cell: f64) -> Self {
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
        let cell = min_cell.max(extent.max_element() / 512.0);
        let dims = (extent / cell).floor().as_uvec3() + UVec3::ONE;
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

    /// The mean bounding-box size of the mesh's triangles (0 for no triangles).
    pub fn mean_triangle_size(mesh: &TriMesh) -> f64 {
        if mesh.triangles.is_empty() {
            return 0.0;
        }
        let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
        mesh.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(p);
                (a.max(b).max(c) - a.min(b).min(c)).max_element()
            })
            .sum::<f64>()
            / mesh.triangles.len() as f64
    }

    /// The cell holding `q` (clamped into the grid).
    pub fn cell_of(&self, q: DVec3) -> UVec3 {
        ((q - self.lo) / self.cell)
            .max(DVec3::ZERO)
            .floor()
            .as_uvec3()
            .min(self.dims - UVec3::ONE)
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
