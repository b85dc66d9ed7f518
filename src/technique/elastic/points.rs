//! Nearest-particle queries of the sub-stepped twin (`substep.rs`): which
//! places a moving particle is near, and the nearest particle within a
//! radius; the query is also the twin of the one-pass stretch's splat
//! (`nearest.rs`). Test builds only.

use glam::Vec3;
use rayon::prelude::*;

/// The cells (of side `radius`) within a cell of a moving particle: a point
/// outside them has no moving particle within `radius`, so whatever its
/// nearest particle is, that particle is at rest.
pub(super) struct NearMotion {
    origin: Vec3,
    cell: f32,
    dims: [usize; 3],
    marked: Vec<bool>,
}

impl NearMotion {
    pub(super) fn new(points: &[Vec3], moving: impl Fn(usize) -> bool + Sync, radius: f32) -> Self {
        let (lo, hi) = (0..points.len()).filter(|&i| moving(i)).fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(a, b), i| (a.min(points[i]), b.max(points[i])),
        );
        if lo.x > hi.x {
            return Self {
                origin: Vec3::ZERO,
                cell: 1.0,
                dims: [0; 3],
                marked: Vec::new(),
            };
        }
        let cell = radius.max((hi - lo).max_element() / 256.0);
        let origin = lo - Vec3::splat(cell);
        let dims = [0, 1, 2].map(|k| ((hi[k] - origin[k]) / cell).floor() as usize + 2);
        let mut marked = vec![false; dims[0] * dims[1] * dims[2]];
        for i in (0..points.len()).filter(|&i| moving(i)) {
            let c = [0, 1, 2].map(|k| ((points[i][k] - origin[k]) / cell).floor() as usize);
            for z in c[2] - 1..=c[2] + 1 {
                for y in c[1] - 1..=c[1] + 1 {
                    for x in c[0] - 1..=c[0] + 1 {
                        marked[(z * dims[1] + y) * dims[0] + x] = true;
                    }
                }
            }
        }
        Self {
            origin,
            cell,
            dims,
            marked,
        }
    }

    pub(super) fn near(&self, q: Vec3) -> bool {
        let c = [0, 1, 2].map(|k| ((q[k] - self.origin[k]) / self.cell).floor());
        if (0..3).any(|k| c[k] < 0.0 || c[k] >= self.dims[k] as f32) {
            return false;
        }
        let [x, y, z] = c.map(|v| v as usize);
        self.marked[(z * self.dims[1] + y) * self.dims[0] + x]
    }
}

/// A uniform grid of points for nearest-point queries. The points are kept
/// in cell order, so a query reads each cell's points in one run of memory.
pub(super) struct PointGrid {
    origin: Vec3,
    cell: f32,
    dims: [usize; 3],
    starts: Vec<u32>,
    /// The points' indices, in cell order.
    order: Vec<u32>,
    /// The points, in cell order.
    sorted: Vec<Vec3>,
}

impl PointGrid {
    pub(super) fn new(points: &[Vec3], cell: f32) -> Self {
        let (lo, hi) = points.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(a, b), &p| (a.min(p), b.max(p)),
        );
        let extent = (hi - lo).max(Vec3::splat(1e-6));
        let cell = cell.max(extent.max_element() / 160.0);
        let dims = [0, 1, 2].map(|k| (extent[k] / cell).floor() as usize + 1);
        let mut g = Self {
            origin: lo,
            cell,
            dims,
            starts: vec![0; dims[0] * dims[1] * dims[2] + 1],
            order: vec![0; points.len()],
            sorted: Vec::new(),
        };
        let ids: Vec<usize> = points.par_iter().map(|&p| g.index(g.cell_of(p))).collect();
        for &c in &ids {
            g.starts[c + 1] += 1;
        }
        for c in 1..g.starts.len() {
            g.starts[c] += g.starts[c - 1];
        }
        // Each cell's start is its cursor while filling, which leaves it at
        // the next cell's start; shifted back by one cell afterwards.
        for (i, &c) in ids.iter().enumerate() {
            g.order[g.starts[c] as usize] = i as u32;
            g.starts[c] += 1;
        }
        let last = g.starts.len() - 1;
        g.starts.copy_within(..last, 1);
        g.starts[0] = 0;
        g.sorted = g.order.iter().map(|&i| points[i as usize]).collect();
        g
    }

    fn cell_of(&self, p: Vec3) -> [usize; 3] {
        [0, 1, 2].map(|k| {
            (((p[k] - self.origin[k]) / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1)
        })
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Nearest point within `radius` of `q`: cells are visited in rings of
    /// growing Chebyshev distance, stopping once no closer point can be
    /// further out (any cell of ring `k > 0` is at least `(k - 1) * cell`
    /// and `q`'s distance to the nearest face of its own cell away; the
    /// bound is shrunk by a hundred-thousandth against rounding).
    pub(super) fn nearest(&self, q: Vec3, radius: f32) -> Option<u32> {
        let rings = (radius / self.cell).ceil() as isize + 1;
        let g = (q - self.origin) / self.cell;
        let c = [0, 1, 2].map(|k| g[k].floor() as isize);
        let f = g - g.floor();
        let face = f.min(Vec3::ONE - f).min_element().max(0.0) * self.cell;
        let mut best = (radius * radius, None);
        for ring in 0..=rings {
            if ring > 0 {
                let reach = ((ring - 1) as f32 * self.cell + face) * (1.0 - 1e-5);
                if reach * reach >= best.0 {
                    break;
                }
            }
            self.visit_ring(c, ring, |k| {
                let d = self.sorted[k].distance_squared(q);
                if d < best.0 {
                    best = (d, Some(k));
                }
            });
        }
        best.1.map(|k| self.order[k])
    }

    /// Calls `f` on the place in cell order of every point of the cells at
    /// Chebyshev distance `ring` from cell `c`, in a fixed order.
    fn visit_ring(&self, c: [isize; 3], ring: isize, mut f: impl FnMut(usize)) {
        let inside = |v: isize, k: usize| v >= 0 && (v as usize) < self.dims[k];
        for z in c[2] - ring..=c[2] + ring {
            if !inside(z, 2) {
                continue;
            }
            for y in c[1] - ring..=c[1] + ring {
                if !inside(y, 1) {
                    continue;
                }
                let on_shell = (z - c[2]).abs() == ring || (y - c[1]).abs() == ring;
                let step = if on_shell {
                    1
                } else {
                    (2 * ring).max(1) as usize
                };
                for x in (c[0] - ring..=c[0] + ring).step_by(step) {
                    if !inside(x, 0) {
                        continue;
                    }
                    let ci = self.index([x as usize, y as usize, z as usize]);
                    for k in self.starts[ci] as usize..self.starts[ci + 1] as usize {
                        f(k);
                    }
                }
            }
        }
    }
}
