//! Triangles binned in a uniform grid, for the local searches the checks make
//! (pairs of triangles that may cross, rays that may hit). Each triangle is
//! listed in every cell its bounding box touches; cells are kept sorted by
//! key, so a query is a binary search per cell.

use glam::{DVec3, UVec3, Vec3};
use rayon::prelude::*;

use super::TriMesh;

/// The cell of a grid from `lo` in cells of `cell`, `dims` of them, that
/// holds `q` (clamped into the grid).
fn cell_index(lo: DVec3, cell: f64, dims: UVec3, q: DVec3) -> UVec3 {
    // Truncation is the floor of a non-negative number (and a NaN goes
    // to 0), without a libm call per axis.
    ((q - lo) / cell)
        .max(DVec3::ZERO)
        .as_uvec3()
        .min(dims - UVec3::ONE)
}

/// The triangles [`Bins::new`] counts and lists in one block, in parallel.
const BLOCK: usize = 4096;

/// The bounds of the boxes (a unit cube at the origin for none).
fn bounds(boxes: &[(Vec3, Vec3)]) -> (DVec3, DVec3) {
    if boxes.is_empty() {
        return (DVec3::ZERO, DVec3::ONE);
    }
    boxes.iter().fold(
        (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
        |(a, b), bx| (a.min(bx.0.as_dvec3()), b.max(bx.1.as_dvec3())),
    )
}

/// The mean triangle size. A triangle's size is its box's middle side: a
/// sliver's length would make cells that hold a whole thin rod.
fn mean_size(boxes: &[(Vec3, Vec3)]) -> f64 {
    boxes
        .iter()
        .map(|b| {
            let e = b.1.as_dvec3() - b.0.as_dvec3();
            e.x + e.y + e.z - e.max_element() - e.min_element()
        })
        .sum::<f64>()
        / boxes.len().max(1) as f64
}

/// The cell (`cell`, doubled until the listing fits `budget` entries or the
/// grid is one cell), the grid's cells a side from `lo` over `extent`, and
/// the entries each block of [`BLOCK`] triangles lists at that size.
fn fit_cells(
    boxes: &[(Vec3, Vec3)],
    lo: DVec3,
    extent: DVec3,
    mut cell: f64,
    budget: u64,
) -> (f64, UVec3, Vec<u64>) {
    loop {
        let dims = (extent / cell).floor().as_uvec3() + UVec3::ONE;
        let sizes: Vec<u64> = boxes
            .par_chunks(BLOCK)
            .map(|c| {
                c.iter()
                    .map(|b| {
                        let span = cell_index(lo, cell, dims, b.1.as_dvec3())
                            - cell_index(lo, cell, dims, b.0.as_dvec3())
                            + UVec3::ONE;
                        u64::from(span.x) * u64::from(span.y) * u64::from(span.z)
                    })
                    .sum()
            })
            .collect();
        if sizes.iter().sum::<u64>() <= budget || dims == UVec3::ONE {
            return (cell, dims, sizes);
        }
        cell *= 2.0;
    }
}

/// A uniform grid over a mesh's triangles.
pub struct Bins {
    lo: DVec3,
    cell: f64,
    dims: UVec3,
    /// (cell key, triangle), sorted. Keys fit 32 bits: the grid has at most
    /// 513 cells a side.
    pub entries: Vec<(u32, u32)>,
    /// Each occupied cell's run of `entries` (a hash lookup, not a binary
    /// search over all the entries, per cell visited), built on the
    /// first lookup: a caller that only walks `entries` never pays for it
    /// (and one that takes `entries` away must not look up cells after).
    runs: std::sync::OnceLock<CellRuns>,
    /// Each triangle's bounding box, in the positions' `f32` (exact: a
    /// box's corners are coordinates of its vertices), half the memory of
    /// `f64` ones.
    pub boxes: Vec<(Vec3, Vec3)>,
}

/// Runs of `entries` by cell key.
type CellRuns = std::collections::HashMap<u32, (u32, u32), BuildKeyHasher>;

/// A multiplicative hash for the cell keys (and other small integer keys):
/// deterministic, and one multiply per word where SipHash runs rounds of
/// mixing (`cargo bench --bench check` times the checks that look cells up).
#[derive(Default, Clone, Copy)]
pub struct KeyHasher(u64);

impl std::hash::Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u32(&mut self, v: u32) {
        self.write_u64(u64::from(v));
    }
    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        // Fibonacci hashing of the running state and the word, high bits
        // folded down (hashbrown takes its buckets from the low bits).
        let h = (self.0.rotate_left(5) ^ v).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 32);
    }
}

/// Builds [`KeyHasher`]s.
pub type BuildKeyHasher = std::hash::BuildHasherDefault<KeyHasher>;

impl Bins {
    /// Bins `mesh` in cells of at least `min_cell` and `per_size` times the
    /// mean triangle size (the middle side of its box) (and at least 1/512 of the mesh's extent), larger
    /// still if the listing would pass 16 entries per triangle: memory stays
    /// linear in the mesh.
    pub fn new(mesh: &TriMesh, min_cell: f64, per_size: f64) -> Self {
        let p = |i: u32| Vec3::from(mesh.positions[i as usize]);
        let boxes: Vec<(Vec3, Vec3)> = mesh
            .triangles
            .par_iter()
            .map(|t| {
                let [a, b, c] = t.map(p);
                (a.min(b).min(c), a.max(b).max(c))
            })
            .collect();
        let (lo, hi) = bounds(&boxes);
        let extent = (hi - lo).max(DVec3::splat(1e-9));
        // Bounded memory: a few huge triangles among many small ones (a base
        // plate under fine detail) would list each huge one in most cells, so
        // the cells grow until the listing fits a budget of entries.
        let budget = 16 * boxes.len() as u64 + (1 << 20);
        let cell = min_cell
            .max(per_size * mean_size(&boxes))
            .max(extent.max_element() / 512.0);
        let (cell, dims, sizes) = fit_cells(&boxes, lo, extent, cell, budget);
        let mut bins = Self {
            lo,
            cell,
            dims,
            entries: Vec::new(),
            runs: std::sync::OnceLock::new(),
            boxes,
        };
        bins.entries = bins.listed(&sizes);
        bins
    }

    /// Each triangle's cells, `sizes[k]` entries for block `k` of
    /// [`BLOCK`] triangles, sorted by cell key: written in blocks of
    /// triangles straight to their place in the list (no per-thread lists
    /// to join).
    fn listed(&self, sizes: &[u64]) -> Vec<(u32, u32)> {
        let mut entries = vec![(0u32, 0u32); sizes.iter().sum::<u64>() as usize];
        let mut parts = Vec::with_capacity(sizes.len());
        let mut rest = entries.as_mut_slice();
        for &n in sizes {
            let (part, tail) = rest.split_at_mut(n as usize);
            parts.push(part);
            rest = tail;
        }
        parts.into_par_iter().enumerate().for_each(|(k, part)| {
            let mut out = 0;
            for (i, bx) in self.boxes[k * BLOCK..].iter().take(BLOCK).enumerate() {
                let ti = (k * BLOCK + i) as u32;
                let (c0, c1) = (self.cell_of(bx.0.as_dvec3()), self.cell_of(bx.1.as_dvec3()));
                for z in c0.z..=c1.z {
                    for y in c0.y..=c1.y {
                        for x in c0.x..=c1.x {
                            part[out] = (self.key(UVec3::new(x, y, z)), ti);
                            out += 1;
                        }
                    }
                }
            }
        });
        let dims = self.dims;
        let cells = u64::from(dims.x) * u64::from(dims.y) * u64::from(dims.z);
        super::radix::sort_by_key(&mut entries, super::radix::bits_for(cells), |e| {
            u64::from(e.0)
        });
        entries
    }

    /// The runs of equal keys in `entries`.
    fn runs(&self) -> &CellRuns {
        self.runs.get_or_init(|| {
            let e = &self.entries;
            let mut runs = CellRuns::default();
            let mut start = 0usize;
            while start < e.len() {
                let k = e[start].0;
                let end = start + e[start..].iter().take_while(|x| x.0 == k).count();
                runs.insert(k, (start as u32, end as u32));
                start = end;
            }
            runs
        })
    }

    /// The triangles listed in the cell of key `k`.
    fn cell(&self, k: u32) -> &[(u32, u32)] {
        self.runs()
            .get(&k)
            .map_or(&[], |&(a, b)| &self.entries[a as usize..b as usize])
    }

    /// The cell holding `q` (clamped into the grid).
    pub fn cell_of(&self, q: DVec3) -> UVec3 {
        cell_index(self.lo, self.cell, self.dims, q)
    }

    /// The sort key of a cell.
    pub fn key(&self, c: UVec3) -> u32 {
        (c.z * self.dims.y + c.y) * self.dims.x + c.x
    }

    /// Calls `f` with every triangle listed in a cell that the box
    /// `lo..=hi` touches (a triangle may come more than once).
    pub fn for_each_near(&self, lo: DVec3, hi: DVec3, mut f: impl FnMut(u32)) {
        let (c0, c1) = (self.cell_of(lo), self.cell_of(hi));
        for z in c0.z..=c1.z {
            for y in c0.y..=c1.y {
                for x in c0.x..=c1.x {
                    for e in self.cell(self.key(UVec3::new(x, y, z))) {
                        f(e.1);
                    }
                }
            }
        }
    }
}

impl Bins {
    /// Calls `f` with the triangles listed in the cells the box `lo..=hi`
    /// touches, those of `q`'s own cell first, until `f` returns true.
    pub fn until_near(&self, q: DVec3, lo: DVec3, hi: DVec3, mut f: impl FnMut(u32) -> bool) {
        let own = self.cell_of(q);
        if self.cell(self.key(own)).iter().any(|e| f(e.1)) {
            return;
        }
        let (c0, c1) = (self.cell_of(lo), self.cell_of(hi));
        for z in c0.z..=c1.z {
            for y in c0.y..=c1.y {
                for x in c0.x..=c1.x {
                    let c = UVec3::new(x, y, z);
                    if c != own && self.cell(self.key(c)).iter().any(|e| f(e.1)) {
                        return;
                    }
                }
            }
        }
    }

    /// Walks the cells a ray from `o` along unit `dir` crosses, nearest
    /// first, out to `len`, calling `visit` with every triangle listed in
    /// each; `visit` returns the nearest hit so far, and the walk stops once
    /// the next cell starts beyond it (Amanatides and Woo's traversal). The
    /// cost follows the distance to the first hit, not the length.
    pub fn march(&self, o: DVec3, dir: DVec3, len: f64, mut visit: impl FnMut(u32) -> f64) {
        let dims = self.dims.as_ivec3();
        let mut c = self.cell_of(o).as_ivec3();
        let step = glam::IVec3::new(
            (dir.x > 0.0) as i32 - (dir.x < 0.0) as i32,
            (dir.y > 0.0) as i32 - (dir.y < 0.0) as i32,
            (dir.z > 0.0) as i32 - (dir.z < 0.0) as i32,
        );
        let corner = self.lo + c.as_dvec3() * self.cell;
        let mut t_next = DVec3::ZERO;
        let mut t_step = DVec3::ZERO;
        for k in 0..3 {
            (t_next[k], t_step[k]) = match step[k] {
                1 => ((corner[k] + self.cell - o[k]) / dir[k], self.cell / dir[k]),
                -1 => ((corner[k] - o[k]) / dir[k], -self.cell / dir[k]),
                _ => (f64::INFINITY, f64::INFINITY),
            };
        }
        let mut best = f64::INFINITY;
        loop {
            for e in self.cell(self.key(c.as_uvec3())) {
                best = best.min(visit(e.1));
            }
            let exit = t_next.min_element();
            if best <= exit || exit > len {
                return;
            }
            let a = if t_next.x == exit {
                0
            } else if t_next.y == exit {
                1
            } else {
                2
            };
            c[a] += step[a];
            if c[a] < 0 || c[a] >= dims[a] {
                return;
            }
            t_next[a] += t_step[a];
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
            bins.for_each_near(b.0.as_dvec3(), b.1.as_dvec3(), |o| seen |= o as usize == t);
            assert!(seen, "triangle {t} lost");
        }
    }
}
