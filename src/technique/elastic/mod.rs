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
//! The level set, not the mesh, is moved, in one pass (`trace.rs`): surface
//! particles (about one per voxel face) carry the lag displacement, split
//! into sub-steps of at most two voxels; every voxel the motion can reach
//! is traced back through the sub-steps along a velocity lattice (each
//! node, every two voxels, takes the step of its nearest particle within
//! the band's width; trilinear between nodes; only the voxels near the
//! stretched surface are traced, the rest given the side of their cells'
//! traced corners), the start level set is sampled once where each trace
//! ends, and the traced voxels are renormalised into a narrow band once. A
//! level set composed with a back-trace is a valid solid, so where the
//! motion reverses sharply and lagging parts run into each other they merge
//! instead of turning inside out. On a translating sphere stretched to
//! twice its volume the result is within 1% of the exact volume and its back
//! pole within 0.15 voxel of the exact lag (`tests/elastic.rs`). The voxels
//! traced (the band dilated along the particles' lag paths) are counted
//! before any is allocated and held to `max_voxels`. The sub-stepped
//! advection it replaced (every sub-step advecting and renormalising the
//! whole band) is kept as its test twin (`substep.rs`).
//!
//! A mesh sequence's points are followed only where its frames correspond
//! (the same vertices and triangles over the whole lag window,
//! [`crate::scene::Scene::counterpart`]); elsewhere the plan is refused,
//! naming the runs that differ.

mod nearest;
#[cfg(test)]
mod points;
#[cfg(test)]
mod substep;
mod trace;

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
    /// Sub-steps of the back-traced characteristics (each at most two
    /// voxels; 0 when nothing moves).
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
    /// Stretches `ls` in one pass (see `trace::stretch`), tracing at most
    /// `max_voxels` voxels with the band.
    ///
    /// # Errors
    /// More voxels to trace than `max_voxels`, cancellation, or an OpenVDB
    /// failure.
    pub fn apply(
        &self,
        ls: &mut LevelSet,
        max_voxels: u64,
        progress: &Progress,
    ) -> Result<ElasticReport> {
        let (steps, max_lag_mm) = trace::stretch(
            ls,
            &self.particles,
            &self.trajectories,
            max_voxels,
            progress,
        )?;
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

/// The longest move of a stretch's sub-step (voxels): the surface stays
/// inside the band where the field is defined.
const STEP: f32 = 2.0;

/// How both stretches (the one pass and its sub-stepped twin) cut the lag
/// of `particles` over `ls`'s voxels.
struct Cut {
    /// The largest lag displacement (mm).
    max_lag: f32,
    /// Sub-steps of at most [`STEP`] voxels, and the reach of a particle's
    /// velocity (a band's width and a voxel, mm); `None` when the lag moves
    /// nothing by a twentieth of a voxel.
    steps: Option<(usize, f32)>,
}

impl Cut {
    fn of(ls: &LevelSet, particles: &Particles, traj: &Trajectories) -> Self {
        let voxel = ls.voxel_size() as f32;
        let max_lag = particles.max_lag(traj);
        let steps = if particles.lag.is_empty() || max_lag < 0.05 * voxel {
            None
        } else {
            let steps = ((max_lag / (STEP * voxel)).ceil() as usize).clamp(1, 400);
            Some((steps, (ls.half_width() + 1.0) * voxel))
        };
        Self { max_lag, steps }
    }
}
