//! The one-pass stretch: every voxel the motion can reach is traced back
//! through the lag's sub-steps (or given the side of its traced corners
//! where the stretched surface cannot be), the start level set is sampled
//! once where each trace ends, and the traced voxels are renormalised into
//! a narrow band once.
//!
//! The lag is split into sub-steps of at most `STEP` voxels, as the
//! sub-stepped twin splits it (`substep.rs`). At each sub-step the
//! velocity is a lattice of nodes (every two voxels; a coarser power of
//! two when the motion's box would need more than [`MAX_NODES`] of them):
//! each node takes the step of its nearest particle within the band's
//! width and a voxel, zero when that particle is at rest or there is none
//! (found by splatting each particle onto the nodes around it,
//! `nearest.rs`), and a point takes the trilinear blend of its cell's
//! eight nodes. The lattices are computed once, kept as their moving
//! nodes, and replayed by each trace. A trace goes back from the last
//! sub-step to the first, each step moved by the velocity where the trace
//! is (the particles at the step's end, so a trace that starts on a lagged
//! particle ends on its start).
//!
//! Two levels: the lattice's nodes (the cells' corners) are traced first.
//! A cell whose corners all came from one side of the start surface, with
//! no edge of it stretched past [`SPREAD`] cells, is smooth: its voxels
//! are on that side, past the band (± the background, inactive). Every
//! other cell, and every cell within [`MARGIN`] cells of one, has each of
//! its voxels traced. So a cell left untraced is [`MARGIN`] cells (four
//! voxels) or more from any that is not smooth, and the trilinear blend of
//! its corners would only give it a value that is not a distance (the lag
//! squeezes a long tail's values into the start band). The brute-force
//! twin traces every voxel (`Motion::values_every_voxel`). This is
//! measured, not proved: a feature smaller than a cell, more than
//! [`MARGIN`] cells from any cell that is not smooth, would be lost. On
//! BoxAnimated and RecursiveSkeletons no voxel changes side against the
//! twin, and none within a voxel of the surface takes another value.
//!
//! Guarantees: the stretched level set's sides are the start one's composed
//! with a continuous back-trace, so it is a valid solid whatever the motion
//! (parts that run into each other merge, nothing turns inside out); the
//! traced voxels are made a signed distance again near the surface
//! ([`PASSES`] passes of `LevelSet::renormalise` over those cells only).
//! Voxels no moving particle comes near keep their values exactly. The
//! voxels traced, the cells of the lattice within the particles' reach at
//! any sub-step (the band dilated along the lag paths), are counted before
//! any is allocated and, with the band, held to `max_voxels`.
//! Deterministic: each trace is independent, the lattice is filled in a
//! fixed order, and each node keeps the least (distance, particle) pair
//! offered, whatever the order.
//!
//! Limits: the cost is the traced voxels (the corners, and the voxels near
//! the stretched surface) times the sub-steps, each a trilinear lookup,
//! plus each particle's offer to the nodes within the radius of it a
//! sub-step (the particles' positions computed once a sub-step); the
//! moving nodes of every sub-step are held at once (16 bytes each), and
//! the nodes' nearest particles a sub-step (a word a traced cell, and 4
//! bytes a lattice node: at most 32 MB); a lattice coarser than two voxels
//! (motion boxes past about 400 voxels a side) blurs the velocity over its
//! cell.

use std::collections::HashMap;
use std::collections::hash_map::Entry;

use glam::Vec3;
use rayon::prelude::*;

use super::nearest::{Nearest, Nodes};
use super::{Cut, Particles, Trajectories};
use crate::error::{Error, Result};
use crate::mesh::nets::EDGES;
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

    /// The nodes, at `voxel` (mm).
    fn nodes(&self, voxel: f32) -> Nodes {
        Nodes {
            lo: self.lo,
            dims: self.dims,
            cell: self.cell,
            voxel,
        }
    }

    /// The cell holding `u` (voxel units), if inside.
    fn cell_of(&self, u: Vec3) -> Option<usize> {
        let c = [0, 1, 2].map(|k| (u[k] / self.cell as f32).floor() as i64 - i64::from(self.lo[k]));
        if (0..3).any(|k| c[k] < 0 || c[k] as usize >= self.dims[k]) {
            return None;
        }
        Some((c[2] as usize * self.dims[1] + c[1] as usize) * self.dims[0] + c[0] as usize)
    }

    /// Cell `n`'s position in the lattice (x, y, z).
    fn coords(&self, n: usize) -> [usize; 3] {
        [
            n % self.dims[0],
            (n / self.dims[0]) % self.dims[1],
            n / (self.dims[0] * self.dims[1]),
        ]
    }

    /// The voxel index of cell `n`'s low corner (its node).
    fn corner(&self, n: usize) -> [i32; 3] {
        let c = self.coords(n);
        [0, 1, 2].map(|k| (c[k] as i32 + self.lo[k]) * self.cell)
    }

    /// The index offsets from cell `n`'s node to its eight corners'
    /// (numbered x + 2y + 4z); `None` on the lattice's last layer.
    fn corner_offsets(&self, n: usize) -> Option<[usize; 8]> {
        let c = self.coords(n);
        if (0..3).any(|k| c[k] + 1 >= self.dims[k]) {
            return None;
        }
        let (sy, sz) = (self.dims[0], self.dims[0] * self.dims[1]);
        Some(std::array::from_fn(|k| {
            (k & 1) + (k >> 1 & 1) * sy + (k >> 2) * sz
        }))
    }

    /// The voxels of cell `n`, x outermost.
    fn voxels_of(&self, n: usize) -> impl Iterator<Item = [i32; 3]> {
        let (o, c) = (self.corner(n), self.cell);
        (0..c).flat_map(move |x| {
            (0..c).flat_map(move |y| (0..c).map(move |z| [o[0] + x, o[1] + y, o[2] + z]))
        })
    }

    /// Calls `f` on each cell (index) with node `n` at one of its corners.
    fn each_cell_at(&self, n: usize, mut f: impl FnMut(usize)) {
        let (sy, sz) = (self.dims[0], self.dims[0] * self.dims[1]);
        let c = self.coords(n);
        for k in 0..8 {
            let d = [k & 1, k >> 1 & 1, k >> 2];
            if (0..3).all(|a| c[a] >= d[a]) {
                f(n - d[0] - d[1] * sy - d[2] * sz);
            }
        }
    }

    /// The trilinear blend of the nodes' `values` at `u` (voxel units):
    /// zero outside the lattice, and in a cell `moves` says none of whose
    /// corners moves.
    fn sample(&self, values: &[Vec3], moves: &[bool], u: Vec3) -> Vec3 {
        let g = u / self.cell as f32
            - Vec3::new(self.lo[0] as f32, self.lo[1] as f32, self.lo[2] as f32);
        let i = g.floor();
        if (0..3).any(|k| i[k] < 0.0 || i[k] + 1.0 >= self.dims[k] as f32) {
            return Vec3::ZERO;
        }
        let [x, y, z] = [i.x as usize, i.y as usize, i.z as usize];
        if !moves[(z * self.dims[1] + y) * self.dims[0] + x] {
            return Vec3::ZERO;
        }
        let f = g - i;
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

/// The sub-stepped motion one stretch traces through: the lattice, the
/// cells the motion can reach, and the lag cut into `steps`.
struct Motion<'a> {
    lat: Lattice,
    cells: Vec<usize>,
    particles: &'a Particles,
    traj: &'a Trajectories,
    steps: usize,
    voxel: f32,
    radius: f32,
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
    let Cut { max_lag, steps } = Cut::of(ls, particles, traj);
    let Some(motion) = Motion::new(ls, particles, traj, steps, max_voxels)? else {
        return Ok((0, max_lag));
    };
    let traced = motion.values_near_surface(ls, motion.room(ls), progress)?;
    progress.checkpoint()?;
    progress.part(2 * motion.steps, 2 * motion.steps + 1);
    *ls = assemble(ls, &motion.lat, &motion.cells, &traced)?;
    Ok((motion.steps, max_lag))
}

/// The traced voxels' values both ways, for the tests: every voxel traced
/// (the brute-force twin) and only near the surface (what `stretch` uses),
/// in the same order; `None` when nothing moves. Asserts that the near
/// values are the same with the lattices kept between the traces and with
/// them made again.
#[cfg(test)]
pub(super) fn values_both_ways(
    ls: &LevelSet,
    particles: &Particles,
    traj: &Trajectories,
) -> Option<(Vec<f32>, Vec<f32>)> {
    let Cut { steps, .. } = Cut::of(ls, particles, traj);
    let motion = Motion::new(ls, particles, traj, steps, u64::MAX).unwrap()?;
    let p = Progress::new();
    let every = motion.values_every_voxel(ls, &p).unwrap();
    let near = motion.values_near_surface(ls, motion.room(ls), &p).unwrap();
    let remade = motion.values_near_surface(ls, 0, &p).unwrap();
    let (near, remade) = (near.values, remade.values);
    assert!(
        near == remade,
        "the kept lattices and the remade ones differ"
    );
    Some((every, near))
}

impl<'a> Motion<'a> {
    /// The lattice and the cells the motion reaches; `None` when nothing
    /// moves.
    ///
    /// # Errors
    /// More voxels to trace, with the band, than `max_voxels`.
    fn new(
        ls: &LevelSet,
        particles: &'a Particles,
        traj: &'a Trajectories,
        steps: Option<(usize, f32)>,
        max_voxels: u64,
    ) -> Result<Option<Self>> {
        let Some((steps, radius)) = steps else {
            return Ok(None);
        };
        let voxel = ls.voxel_size() as f32;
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
        Ok(Some(Self {
            lat,
            cells,
            particles,
            traj,
            steps,
            voxel,
            radius,
        }))
    }

    /// The moving nodes kept between the two traces at most: twice the
    /// voxels traced and `ls`'s band (16 bytes each), so keeping them at
    /// most adds to what `max_voxels` already bounds in proportion.
    fn room(&self, ls: &LevelSet) -> usize {
        let traced = self.cells.len() * (self.lat.cell as usize).pow(3);
        2 * (traced + ls.active_voxel_count() as usize)
    }

    /// The voxels of `cells` (in order, x outermost within a cell), print
    /// mm.
    fn voxels(&self, cells: &[usize]) -> Vec<[f32; 3]> {
        let voxel = self.voxel;
        cells
            .par_iter()
            .flat_map_iter(|&n| self.lat.voxels_of(n))
            .map(|v| v.map(|c| c as f32 * voxel))
            .collect()
    }

    /// The velocity lattice of a sub-step as the nodes that move (index,
    /// the step in mm), in the cells' order: each node takes the step of
    /// its nearest particle within `radius` at the step's end (`later`,
    /// the particles there; `earlier`, at its start; `nearest` found
    /// here), zero when that particle is at rest or there is none.
    fn moving_nodes(
        &self,
        (later, earlier): (&[Vec3], &[Vec3]),
        nearest: &mut Nearest,
    ) -> Vec<(u32, Vec3)> {
        nearest.fill(&self.lat.nodes(self.voxel), later, self.radius);
        self.cells
            .par_iter()
            .enumerate()
            .filter_map(|(k, &n)| {
                let i = nearest.particle(k)? as usize;
                let v = later[i] - earlier[i];
                (v != Vec3::ZERO).then_some((n as u32, v))
            })
            .collect()
    }

    /// Moves `points` (print mm) to where they came from at the start of
    /// the lag: back from the last sub-step to the first (each a part
    /// `first + k` of `progress`'s `2 * steps + 1`), each move the
    /// trilinear blend of the sub-step's lattice where the point is. The
    /// lattices come from `velocities` when it holds them all, and are kept
    /// there when they fit.
    fn trace_back(
        &self,
        points: &mut [[f32; 3]],
        velocities: &mut Velocities,
        (first, progress): (usize, &Progress),
    ) -> Result<()> {
        let (lat, voxel, steps) = (&self.lat, self.voxel, self.steps);
        let mut velocity = vec![Vec3::ZERO; lat.len()];
        let mut moves = vec![false; lat.len()];
        let mut last: Vec<u32> = Vec::new();
        let replay = velocities.kept.len() == steps;
        let mut making = Making::new(self);
        for (k, m) in (0..steps).rev().enumerate() {
            progress.checkpoint()?;
            progress.part(first + k, 2 * steps + 1);
            let mut made = None;
            let moving: &[(u32, Vec3)] = if replay {
                &velocities.kept[k]
            } else {
                made.insert(making.step(m))
            };
            for &n in &last {
                velocity[n as usize] = Vec3::ZERO;
                lat.each_cell_at(n as usize, |c| moves[c] = false);
            }
            for &(n, v) in moving {
                velocity[n as usize] = v;
                lat.each_cell_at(n as usize, |c| moves[c] = true);
            }
            points.par_iter_mut().for_each(|e| {
                let p = Vec3::from(*e);
                *e = (p - lat.sample(&velocity, &moves, p / voxel)).to_array();
            });
            last = moving.iter().map(|&(n, _)| n).collect();
            if let Some(made) = made {
                velocities.keep(made);
            }
        }
        Ok(())
    }

    /// The start level set's value where every voxel of the cells came
    /// from (in order, x outermost within a cell): each voxel traced back.
    /// The brute-force twin of [`Motion::values_near_surface`].
    #[cfg(test)]
    fn values_every_voxel(&self, ls: &LevelSet, progress: &Progress) -> Result<Vec<f32>> {
        let mut ends = self.voxels(&self.cells);
        self.trace_back(&mut ends, &mut Velocities::none(), (0, progress))?;
        ls.sample(&ends)
    }

    /// As [`Motion::values_every_voxel`], tracing only near the stretched
    /// surface: the cells' corners are traced first. A cell is smooth when
    /// its eight corners came from one side of the start surface and no edge
    /// of it was stretched past [`SPREAD`] cells; its voxels take their
    /// side, past the band (± the background). The voxels of every other
    /// cell, and of the cells within [`MARGIN`] of one, are traced, so every
    /// voxel beside a crossing of the surface is. Returns the values and the
    /// cells traced voxel by voxel.
    fn values_near_surface(
        &self,
        ls: &LevelSet,
        room: usize,
        progress: &Progress,
    ) -> Result<Traced> {
        let nodes = corner_nodes(&self.lat, &self.cells);
        let mut ends: Vec<[f32; 3]> = nodes
            .par_iter()
            .map(|&n| self.lat.corner(n).map(|c| c as f32 * self.voxel))
            .collect();
        let mut velocities = Velocities::with_room(room);
        self.trace_back(&mut ends, &mut velocities, (0, progress))?;
        let at_nodes = ls.sample(&ends)?;
        let corners = Corners {
            lat: &self.lat,
            nodes: &nodes,
            values: &at_nodes,
            ends: &ends,
        };
        let smooth: Vec<Option<bool>> = self
            .cells
            .par_iter()
            .map(|&n| corners.smooth(n, self.voxel))
            .collect();
        let near = self.beside_near(&smooth);
        let mut fine = self.voxels(&near);
        self.trace_back(&mut fine, &mut velocities, (self.steps, progress))?;
        let mut fine = ls.sample(&fine)?.into_iter();
        let background = ls.half_width() * self.voxel;
        let per_cell = (self.lat.cell as usize).pow(3);
        let mut values = Vec::with_capacity(self.cells.len() * per_cell);
        let mut next = near.iter().peekable();
        for (&n, side) in self.cells.iter().zip(&smooth) {
            if next.next_if_eq(&&n).is_some() {
                values.extend(fine.by_ref().take(per_cell));
            } else {
                let inside = side.expect("a cell not traced is smooth");
                let side = if inside { -background } else { background };
                values.extend(std::iter::repeat_n(side, per_cell));
            }
        }
        Ok(Traced { values, near })
    }

    /// The cells (in order) that are not smooth (`smooth[k]` is `None`)
    /// or within [`MARGIN`] cells of one that is not.
    fn beside_near(&self, smooth: &[Option<bool>]) -> Vec<usize> {
        let mut bits = vec![0u8; self.lat.len()];
        for (&n, side) in self.cells.iter().zip(smooth) {
            if side.is_none() {
                bits[n] = 1;
            }
        }
        dilate(&mut bits, self.lat.dims, MARGIN);
        self.cells
            .iter()
            .copied()
            .filter(|&n| bits[n] != 0)
            .collect()
    }
}

/// The traced cells' values (see [`Motion::values_near_surface`]) and the
/// cells whose voxels were traced one by one, in order.
struct Traced {
    values: Vec<f32>,
    near: Vec<usize>,
}

/// The sub-steps' lattices made from the last back: each sub-step's end is
/// the one before's start, so each particle position is computed once, and
/// the nodes' nearest particles are kept in one [`Nearest`].
struct Making<'m> {
    motion: &'m Motion<'m>,
    /// The last sub-step made and the particles at its start: the end of
    /// the sub-step before it, the next one made.
    later: Option<(usize, Vec<Vec3>)>,
    nearest: Option<Nearest>,
}

impl<'m> Making<'m> {
    /// Allocates nothing until the first [`Making::step`].
    fn new(motion: &'m Motion<'m>) -> Self {
        Self {
            motion,
            later: None,
            nearest: None,
        }
    }

    /// The moving nodes of sub-step `m` (see [`Motion::moving_nodes`]).
    fn step(&mut self, m: usize) -> Vec<(u32, Vec3)> {
        let motion = self.motion;
        let at = |j: usize| {
            let tau = j as f32 / motion.steps as f32;
            positions(motion.particles, motion.traj, tau)
        };
        let later = match self.later.take() {
            Some((next, p)) if next == m + 1 => p,
            _ => at(m + 1),
        };
        let earlier = at(m);
        let nearest = self
            .nearest
            .get_or_insert_with(|| Nearest::new(&motion.lat.nodes(motion.voxel), &motion.cells));
        let moving = motion.moving_nodes((&later, &earlier), nearest);
        self.later = Some((m, earlier));
        moving
    }
}

/// The cells beside a cell that is not smooth that are traced too: a
/// margin wide enough that no voxel left untraced lands on another side
/// than its trace would
/// (`substep::tests::tracing_near_the_surface_gives_every_voxel_its_side`).
const MARGIN: usize = 2;

/// The sub-steps' velocity lattices as their moving nodes, last first,
/// kept by the first trace for the second while they fit in `room` nodes
/// (made again by each trace when they do not).
struct Velocities {
    kept: Vec<Vec<(u32, Vec3)>>,
    room: usize,
    held: usize,
}

impl Velocities {
    fn with_room(room: usize) -> Self {
        Self {
            kept: Vec::new(),
            room,
            held: 0,
        }
    }

    /// Keeps nothing.
    #[cfg(test)]
    fn none() -> Self {
        Self::with_room(0)
    }

    /// Keeps the next sub-step's `moving` nodes, or, past the room, drops
    /// every one kept (all or none are replayed).
    fn keep(&mut self, moving: Vec<(u32, Vec3)>) {
        self.held += moving.len();
        if self.held <= self.room {
            self.kept.push(moving);
        } else {
            self.kept = Vec::new();
        }
    }
}

/// How far (as a multiple of the cell) an edge of a far cell may have
/// come from: past it the back-trace spreads the cell over more of the
/// start level set than its corners sample.
const SPREAD: f32 = 1.25;

/// The lattice nodes (sorted) at the eight corners of `cells`.
fn corner_nodes(lat: &Lattice, cells: &[usize]) -> Vec<usize> {
    let mut bits = vec![0u8; lat.len()];
    for &n in cells {
        for o in lat.corner_offsets(n).into_iter().flatten() {
            bits[n + o] = 1;
        }
    }
    (0..bits.len()).filter(|&n| bits[n] != 0).collect()
}

/// The traced corners of the cells: where each node came from and the
/// start level set's value there.
struct Corners<'a> {
    lat: &'a Lattice,
    nodes: &'a [usize],
    values: &'a [f32],
    ends: &'a [[f32; 3]],
}

impl Corners<'_> {
    /// Whether cell `n`'s corners are inside the start surface when it is
    /// smooth: all on one side of it, and no edge of the cell come from
    /// farther apart than [`SPREAD`] cells. `None` otherwise, and on the
    /// lattice's last layer.
    fn smooth(&self, n: usize, voxel: f32) -> Option<bool> {
        let offsets = self.lat.corner_offsets(n)?;
        let slots = offsets.map(|o| self.nodes.binary_search(&(n + o)).ok());
        let slots = slots.map(|s| s.expect("every corner of a cell is traced"));
        let values = slots.map(|s| self.values[s]);
        let inside = values[0] < 0.0;
        if values.iter().any(|&v| (v < 0.0) != inside) {
            return None;
        }
        let longest = SPREAD * self.lat.cell as f32 * voxel;
        let end = |k: usize| Vec3::from(self.ends[slots[k]]);
        let stretched = EDGES
            .iter()
            .any(|&(a, b)| end(a).distance(end(b)) > longest);
        (!stretched).then_some(inside)
    }
}

/// The stretched level set: `ls`'s leaves, the `traced` values (the start
/// level set where their traces end, in the order of [`Motion::voxels`])
/// written over them, the cells' leaves `ls` has none of filled by the side
/// they are on; the band trimmed to `ls`'s width and the cells traced voxel
/// by voxel renormalised (every other voxel is `ls`'s, or past the band).
fn assemble(ls: &LevelSet, lat: &Lattice, cells: &[usize], traced: &Traced) -> Result<LevelSet> {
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
    for (v, &value) in voxels.zip(&traced.values) {
        let o = leaf_of(v);
        if o != last.0 {
            last = (o, index[&o]);
        }
        let n = ((v[0] - o[0]) * 64 + (v[1] - o[1]) * 8 + (v[2] - o[2])) as usize;
        out.set_on(last.1, n, value.clamp(-background, background));
    }
    out.active.fill(u64::MAX);
    let mut stretched = LevelSet::from_leaves(&[out], ls.voxel_size(), ls.half_width())?;
    let near: Vec<[i32; 3]> = traced.near.iter().map(|&n| lat.corner(n)).collect();
    stretched.renormalise(PASSES, &near, lat.cell)?;
    Ok(stretched)
}
