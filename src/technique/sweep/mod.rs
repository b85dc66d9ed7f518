//! Photodynamism: the continuous sweep. Every point the scene's solids
//! occupy at any instant of the range, not only at sample times (Bragaglia's
//! trace of the whole movement, beside the snapshots' chronophotography).
//!
//! **How.** The range is cut at every key time, then halved until, over each
//! interval, no vertex strays from the straight line between its two ends by
//! more than `tolerance` voxels (checked at a quarter, half and three
//! quarters of the interval). Between two samples every vertex then moves,
//! to within that tolerance, linearly, and the swept solid of that linear
//! motion is built exactly, as closed meshes the compositor rasterises by
//! winding number:
//!
//! - a triangle that faces away from its motion throughout (its normal
//!   against every vertex's velocity, tested on the Bernstein coefficients
//!   of the quadratic `v · n(s)`, so for the whole interval) sweeps only
//!   space the solid at the interval's start already holds: left out;
//! - the triangles that face their motion throughout are swept as one
//!   extrusion from their start to their end position (the region at both
//!   ends and walls along its border): its winding number is the number of
//!   those triangles that pass over a point, never negative. Over a run of
//!   intervals the extrusions chain: where the region goes on from one
//!   interval into the next, the end of one and the start of the other are
//!   the same triangles facing both ways and cancel;
//! - each remaining triangle (the contour, turning between facing and
//!   not) is replaced by the convex hull of its six corners, which holds
//!   everything it passes through when its corners move linearly.
//!
//! The solid at the start and the sweep of the facing triangles together
//! hold the whole swept volume (a point reached during the interval is
//! entered through a facing part of the surface), and the solid at an
//! interval's end lies in them, so only the solid at the start of each run
//! of intervals (after a jump) is rasterised. The result has no gap
//! however fast the motion, with the sampling needed only for the curvature
//! of the paths: far fewer samples than half a voxel apart along the
//! fastest path would take (the report's `samples` says how many;
//! `cargo bench --bench sweep` times the sweep against the snapshot).
//! Keys of STEP interpolation are jumps: the solid is taken on both sides
//! of one, never swept across it; so is the start of a mesh sequence's
//! run (where the frames stop corresponding), and a part is sampled and
//! swept only where it exists. Parts that are open (shells) are swept as
//! convex hulls of their moving triangles, dilated by half the shell, with
//! their shells at every sample (for the triangles that hardly move).
//!
//! Limits: the sweep is of the linear motion between samples, so it differs
//! from the true one by at most `tolerance` voxels; a self-intersecting
//! skin sweeps what its winding number says.

mod hull;
pub mod taper;

use std::collections::HashMap;

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::{Input, Plan, SolidTime, Stamp, StampReport, TimeRange, pose};
use crate::compose::Solid;
use crate::error::{Error, Result};
use crate::frame::Frame;
use crate::scene::Interpolation;

pub use hull::convex_hull;
pub use taper::TaperTo;

/// Settings of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Settings {
    /// How far (voxels) the motion between two samples may stray from a
    /// straight line.
    pub tolerance: f32,
    /// Refuse more samples than this.
    pub max_samples: usize,
    /// The oldest solid is offset inward by this (mm), the others by their
    /// share of it by age ([`taper`]); 0 for none.
    pub taper: f32,
    /// Which end of the trace is thin.
    pub taper_to: TaperTo,
}

impl Settings {
    /// The defaults, as a constant (the command line shows them).
    pub const DEFAULT: Self = Self {
        tolerance: 0.5,
        max_samples: 10_000,
        taper: 0.0,
        taper_to: TaperTo::Start,
    };

    /// Checks the settings before any work.
    ///
    /// # Errors
    /// A tolerance that is not positive, or no samples allowed.
    pub fn validate(&self) -> Result<()> {
        use crate::sculpt::schema::check;
        check("sweep_tolerance", self.tolerance)?;
        check("taper", self.taper)?;
        check("max_copies", self.max_samples)
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// What the sweep did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SweepReport {
    /// Sample times used (the scene is posed at each).
    pub samples: usize,
    /// Intervals swept between them.
    pub intervals: usize,
    /// Intervals not swept because the motion jumps there (STEP keys).
    pub jumps: usize,
    /// The tolerance used (mm).
    pub tolerance_mm: f32,
    /// The fastest point's speed (print mm per second, over an interval).
    pub fastest_mm_per_s: f32,
    /// The part it belongs to.
    pub fastest_part: String,
    /// When (s, the middle of its interval).
    pub fastest_at_s: f32,
    /// Triangle sweeps by kind, over all intervals: swept as facing regions,
    /// as convex hulls, left out (facing away or still).
    pub facing: usize,
    /// As above: convex hulls of contour triangles.
    pub hulls: usize,
    /// As above: left out.
    pub left_out: usize,
    /// The taper asked for (mm).
    pub taper_mm: f32,
    /// Vertex poses whose taper the printable wall limited.
    pub taper_clamped: usize,
}

/// Every part posed at one time (world space; solid points).
type Posed = Vec<Vec<Vec3>>;

/// The plan: every part at every sample time (stamps, so bridging follows
/// them), and for every part and interval its swept solid.
///
/// # Errors
/// More samples than `max_samples`, or non-finite posed geometry.
pub fn plan(settings: &Settings, input: &Input) -> Result<Plan> {
    settings.validate()?;
    let t0 = std::time::Instant::now();
    let scene = input.scene;
    let probe = pose::pose_stamps(input, &pose::probe_stamps(input, 32));
    let scale = Frame::fit_points(probe.iter().flatten().copied(), input.size)?.scale;
    drop(probe);
    let tol_mm = settings.tolerance * input.voxel as f32;
    let sampling = sample_times(input, f64::from(tol_mm / scale), settings.max_samples)?;
    let stepping = t0.elapsed().as_secs_f64();
    let times = &sampling.times;
    let parts = scene.parts.len();
    let Posing {
        present,
        stamps,
        stamp_reports,
        frame,
        mut samples,
        open,
    } = posing(input, &sampling)?;
    let tapered = taper_samples(settings, input, times, &open, &mut samples);
    let mut report = SweepReport {
        samples: times.len(),
        intervals: 0,
        jumps: sampling.jumps.iter().filter(|j| **j).count(),
        tolerance_mm: tol_mm,
        fastest_mm_per_s: 0.0,
        fastest_part: String::new(),
        fastest_at_s: input.range.from,
        facing: 0,
        hulls: 0,
        left_out: 0,
        taper_mm: settings.taper,
        taper_clamped: tapered.clamped,
    };
    let jobs: Vec<(usize, usize)> = (0..times.len().saturating_sub(1))
        .filter(|&i| !sampling.jumps[i])
        .flat_map(|i| (0..parts).map(move |p| (i, p)))
        .filter(|&(i, p)| present[i * parts + p] && present[(i + 1) * parts + p])
        .collect();
    report.intervals = jobs.chunk_by(|a, b| a.0 == b.0).count();
    let swept = sweep_intervals(&jobs, &samples, &open, tol_mm);
    report.tally(input, times, &jobs, &swept);
    let runs = Runs {
        input,
        times,
        jumps: &sampling.jumps,
        samples: &samples,
        open: &open,
        by_job: jobs.iter().copied().zip(swept.iter()).collect(),
        shell_radius: (input.shell * 0.5).max(input.voxel as f32),
    };
    let gathered = runs.gather();
    let warnings = plan_warnings(settings, input, &tapered, &open, &sampling);
    Ok(Plan {
        solids: gathered.solids,
        stamp_reports,
        blend_groups: gathered.groups,
        sequences: None,
        bridge_along_motion: true,
        stepping,
        stamps,
        band_area: Some(gathered.band_area),
        times: gathered.times,
        sweep: Some(report),
        warnings,
        ..Plan::new(frame)
    })
}

/// The empty sample of a part where it does not exist.
fn nothing() -> Solid {
    Solid {
        points: Vec::new(),
        triangles: Vec::new(),
        closed: true,
        rounding: 0.0,
        swept: false,
    }
}

/// The samples as solids in the print frame fitted to them all.
struct Posing {
    /// Per sample and part (sample by sample): whether the part exists then.
    present: Vec<bool>,
    /// The parts that exist at each sample, as stamps.
    stamps: Vec<Stamp>,
    stamp_reports: Vec<StampReport>,
    frame: Frame,
    /// Every part's solid at every sample (empty where it does not exist).
    samples: Vec<Solid>,
    /// Per part, whether it is open (swept as dilated hulls).
    open: Vec<bool>,
}

/// Every part at every sample, but where it does not exist (a mesh
/// sequence's runs): there its sample is empty and it is not swept.
fn posing(input: &Input, sampling: &Sampling) -> Result<Posing> {
    let (scene, times) = (input.scene, &sampling.times);
    let parts = scene.parts.len();
    let present: Vec<bool> = times
        .iter()
        .flat_map(|&t| (0..parts).map(move |p| scene.present(p, t)))
        .collect();
    let stamps: Vec<Stamp> = times
        .iter()
        .flat_map(|&time| (0..parts).map(move |part| Stamp { part, time }))
        .zip(&present)
        .filter_map(|(st, &here)| here.then_some(st))
        .collect();
    let posed: Vec<Vec<Vec3>> = times
        .iter()
        .flat_map(|t| sampling.poses[&t.to_bits()].iter().cloned())
        .zip(&present)
        .filter_map(|(pts, &here)| here.then_some(pts))
        .collect();
    let frame = Frame::fit_points(posed.iter().flatten().copied(), input.size)?;
    let (kept, stamp_reports) = pose::solids_from_posed(input, &stamps, &posed, &frame);
    let mut kept = kept.into_iter();
    let samples: Vec<Solid> = present
        .iter()
        .map(|&here| if here { kept.next() } else { None }.unwrap_or_else(nothing))
        .collect();
    let open: Vec<bool> = (0..parts)
        .map(|p| {
            let first = (0..times.len()).find(|&i| present[i * parts + p]);
            input.shell_part[p]
                || first.is_some_and(|i| samples[i * parts + p].is_sheet(input.voxel))
        })
        .collect();
    Ok(Posing {
        present,
        stamps,
        stamp_reports,
        frame,
        samples,
        open,
    })
}

/// Each (interval, part) of `jobs` swept, in parallel, between its two
/// samples (`samples` sample by sample, each every part's solid).
fn sweep_intervals(
    jobs: &[(usize, usize)],
    samples: &[Solid],
    open: &[bool],
    tol_mm: f32,
) -> Vec<Swept> {
    let parts = open.len();
    jobs.par_iter()
        .map(|&(i, p)| {
            let (a, b) = (&samples[i * parts + p], &samples[(i + 1) * parts + p]);
            // Closed parts keep only the solid at a run's start: every
            // triangle that moves is swept, however slowly, or slow drifts
            // over many intervals would be lost.
            sweep_interval(a, b, open[p], if open[p] { tol_mm } else { 0.0 })
        })
        .collect()
}

impl SweepReport {
    /// Adds the swept intervals `jobs` (interval, part) to the report: the
    /// fastest point and the triangles by kind.
    fn tally(&mut self, input: &Input, times: &[f32], jobs: &[(usize, usize)], swept: &[Swept]) {
        for (&(i, p), s) in jobs.iter().zip(swept) {
            let speed = s.displacement / (times[i + 1] - times[i]);
            if speed > self.fastest_mm_per_s {
                self.fastest_mm_per_s = speed;
                self.fastest_part = input.scene.parts[p].name.clone();
                self.fastest_at_s = 0.5 * (times[i] + times[i + 1]);
            }
            self.facing += s.facing;
            self.hulls += s.hulls;
            self.left_out += s.left_out;
        }
    }
}

/// The samples and the swept intervals, to be gathered run by run.
struct Runs<'a> {
    input: &'a Input<'a>,
    times: &'a [f32],
    /// Per interval, whether the motion jumps there.
    jumps: &'a [bool],
    /// Every part's solid at every sample, sample by sample.
    samples: &'a [Solid],
    /// Per part, whether it is open (swept as dilated hulls).
    open: &'a [bool],
    /// Each swept (interval, part).
    by_job: HashMap<(usize, usize), &'a Swept>,
    shell_radius: f32,
}

/// The plan's solids, each with its blend group (its part) and its time.
struct Gathered {
    solids: Vec<Solid>,
    groups: Vec<Vec<usize>>,
    band_area: f64,
    times: Vec<SolidTime>,
}

impl Gathered {
    fn push(&mut self, part: usize, solid: Solid, time: SolidTime) {
        self.groups[part].push(self.solids.len());
        self.solids.push(solid);
        self.times.push(time);
    }
}

impl Runs<'_> {
    /// Runs of intervals with no jump: per part, the solid at the run's
    /// start, and one swept solid for the whole run.
    fn gather(&self) -> Gathered {
        let (times, jumps) = (self.times, self.jumps);
        let mut out = Gathered {
            solids: Vec::new(),
            groups: vec![Vec::new(); self.open.len()],
            band_area: 0.0,
            times: Vec::new(),
        };
        let is_break = |t: f32| self.input.breaks.contains(&t);
        let mut first = 0;
        while first < times.len() {
            let mut last = first;
            while last + 1 < times.len() && !jumps[last] {
                last += 1;
                if is_break(times[last]) {
                    break;
                }
            }
            for p in 0..self.open.len() {
                self.part_run(p, first, last, &mut out);
            }
            // A run that ends at a band's boundary is followed by one that
            // starts there; one that ends at a jump, by the sample after it.
            first = if last > first && last + 1 < times.len() && !jumps[last] {
                last
            } else {
                last + 1
            };
        }
        out
    }

    /// Part `p`'s solids for the run of samples `first..=last`.
    fn part_run(&self, p: usize, first: usize, last: usize, out: &mut Gathered) {
        let (parts, open, samples, times) =
            (self.open.len(), self.open[p], self.samples, self.times);
        if samples[first * parts + p].points.is_empty() {
            // Not there over this run (a mesh sequence's other frames).
            return;
        }
        // Open parts keep every sample: their hulls are dilated, but the
        // triangles that stay still are the samples' shells.
        let keep: Vec<usize> = if open {
            (first..=last).collect()
        } else {
            vec![first]
        };
        for i in keep {
            let solid = samples[i * parts + p].clone();
            out.band_area += solid.area();
            out.push(p, solid, SolidTime::At(times[i]));
        }
        if last > first {
            let run: Vec<&Swept> = (first..last).map(|i| self.by_job[&(i, p)]).collect();
            let run_samples: Vec<&Solid> =
                (first..=last).map(|i| &samples[i * parts + p]).collect();
            let solid = Solid {
                rounding: if open { self.shell_radius } else { 0.0 },
                ..join_run(&run_samples, &run)
            };
            out.band_area += run.iter().map(|s| s.band_area).sum::<f64>();
            if !solid.triangles.is_empty() {
                let n = samples[first * parts + p].points.len() / 3;
                let at = (first..=last)
                    .flat_map(|i| std::iter::repeat_n(times[i], n))
                    .collect();
                out.push(p, solid, SolidTime::Points(at));
            }
        }
    }
}

/// The plan's warnings: a clamped taper, a taper open parts ignore, jumps
/// no key explains.
fn plan_warnings(
    settings: &Settings,
    input: &Input,
    tapered: &taper::Tapered,
    open: &[bool],
    sampling: &Sampling,
) -> Vec<String> {
    let mut warnings = Vec::new();
    if tapered.clamped > 0 {
        warnings.push(format!(
            "`taper` {} mm clamped to keep walls of `min_wall` {} mm ({} vertex poses, up to {:.2} mm less)",
            settings.taper, input.min_wall, tapered.clamped, tapered.shortfall
        ));
    }
    if open.iter().any(|o| *o) && settings.taper > 0.0 {
        warnings.push("`taper` leaves open parts (shells) as they are".into());
    }
    if sampling.discontinuities > 0 {
        warnings.push(format!(
            "the motion jumps {} time(s) where no key says so: not swept across",
            sampling.discontinuities
        ));
    }
    warnings
}

/// Offsets every closed part's solid at every sample inward by the taper
/// times its age ([`taper`]), in parallel.
fn taper_samples(
    settings: &Settings,
    input: &Input,
    times: &[f32],
    open: &[bool],
    samples: &mut [Solid],
) -> taper::Tapered {
    let TimeRange { from, to } = input.range;
    if settings.taper <= 0.0 || to <= from {
        return taper::Tapered::default();
    }
    let parts = open.len();
    let results: Vec<taper::Tapered> = samples
        .par_iter_mut()
        .enumerate()
        .filter(|(k, s)| !open[k % parts] && !s.points.is_empty())
        .map(|(k, s)| {
            let t = times[k / parts];
            let age = match settings.taper_to {
                TaperTo::Start => (to - t) / (to - from),
                TaperTo::End => (t - from) / (to - from),
            };
            taper::offset_inward(
                s,
                f64::from(settings.taper * age),
                f64::from(input.min_wall),
            )
        })
        .collect();
    results
        .iter()
        .fold(taper::Tapered::default(), |a, b| taper::Tapered {
            clamped: a.clamped + b.clamped,
            shortfall: a.shortfall.max(b.shortfall),
        })
}

/// The sample times and the scene posed at each.
struct Sampling {
    /// Sorted, distinct.
    times: Vec<f32>,
    /// For each interval `times[i]..times[i + 1]`: the motion jumps there.
    jumps: Vec<bool>,
    /// Intervals found to jump with no STEP key.
    discontinuities: usize,
    /// Every part posed at each time, by the time's bits.
    poses: HashMap<u32, Posed>,
}

/// Times cut at every key and halved until the motion over each interval is
/// straight to within `tol` (world units): see the module's doc.
fn sample_times(input: &Input, tol: f64, max_samples: usize) -> Result<Sampling> {
    let TimeRange { to, .. } = input.range;
    let (breaks, step_keys) = breaks_and_steps(input);
    let is_jump = |a: f32, b: f32| {
        b == f32::from_bits(a.to_bits() + 1)
            && step_keys.binary_search_by(|k| k.total_cmp(&b)).is_ok()
    };
    let mut poses: HashMap<u32, Posed> = breaks
        .par_iter()
        .map(|&t| (t.to_bits(), pose_at(input, t)))
        .collect();
    let mut done: Vec<(f32, f32, bool)> = Vec::new();
    let mut pending: Vec<(f32, f32)> = Vec::new();
    for w in breaks.windows(2) {
        if is_jump(w[0], w[1]) {
            done.push((w[0], w[1], true));
        } else {
            pending.push((w[0], w[1]));
        }
    }
    let discontinuities = halve(input, tol, max_samples, pending, &mut done, &mut poses)?;
    done.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut times: Vec<f32> = done.iter().map(|d| d.0).collect();
    times.push(to);
    times.dedup();
    let jumps = done.iter().map(|d| d.2).collect();
    poses.retain(|t, _| {
        times
            .binary_search_by(|x| x.total_cmp(&f32::from_bits(*t)))
            .is_ok()
    });
    Ok(Sampling {
        times,
        jumps,
        discontinuities,
        poses,
    })
}

/// Every part posed at time `t`.
fn pose_at(input: &Input, t: f32) -> Posed {
    let scene = input.scene;
    let pose = scene.pose(input.clip, t);
    (0..scene.parts.len())
        .map(|p| {
            if scene.present(p, t) {
                scene.posed_points(p, &pose)
            } else {
                Vec::new()
            }
        })
        .collect()
}

/// The times the range is first cut at (its ends, the bands' boundaries,
/// every key inside it and the float before each STEP key), sorted and
/// distinct, and the STEP keys, sorted.
fn breaks_and_steps(input: &Input) -> (Vec<f32>, Vec<f32>) {
    let TimeRange { from, to } = input.range;
    let mut breaks = vec![from, to];
    breaks.extend(input.breaks.iter().filter(|&&t| t > from && t < to));
    let mut step_keys = Vec::new();
    if let Some(clip) = input.clip.and_then(|c| input.scene.clips.get(c)) {
        for ch in &clip.channels {
            for &t in &ch.times {
                if t > from && t < to {
                    breaks.push(t);
                }
                if ch.interpolation == Interpolation::Step && t > from && t <= to {
                    step_keys.push(t);
                }
            }
        }
    }
    // A mesh sequence's run starts at its span: a jump, as at a STEP key.
    for p in &input.scene.parts {
        if let Some(span) = &p.span
            && span.from > from
            && span.from <= to
        {
            breaks.push(span.from);
            step_keys.push(span.from);
        }
    }
    // A STEP key holds the old value until its time: the interval from the
    // float just before it is the jump.
    for &t in &step_keys {
        let before = f32::from_bits(t.to_bits() - 1);
        if before > from {
            breaks.push(before);
        }
    }
    breaks.sort_by(f32::total_cmp);
    breaks.dedup();
    step_keys.sort_by(f32::total_cmp);
    (breaks, step_keys)
}

/// Halves the `pending` intervals until the motion over each is straight
/// to within `tol`, posing the scene at each new time into `poses`, and
/// moves them to `done` (with whether the motion jumps there); returns how
/// many jump with no key (too short to halve and still not straight).
///
/// # Errors
/// More than `max_samples` samples.
fn halve(
    input: &Input,
    tol: f64,
    max_samples: usize,
    mut pending: Vec<(f32, f32)>,
    done: &mut Vec<(f32, f32, bool)>,
    poses: &mut HashMap<u32, Posed>,
) -> Result<usize> {
    let TimeRange { from, to } = input.range;
    let min_dt = ((to - from) * 1e-6).max(1e-6);
    let mut discontinuities = 0;
    while !pending.is_empty() {
        if done.len() + pending.len() + 1 > max_samples {
            return Err(Error::max_copies(
                "following the motion within {sweep_tolerance} needs more samples",
                max_samples,
                "raise {max_copies} or {sweep_tolerance}",
            ));
        }
        let probes: Vec<[Posed; 3]> = pending
            .par_iter()
            .map(|&(a, b)| [0.25, 0.5, 0.75].map(|u| pose_at(input, a + (b - a) * u)))
            .collect();
        let mut next = Vec::new();
        for ((a, b), mid) in pending.drain(..).zip(probes) {
            let (pa, pb) = (&poses[&a.to_bits()], &poses[&b.to_bits()]);
            let straight = [0.25, 0.5, 0.75]
                .iter()
                .zip(&mid)
                .all(|(&u, pm)| deviation(pa, pb, pm, u) <= tol);
            let m = a + (b - a) * 0.5;
            if straight {
                done.push((a, b, false));
            } else if b - a <= min_dt || m <= a || m >= b {
                discontinuities += 1;
                done.push((a, b, true));
            } else {
                let [_, pm, _] = mid;
                poses.insert(m.to_bits(), pm);
                next.extend([(a, m), (m, b)]);
            }
        }
        pending = next;
    }
    Ok(discontinuities)
}

/// The farthest any point of `mid` (the pose at fraction `u` of the
/// interval) lies from the straight line between `a` and `b`.
fn deviation(a: &Posed, b: &Posed, mid: &Posed, u: f32) -> f64 {
    a.iter()
        .zip(b)
        .zip(mid)
        .flat_map(|((pa, pb), pm)| {
            pa.iter()
                .zip(pb)
                .zip(pm)
                .map(move |((x, y), z)| f64::from(z.distance(x.lerp(*y, u))))
        })
        .fold(0.0, f64::max)
}

/// One part's sweep over one interval.
struct Swept {
    /// Walls and hulls (corners `0..n` at the start, `n..2n` at the end).
    triangles: Vec<u32>,
    /// Which triangles face their motion throughout (the region whose ends
    /// [`join_run`] caps).
    facing_set: Vec<bool>,
    /// The farthest any vertex moved (mm).
    displacement: f32,
    facing: usize,
    hulls: usize,
    left_out: usize,
    /// Area (mm²) of what may reach the sweep's surface: hulls and walls.
    band_area: f64,
}

/// The swept solid of `a` moving linearly to `b` (one part's solid at two
/// samples, print frame): see the module's doc. Triangles whose corners
/// move at most `still` mm are left to the samples; an `open` part's
/// moving triangles are all hulls (it has no inside to face from).
fn sweep_interval(a: &Solid, b: &Solid, open: bool, still: f32) -> Swept {
    let n = a.points.len() / 3;
    let p0: Vec<DVec3> = (0..n as u32).map(|i| a.point(i)).collect();
    let p1: Vec<DVec3> = (0..n as u32).map(|i| b.point(i)).collect();
    let mut out = Swept {
        triangles: Vec::new(),
        facing_set: vec![false; a.triangles.len() / 3],
        displacement: 0.0,
        facing: 0,
        hulls: 0,
        left_out: 0,
        band_area: 0.0,
    };
    let n32 = n as u32;
    let mut facing: Vec<[u32; 3]> = Vec::new();
    let mut tris = Vec::new();
    for (k, t) in a.triangles.chunks_exact(3).enumerate() {
        let t = [t[0], t[1], t[2]];
        let v = t.map(|i| p1[i as usize] - p0[i as usize]);
        let moved = v.iter().map(|d| d.length()).fold(0.0, f64::max);
        out.displacement = out.displacement.max(moved as f32);
        if moved <= f64::from(still) {
            out.left_out += 1;
            continue;
        }
        let facing_here = if open { None } else { facing_of(t, &p0, &v) };
        match facing_here {
            Some(true) => {
                out.facing_set[k] = true;
                facing.push(t);
                out.facing += 1;
            }
            Some(false) => out.left_out += 1,
            None => {
                out.hulls += 1;
                let six: [DVec3; 6] = [0, 1, 2, 3, 4, 5].map(|k| {
                    let i = t[k % 3] as usize;
                    if k < 3 { p0[i] } else { p1[i] }
                });
                let corner = |k: usize| t[k % 3] + if k < 3 { 0 } else { n32 };
                let faces = hull::convex_hull(&six).or_else(|| {
                    // Flat: an open part still needs its faces (it is dilated).
                    open.then(prism_faces)
                });
                let faces = faces.unwrap_or_else(|| hull::tetrahedra(&six));
                for f in faces {
                    out.band_area += tri_area(six[f[0]], six[f[1]], six[f[2]]);
                    tris.extend(f.map(corner));
                }
            }
        }
    }
    // The facing region's walls along its border (edges whose reverse is
    // not a facing edge; counted, so that even a non-manifold region stays
    // closed); its ends are capped by [`join_run`].
    let mut count: HashMap<(u32, u32), i32> = HashMap::new();
    for t in &facing {
        for (u, w) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *count.entry((u, w)).or_default() += 1;
            *count.entry((w, u)).or_default() -= 1;
        }
    }
    let mut border: Vec<((u32, u32), i32)> = count.into_iter().filter(|e| e.1 > 0).collect();
    border.sort_unstable();
    for ((u, w), k) in border {
        for _ in 0..k {
            tris.extend([u, w, w + n32, u, w + n32, u + n32]);
            let (a0, b0, b1, a1) = (
                p0[u as usize],
                p0[w as usize],
                p1[w as usize],
                p1[u as usize],
            );
            out.band_area += tri_area(a0, b0, b1) + tri_area(a0, b1, a1);
        }
    }
    out.triangles = tris;
    out
}

/// One part's swept solid over a run of intervals (`samples` one more than
/// `run`): every interval's walls and hulls, and the facing regions capped
/// where they begin and end. Where one interval's region goes on into the
/// next, its end and the next one's start are the same triangles facing
/// both ways, and cancel: only the triangles that enter or leave the
/// facing region at a sample are capped there.
fn join_run(samples: &[&Solid], run: &[&Swept]) -> Solid {
    let n = (samples[0].points.len() / 3) as u32;
    let mut tris: Vec<u32> = Vec::new();
    for (i, s) in run.iter().enumerate() {
        let base = i as u32 * n;
        tris.extend(s.triangles.iter().map(|&v| v + base));
    }
    let faces = &samples[0].triangles;
    for j in 0..samples.len() {
        let before = j.checked_sub(1).map(|i| &run[i].facing_set);
        let after = run.get(j).map(|s| &s.facing_set);
        let base = j as u32 * n;
        for (k, t) in faces.chunks_exact(3).enumerate() {
            let ends = before.is_some_and(|f| f[k]);
            let starts = after.is_some_and(|f| f[k]);
            if ends && !starts {
                tris.extend([t[0] + base, t[1] + base, t[2] + base]);
            } else if starts && !ends {
                tris.extend([t[0] + base, t[2] + base, t[1] + base]);
            }
        }
    }
    Solid {
        points: samples
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .collect(),
        triangles: tris,
        closed: true,
        swept: true,
        ..Solid::default()
    }
}

/// The closed prism over a triangle at two times (corners 0-2, then 3-5):
/// bottom, top and three walls, for an open part's flat sweep.
fn prism_faces() -> Vec<[usize; 3]> {
    vec![
        [0, 2, 1],
        [3, 4, 5],
        [0, 1, 4],
        [0, 4, 3],
        [1, 2, 5],
        [1, 5, 4],
        [2, 0, 3],
        [2, 3, 5],
    ]
}

/// Whether triangle `t` faces its motion (corners at `p0`, moving by `v`)
/// throughout the interval (`Some(true)`), faces away throughout
/// (`Some(false)`), or turns (`None`). `v_i · n(s)` is quadratic in s; the
/// signs of its Bernstein coefficients bound it on the whole interval.
fn facing_of(t: [u32; 3], p0: &[DVec3], v: &[DVec3; 3]) -> Option<bool> {
    let c = t.map(|i| p0[i as usize]);
    let normal = |s: f64| {
        let q = [0, 1, 2].map(|k| c[k] + v[k] * s);
        (q[1] - q[0]).cross(q[2] - q[0])
    };
    let (n0, nm, n1) = (normal(0.0), normal(0.5), normal(1.0));
    let scale = n0.length().max(n1.length()) * v.iter().map(|d| d.length()).fold(0.0, f64::max);
    let eps = 1e-9 * scale;
    let (mut pos, mut neg) = (true, true);
    for d in v {
        let (f0, fm, f1) = (d.dot(n0), d.dot(nm), d.dot(n1));
        for b in [f0, 2.0 * fm - 0.5 * (f0 + f1), f1] {
            pos &= b > eps;
            neg &= b < -eps;
        }
    }
    if pos {
        Some(true)
    } else if neg {
        Some(false)
    } else {
        None
    }
}

fn tri_area(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    0.5 * (b - a).cross(c - a).length()
}
