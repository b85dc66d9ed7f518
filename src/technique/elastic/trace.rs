//! The one-pass stretch: every voxel the motion can reach is traced back
//! through the lag's sub-steps, the start level set is sampled once where
//! each trace ends, and the result is renormalised into a narrow band once.
//!
//! The lag is split into sub-steps of at most `STEP` voxels, as the
//! sub-stepped twin splits it (`substep.rs`). At each sub-step the
//! velocity is a lattice of nodes (every two voxels; a coarser power of
//! two when the motion's box would need more than [`MAX_NODES`] of them):
//! each node takes the step of its nearest particle within the band's
//! width and a voxel, zero when that particle is at rest or there is none,
//! and a point takes the trilinear blend of its cell's eight nodes. A
//! voxel's trace goes back from the last sub-step to the first, each step
//! moved by the velocity where the trace is (the particles at the step's
//! end, so a trace that starts on a lagged particle ends on its start).
//!
//! Guarantees: the stretched level set is the start one composed with a
//! continuous back-trace, so it is a valid solid whatever the motion (parts
//! that run into each other merge, nothing turns inside out), then made a
//! signed distance again near its surface ([`PASSES`] passes of
//! `LevelSet::renormalise`). Voxels no moving particle
//! comes near keep their values exactly. The voxels traced, the cells of
//! the lattice within the particles' reach at any sub-step (the band
//! dilated along the lag paths), are counted before any is allocated and,
//! with the band, held to `max_voxels`. Deterministic: each trace is
//! independent, and the lattice is filled in a fixed order.
//!
//! Limits: the cost is the traced voxels times the sub-steps, each a
//! trilinear lookup, plus one nearest-particle lookup a node a sub-step; a
//! lattice coarser than two voxels (motion boxes past about 400 voxels a
//! side) blurs the velocity over its cell.

use std::collections::HashMap;
use std::collections::hash_map::Entry;

use glam::Vec3;
use rayon::prelude::*;

use super::points::{NearMotion, PointGrid};
use super::{Cut, Particles, Trajectories};
use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::vdb::LevelSet;

/// Renormalisation passes after the one pass.
const PASSES: i32 = 3;

/// The most nodes of the velocity lattice (dense over the motion's box).
const MAX_NODES: f64 = (1u64 << 23) as f64;

/// Cells of `cell` voxels (a power of two, so a leaf holds whole cells or a
/// cell whole leaves) over a box, a node at each cell's low corner.
struct Lattice {
    cell: i32,
    lo: [i32; 3],
    dims: [usize; 3],
    /// Cells around a moving particle's that its velocity can reach.
    reach: usize,
}

impl Lattice {
    /// Over `lo..=hi` (voxel units), with room for `radius` voxels of reach
    /// around any point in it.
    fn new(lo: Vec3, hi: Vec3, radius: f32) -> Self {
        let mut cell = 2i32;
        loop {
            let c = cell as f32;
            let reach = (radius / c).ceil() as i32 + 1;
            let a = [0, 1, 2].map(|k| (lo[k] / c).floor() as i32 - reach - 1);
            let b = [0, 1, 2].map(|k| (hi[k] / c).floor() as i32 + reach + 2);
            let dims = [0, 1, 2].map(|k| (b[k] - a[k] + 1) as usize);
            let nodes: f64 = dims.iter().map(|&d| d as f64).product();
            if nodes <= MAX_NODES || cell >= 1 << 24 {
                return Self {
                    cell,
                    lo: a,
                    dims,
                    reach: reach as usize,
                };
            }
            cell *= 2;
        }
    }

    fn len(&self) -> usize {
        self.dims.iter().product()
    }

    /// The cell holding `u` (voxel units), if inside.
    fn cell_of(&self, u: Vec3) -> Option<usize> {
        let c = [0, 1, 2].map(|k| (u[k] / self.cell as f32).floor() as i64 - i64::from(self.lo[k]));
        if (0..3).any(|k| c[k] < 0 || c[k] as usize >= self.dims[k]) {
            return None;
        }
        Some((c[2] as usize * self.dims[1] + c[1] as usize) * self.dims[0] + c[0] as usize)
    }

    /// The voxel index of cell `n`'s low corner (its node).
    fn corner(&self, n: usize) -> [i32; 3] {
        let c = [
            n % self.dims[0],
            (n / self.dims[0]) % self.dims[1],
            n / (self.dims[0] * self.dims[1]),
        ];
        [0, 1, 2].map(|k| (c[k] as i32 + self.lo[k]) * self.cell)
    }

    /// The voxels of cell `n`, x outermost.
    fn voxels_of(&self, n: usize) -> impl Iterator<Item = [i32; 3]> {
        let (o, c) = (self.corner(n), self.cell);
        (0..c).flat_map(move |x| {
            (0..c).flat_map(move |y| (0..c).map(move |z| [o[0] + x, o[1] + y, o[2] + z]))
        })
    }

    /// The trilinear blend of the nodes' `values` at `u` (voxel units):
    /// zero outside the lattice.
    fn sample(&self, values: &[Vec3], u: Vec3) -> Vec3 {
        let g = u / self.cell as f32
            - Vec3::new(self.lo[0] as f32, self.lo[1] as f32, self.lo[2] as f32);
        let i = g.floor();
        if (0..3).any(|k| i[k] < 0.0 || i[k] + 1.0 >= self.dims[k] as f32) {
            return Vec3::ZERO;
        }
        let f = g - i;
        let [x, y, z] = [i.x as usize, i.y as usize, i.z as usize];
        let at = |dx: usize, dy: usize, dz: usize| {
            values[((z + dz) * self.dims[1] + y + dy) * self.dims[0] + x + dx]
        };
        let lerp = |a: Vec3, b: Vec3, t: f32| a + (b - a) * t;
        let yz = |dy, dz| lerp(at(0, dy, dz), at(1, dy, dz), f.x);
        let z0 = lerp(yz(0, 0), yz(1, 0), f.y);
        let z1 = lerp(yz(0, 1), yz(1, 1), f.y);
        lerp(z0, z1, f.z)
    }
}

/// Every particle's position at `tau` of its lag (print mm).
fn positions(particles: &Particles, traj: &Trajectories, tau: f32) -> Vec<Vec3> {
    (0..particles.lag.len())
        .into_par_iter()
        .map(|i| particles.position(traj, i, tau))
        .collect()
}

/// Sets every cell within `k` cells (each axis) of a set cell.
fn dilate(bits: &mut [u8], dims: [usize; 3], k: usize) {
    let strides = [1, dims[0], dims[0] * dims[1]];
    for axis in 0..3 {
        let (n, s) = (dims[axis], strides[axis]);
        let src = bits.to_vec();
        for start in (0..bits.len()).filter(|&i| (i / s) % n == 0) {
            let mut last = usize::MAX; // steps since the last set cell
            for j in 0..n {
                last = if src[start + j * s] != 0 {
                    0
                } else {
                    last.saturating_add(1)
                };
                if last <= k {
                    bits[start + j * s] = 1;
                }
            }
            last = usize::MAX;
            for j in (0..n).rev() {
                last = if src[start + j * s] != 0 {
                    0
                } else {
                    last.saturating_add(1)
                };
                if last <= k {
                    bits[start + j * s] = 1;
                }
            }
        }
    }
}

/// The cells (in order) a moving particle's velocity can reach at some
/// sub-step: those within the lattice's reach of a cell holding a moving
/// particle at the end of a sub-step.
fn region(
    lat: &Lattice,
    particles: &Particles,
    traj: &Trajectories,
    steps: usize,
    voxel: f32,
) -> Vec<usize> {
    let mut bits = vec![0u8; lat.len()];
    let moving: Vec<usize> = (0..particles.lag.len())
        .filter(|&i| particles.lag[i] > 0.0)
        .collect();
    for m in 1..=steps {
        let tau = m as f32 / steps as f32;
        let cells: Vec<Option<usize>> = moving
            .par_iter()
            .map(|&i| lat.cell_of(particles.position(traj, i, tau) / voxel))
            .collect();
        for c in cells.into_iter().flatten() {
            bits[c] = 1;
        }
    }
    dilate(&mut bits, lat.dims, lat.reach);
    (0..bits.len()).filter(|&n| bits[n] != 0).collect()
}

/// Stretches `ls` (print mm) by the particles' lags along their
/// trajectories, in one pass (see the module's doc). Returns the sub-steps
/// traced (each a part of `progress`) and the largest lag displacement (mm).
///
/// # Errors
/// More voxels to trace, with the band, than `max_voxels`; cancellation;
/// an OpenVDB failure.
pub(super) fn stretch(
    ls: &mut LevelSet,
    particles: &Particles,
    traj: &Trajectories,
    max_voxels: u64,
    progress: &Progress,
) -> Result<(usize, f32)> {
    let voxel = ls.voxel_size() as f32;
    let Cut { max_lag, steps } = Cut::of(ls, particles, traj);
    let Some((steps, radius)) = steps else {
        return Ok((0, max_lag));
    };
    let (lo, hi) = traj.samples.iter().flatten().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(a, b), &p| (a.min(p), b.max(p)),
    );
    let lat = Lattice::new(lo / voxel, hi / voxel, radius / voxel);
    let cells = region(&lat, particles, traj, steps, voxel);
    let traced = cells.len() as u64 * u64::from(lat.cell.unsigned_abs()).pow(3);
    let estimated = traced.saturating_add(ls.active_voxel_count());
    if estimated > max_voxels {
        return Err(Error::TooManyVoxels {
            estimated,
            limit: max_voxels,
        });
    }
    let ends = trace_back(
        &lat,
        &cells,
        particles,
        traj,
        (steps, voxel, radius),
        progress,
    )?;
    progress.checkpoint()?;
    progress.part(steps, steps + 1);
    *ls = assemble(ls, &lat, &cells, &ends)?;
    Ok((steps, max_lag))
}

/// Where each voxel of `cells` (in order, x outermost within a cell) came
/// from at the start of the lag (print mm): traced back from the last
/// sub-step to the first, each a part of `progress`.
fn trace_back(
    lat: &Lattice,
    cells: &[usize],
    particles: &Particles,
    traj: &Trajectories,
    (steps, voxel, radius): (usize, f32, f32),
    progress: &Progress,
) -> Result<Vec<[f32; 3]>> {
    let mut ends: Vec<[f32; 3]> = cells
        .par_iter()
        .flat_map_iter(|&n| lat.voxels_of(n))
        .map(|v| {
            [
                v[0] as f32 * voxel,
                v[1] as f32 * voxel,
                v[2] as f32 * voxel,
            ]
        })
        .collect();
    let mut velocity = vec![Vec3::ZERO; lat.len()];
    let mut later = positions(particles, traj, 1.0);
    for (k, m) in (0..steps).rev().enumerate() {
        progress.checkpoint()?;
        progress.part(k, steps + 1);
        let earlier = positions(particles, traj, m as f32 / steps as f32);
        let step: Vec<Vec3> = later
            .par_iter()
            .zip(&earlier)
            .map(|(a, b)| *a - *b)
            .collect();
        let grid = PointGrid::new(&later, 2.0 * voxel);
        let near_motion = NearMotion::new(&later, |i| step[i] != Vec3::ZERO, radius);
        let nodes: Vec<Vec3> = cells
            .par_iter()
            .map(|&n| {
                let q = Vec3::from(lat.corner(n).map(|c| c as f32)) * voxel;
                if !near_motion.near(q) {
                    return Vec3::ZERO;
                }
                grid.nearest(q, radius)
                    .map_or(Vec3::ZERO, |i| step[i as usize])
            })
            .collect();
        for (&n, v) in cells.iter().zip(nodes) {
            velocity[n] = v;
        }
        ends.par_iter_mut().for_each(|e| {
            let p = Vec3::from(*e);
            *e = (p - lat.sample(&velocity, p / voxel)).to_array();
        });
        later = earlier;
    }
    Ok(ends)
}

/// The stretched level set: `ls`'s leaves, the traced voxels' values (the
/// start level set where their traces end) written over them, the cells'
/// leaves `ls` has none of filled by the side they are on; every voxel of
/// those leaves active, then renormalised into a narrow band of `ls`'s
/// width.
fn assemble(ls: &LevelSet, lat: &Lattice, cells: &[usize], ends: &[[f32; 3]]) -> Result<LevelSet> {
    let values = ls.sample(ends)?;
    let mut out = ls.leaves()?;
    let mut index: HashMap<[i32; 3], usize> = out
        .origins
        .iter()
        .enumerate()
        .map(|(k, &o)| (o, k))
        .collect();
    let leaf_of = |v: [i32; 3]| v.map(|c| c & !7);
    let mut fresh = Vec::new();
    for &n in cells {
        let c = lat.corner(n);
        for x in (0..lat.cell).step_by(8) {
            for y in (0..lat.cell).step_by(8) {
                for z in (0..lat.cell).step_by(8) {
                    let o = leaf_of([c[0] + x, c[1] + y, c[2] + z]);
                    if let Entry::Vacant(e) = index.entry(o) {
                        e.insert(usize::MAX);
                        fresh.push(o);
                    }
                }
            }
        }
    }
    let inside = ls.inside_at(&fresh)?;
    let background = ls.half_width() * ls.voxel_size() as f32;
    for (o, inside) in fresh.iter().zip(inside) {
        let k = out.push(*o, if inside { -background } else { background });
        index.insert(*o, k);
    }
    let mut last = ([i32::MAX; 3], 0);
    let voxels = cells.iter().flat_map(|&n| lat.voxels_of(n));
    for (v, value) in voxels.zip(values) {
        let o = leaf_of(v);
        if o != last.0 {
            last = (o, index[&o]);
        }
        let n = ((v[0] - o[0]) * 64 + (v[1] - o[1]) * 8 + (v[2] - o[2])) as usize;
        out.set_on(last.1, n, value.clamp(-background, background));
    }
    out.active.fill(u64::MAX);
    let mut stretched = LevelSet::from_leaves(&[out], ls.voxel_size(), ls.half_width())?;
    stretched.renormalise(PASSES)?;
    Ok(stretched)
}
