//! Motion elasticity: the surface stretched by its own motion.
//!
//! Every point of the surface at time `at` has its own trajectory (skinning,
//! morphs, node animation). With θ the angle between the outward normal and
//! the point's velocity, the stretch is `s = max(0, -cos θ)^falloff`: zero
//! where the surface faces the motion, largest where it faces straight back.
//! A point with stretch `s` lags behind along its own trajectory by
//! `stretch * s` seconds, so the lag is proportional to speed and a part at
//! rest is unchanged.
//!
//! The level set, not the mesh, is moved: surface particles (about one per
//! voxel face) carry the lag displacement, split into sub-steps of at most
//! two voxels; at every sub-step the narrow band's voxels take the velocity
//! of their nearest particle (within the band's width) and OpenVDB advects
//! the level set through that field: one semi-Lagrangian step (each voxel
//! takes the distance found back along its velocity), then one
//! renormalisation pass. Where the motion reverses sharply and lagging parts
//! run into each other, the level set merges them instead of turning inside
//! out, so every frame is a valid solid. On a translating sphere stretched
//! to twice its volume the result is within 1.6% of the exact volume and its
//! back pole within 0.15 voxel of the exact lag (`tests/elastic.rs`).
//!
//! A mesh sequence's points are followed only where its frames correspond
//! (the same vertices and triangles over the whole lag window,
//! [`crate::scene::Scene::counterpart`]); elsewhere the plan is refused,
//! naming the runs that differ.

use glam::Vec3;
use rayon::prelude::*;

use super::{Input, Plan, Stamp, TimeRange, pose};
use crate::error::Result;
use crate::frame::{Frame, bounds_of};
use crate::progress::Progress;
use crate::vdb::LevelSet;

/// Settings of motion elasticity.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Settings {
    /// The time of the sculpture (s); `None` for the end of the range.
    pub at: Option<f32>,
    /// Seconds of lag at full stretch (`K`).
    pub stretch: f32,
    /// Exponent `P` on the stretch curve `max(0, -cos θ)`.
    pub falloff: f32,
    /// Fit the print frame to the motion over this range instead of
    /// `[at - stretch, at]` (so frames of a sequence share one frame).
    pub fit: Option<super::TimeRange>,
}

impl Settings {
    /// The defaults, as a constant (the command line shows them).
    pub const DEFAULT: Self = Self {
        at: None,
        stretch: 0.1,
        falloff: 1.0,
        fit: None,
    };
}

impl Default for Settings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl Settings {
    /// Checks the settings before any work.
    ///
    /// # Errors
    /// A negative stretch, a non-positive falloff or a non-finite time.
    pub fn validate(&self) -> Result<()> {
        use crate::sculpt::schema::check;
        check("stretch", self.stretch)?;
        check("falloff", self.falloff)?;
        self.at.map_or(Ok(()), |at| check("at", at))
    }
}

/// Motion elasticity, as reported.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ElasticReport {
    /// Time of the sculpture (s).
    pub at: f32,
    /// Surface particles carrying the lag.
    pub particles: usize,
    /// Largest lag displacement (mm).
    pub max_lag_mm: f32,
    /// Advection sub-steps (each at most a voxel).
    pub advection_steps: usize,
}

/// The stretch a plan leaves for after rasterising.
pub struct Advection {
    /// Time of the sculpture (s).
    pub at: f32,
    /// Surface particles and their lags.
    pub particles: Particles,
    /// Every solid point's trajectory over the lag window.
    pub trajectories: Trajectories,
}

impl Advection {
    /// Stretches `ls` (see [`stretch`]).
    ///
    /// # Errors
    /// An OpenVDB failure.
    pub fn apply(&self, ls: &mut LevelSet, progress: &Progress) -> Result<ElasticReport> {
        let (steps, max_lag_mm) = stretch(ls, &self.particles, &self.trajectories, progress)?;
        Ok(ElasticReport {
            at: self.at,
            particles: self.particles.lag.len(),
            max_lag_mm,
            advection_steps: steps,
        })
    }
}

impl Advection {
    /// Where every particle ends up after the stretch (print mm), and the
    /// time it shows there: `at` less its lag.
    pub fn lagged_points(&self) -> (Vec<Vec3>, Vec<f32>) {
        let p = &self.particles;
        let points = (0..p.lag.len())
            .into_par_iter()
            .map(|i| p.position(&self.trajectories, i, 1.0))
            .collect();
        let times = p.lag.iter().map(|l| self.at - l).collect();
        (points, times)
    }
}

/// The plan: every part at `at` (default the end of the range) in a frame
/// fitted to the motion over the lag window (or `fit`), with surface
/// particles whose lags the compositor applies by advection.
///
/// # Errors
/// Non-finite posed geometry.
pub fn plan(e: &Settings, input: &Input) -> Result<Plan> {
    e.validate()?;
    let scene = input.scene;
    let at = e.at.unwrap_or(input.range.to);
    let h = 1.0 / 120.0;
    // A mesh sequence's points are followed only within corresponding frames.
    if let Some(why) = scene.uncorresponding(at, at - e.stretch - h, at + h) {
        return Err(crate::error::Error::Invalid(why));
    }
    let parts: Vec<usize> = (0..scene.parts.len())
        .filter(|&p| scene.present(p, at))
        .collect();
    let stamps: Vec<Stamp> = parts.iter().map(|&part| Stamp { part, time: at }).collect();
    let pose_parts = |t: f32| -> Vec<Vec<Vec3>> {
        let pose = scene.pose(input.clip, t);
        parts
            .iter()
            .map(|&p| scene.posed_points(scene.counterpart(p, t).unwrap_or(p), &pose))
            .collect()
    };
    let fit = e.fit.unwrap_or(TimeRange {
        from: at - e.stretch,
        to: at,
    });
    let probes = ((fit.to - fit.from) * 60.0).ceil().clamp(1.0, 2000.0) as usize;
    let (mut lo, mut hi) = bounds_of(std::iter::empty());
    for k in 0..=probes {
        let t = fit.from + (fit.to - fit.from) * k as f32 / probes as f32;
        let pose = scene.pose(input.clip, t);
        let present = (0..scene.parts.len()).filter(|&p| scene.present(p, t));
        let (a, b) = bounds_of(present.flat_map(|p| scene.posed_points(p, &pose)));
        (lo, hi) = (lo.min(a), hi.max(b));
    }
    let frame = Frame::fit_points([lo, hi].into_iter(), input.size)?;
    let posed = pose_parts(at);
    let (solids, stamp_reports) = pose::solids_from_posed(input, &stamps, &posed, &frame);
    let mapped = |t: f32| -> Vec<Vec3> {
        pose_parts(t)
            .into_iter()
            .flatten()
            .map(|p| frame.apply(p))
            .collect()
    };
    let j = ((e.stretch * 120.0).ceil() as usize).clamp(1, 256);
    let samples: Vec<Vec<Vec3>> = (0..=j)
        .map(|k| mapped(at - e.stretch * k as f32 / j as f32))
        .collect();
    let (ahead, behind) = (mapped(at + h), mapped(at - h));
    let velocity: Vec<Vec3> = ahead
        .iter()
        .zip(&behind)
        .map(|(a, b)| (*a - *b) / (2.0 * h))
        .collect();
    let tris = outward_triangles(input, &parts, &posed, &samples[0]);
    let particles = Particles::sample(&tris, &samples[0], &velocity, input.voxel as f32, e);
    let copies = super::copies_by_time(&stamps);
    Ok(Plan {
        solids,
        stamp_reports,
        blend_groups: copies,
        advection: Some(Advection {
            at,
            particles,
            trajectories: Trajectories {
                samples,
                span: e.stretch,
            },
        }),
        stamps,
        ..Plan::new(frame)
    })
}

/// The solid triangles of `parts` in one index space over their points
/// (`now`), wound outward whatever the file's winding (a part whose solid is
/// inside out is flipped).
fn outward_triangles(
    input: &Input,
    parts: &[usize],
    posed: &[Vec<Vec3>],
    now: &[Vec3],
) -> Vec<[u32; 3]> {
    let scene = input.scene;
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut base = 0u32;
    for (p, &part) in parts.iter().enumerate() {
        let local: Vec<[u32; 3]> = scene.meshes[scene.parts[part].mesh]
            .solid_triangles()
            .collect();
        let pts = &now[base as usize..base as usize + posed[p].len()];
        let vol: f32 = local
            .iter()
            .map(|t| pts[t[0] as usize].dot(pts[t[1] as usize].cross(pts[t[2] as usize])))
            .sum();
        tris.extend(local.iter().map(|t| {
            let t = t.map(|i| i + base);
            if vol < 0.0 { [t[0], t[2], t[1]] } else { t }
        }));
        base += posed[p].len() as u32;
    }
    tris
}

/// Surface particles with their lags.
#[derive(Debug, Clone, Default)]
pub struct Particles {
    /// The three trajectory vertices of each particle.
    pub vertices: Vec<[u32; 3]>,
    /// Barycentric weights of each particle.
    pub bary: Vec<[f32; 3]>,
    /// Lag of each particle (seconds).
    pub lag: Vec<f32>,
}

/// Vertex positions (print mm) at `at - stretch * j / J`, j = 0..=J.
#[derive(Debug, Clone)]
pub struct Trajectories {
    /// `samples[j][v]`.
    pub samples: Vec<Vec<Vec3>>,
    /// `stretch` (s): the time spanned by the samples.
    pub span: f32,
}

impl Trajectories {
    fn at(&self, v: u32, offset: f32) -> Vec3 {
        let j_max = self.samples.len() - 1;
        if j_max == 0 || self.span <= 0.0 {
            return self.samples[0][v as usize];
        }
        let f = (offset / self.span * j_max as f32).clamp(0.0, j_max as f32);
        let j = (f.floor() as usize).min(j_max - 1);
        let u = f - j as f32;
        self.samples[j][v as usize].lerp(self.samples[j + 1][v as usize], u)
    }
}

impl Particles {
    /// Samples triangles `tris` (over trajectory vertices) about once per
    /// `spacing`², computing each particle's lag from its normal and velocity
    /// (`velocity[v]`, mm/s) at `at`.
    pub fn sample(
        tris: &[[u32; 3]],
        now: &[Vec3],
        velocity: &[Vec3],
        spacing: f32,
        settings: &Settings,
    ) -> Self {
        let mut p = Particles::default();
        for t in tris {
            let [a, b, c] = t.map(|i| now[i as usize]);
            let cross = (b - a).cross(c - a);
            let area = 0.5 * cross.length();
            if area <= 0.0 {
                continue;
            }
            let normal = cross / (2.0 * area);
            let k = ((area / (spacing * spacing)).sqrt().ceil() as usize).clamp(1, 64);
            for i in 0..k {
                for j in 0..k - i {
                    let u = (i as f32 + 1.0 / 3.0) / k as f32;
                    let v = (j as f32 + 1.0 / 3.0) / k as f32;
                    let w = [1.0 - u - v, u, v];
                    let vel = velocity[t[0] as usize] * w[0]
                        + velocity[t[1] as usize] * w[1]
                        + velocity[t[2] as usize] * w[2];
                    let speed = vel.length();
                    let s = if speed > 1e-6 {
                        (-normal.dot(vel) / speed).max(0.0).powf(settings.falloff)
                    } else {
                        0.0
                    };
                    p.vertices.push(*t);
                    p.bary.push(w);
                    p.lag.push(settings.stretch * s);
                }
            }
        }
        p
    }

    fn position(&self, traj: &Trajectories, i: usize, tau: f32) -> Vec3 {
        let off = tau * self.lag[i];
        let [a, b, c] = self.vertices[i];
        let w = self.bary[i];
        traj.at(a, off) * w[0] + traj.at(b, off) * w[1] + traj.at(c, off) * w[2]
    }

    /// Largest displacement (mm) any particle undergoes.
    pub fn max_lag(&self, traj: &Trajectories) -> f32 {
        (0..self.lag.len())
            .into_par_iter()
            .map(|i| {
                self.position(traj, i, 1.0)
                    .distance(self.position(traj, i, 0.0))
            })
            .reduce(|| 0.0, f32::max)
    }
}

/// The cells (of side `radius`) within a cell of a moving particle: a point
/// outside them has no moving particle within `radius`, so whatever its
/// nearest particle is, that particle is at rest.
struct NearMotion {
    origin: Vec3,
    cell: f32,
    dims: [usize; 3],
    marked: Vec<bool>,
}

impl NearMotion {
    fn new(points: &[Vec3], moving: impl Fn(usize) -> bool + Sync, radius: f32) -> Self {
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

    fn near(&self, q: Vec3) -> bool {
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
struct PointGrid {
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
    fn new(points: &[Vec3], cell: f32) -> Self {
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
        let ids: Vec<usize> = points.iter().map(|&p| g.index(g.cell_of(p))).collect();
        for &c in &ids {
            g.starts[c + 1] += 1;
        }
        for c in 1..g.starts.len() {
            g.starts[c] += g.starts[c - 1];
        }
        let mut fill = g.starts.clone();
        for (i, &c) in ids.iter().enumerate() {
            g.order[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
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
    /// further out (any cell of ring `k` is at least `(k - 1) * cell` away).
    fn nearest(&self, q: Vec3, radius: f32) -> Option<u32> {
        let rings = (radius / self.cell).ceil() as isize + 1;
        let c = [0, 1, 2].map(|k| ((q[k] - self.origin[k]) / self.cell).floor() as isize);
        let mut best = (radius * radius, None);
        for ring in 0..=rings {
            let reach = (ring - 1).max(0) as f32 * self.cell;
            if reach * reach > best.0 {
                break;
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

/// Stretches `ls` (print mm) by the particles' lags along their trajectories.
/// Returns the number of sub-steps taken (each one a part of `progress`) and
/// the largest lag displacement (mm).
///
/// # Errors
/// An OpenVDB failure.
pub fn stretch(
    ls: &mut LevelSet,
    particles: &Particles,
    traj: &Trajectories,
    progress: &Progress,
) -> Result<(usize, f32)> {
    let voxel = ls.voxel_size() as f32;
    let max_lag = particles.max_lag(traj);
    if particles.lag.is_empty() || max_lag < 0.05 * voxel {
        return Ok((0, max_lag));
    }
    // Each sub-step moves the surface at most two voxels: it stays inside the
    // band where the field is defined.
    let steps = ((max_lag / (2.0 * voxel)).ceil() as usize).clamp(1, 400);
    // Voxels take the velocity of the nearest particle within a band's width
    // and a voxel, zero farther: the surface and the stencils around it move
    // with the particles, the band's far edge is renormalised from them
    // (measured on CesiumMan: the volume within 0.05% of a reach to the
    // band's edge, 12% less advection time).
    let radius = (ls.half_width() + 1.0) * voxel;
    for m in 0..steps {
        progress.checkpoint()?;
        progress.part(m, steps);
        let (t0, t1) = (m as f32 / steps as f32, (m + 1) as f32 / steps as f32);
        let p0: Vec<Vec3> = (0..particles.lag.len())
            .into_par_iter()
            .map(|i| particles.position(traj, i, t0))
            .collect();
        let vel: Vec<Vec3> = (0..particles.lag.len())
            .into_par_iter()
            .map(|i| (particles.position(traj, i, t1) - p0[i]) * steps as f32)
            .collect();
        let grid = PointGrid::new(&p0, 2.0 * voxel);
        let near_motion = NearMotion::new(&p0, |i| vel[i] != Vec3::ZERO, radius);
        // The field reaches two voxels past the band: the step writes the
        // band widened by the sub-step's two voxels, each voxel traced back
        // along its own velocity.
        let voxels = ls.active_voxels(2)?;
        let field: Vec<[f32; 3]> = voxels
            .par_iter()
            .map(|ijk| {
                let q = Vec3::new(ijk[0] as f32, ijk[1] as f32, ijk[2] as f32) * voxel;
                if !near_motion.near(q) {
                    return [0.0; 3];
                }
                grid.nearest(q, radius)
                    .map_or([0.0; 3], |i| vel[i as usize].to_array())
            })
            .collect();
        ls.advect(&voxels, &field, 1.0 / steps as f64)?;
    }
    Ok((steps, max_lag))
}
