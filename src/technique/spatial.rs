//! Spatial motion snapshot: copies at equal *distances* along each part's own
//! path, not at equal times — the thesis's object-space method.
//!
//! Each part's centre (the mean of its posed vertices, in print millimetres)
//! is sampled densely over the range; the arc length of that polyline gives,
//! by bracketing and bisection on the exact pose, the time at which the centre
//! has travelled each multiple of the spacing. Pauses add no copies, reversals
//! keep counting distance, and the end of the range gets a last copy (which may
//! be closer than the spacing). A mesh sequence's runs are one track
//! ([`crate::scene::Scene::tracks`]): its path is the centre of the run
//! that exists at each time, so it follows the motion of the points where
//! frames correspond and jumps with the frame's centre where they do not.
//! Limits: the distance between samples is a chord, so on a path that
//! curves sharply within 1/`samples_per_second` seconds the spacing is
//! measured along the chord.

use glam::Vec3;

use super::{Input, Plan, Stamp, TimeRange, pose};
use crate::error::{Error, Result, Rule};
use crate::frame::Frame;

/// How far apart copies are.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    /// Millimetres along the path (print frame).
    Mm(f32),
    /// A multiple of the part's bounding-box diagonal at its first pose, so
    /// small parts get more frequent copies than large ones.
    Relative(f32),
}

/// Settings of the spatial snapshot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Settings {
    /// Spacing of copies.
    pub spacing: Spacing,
    /// Refuse more copies than this (all parts together).
    pub max_copies: usize,
    /// Path samples per second of animation (at least 64 in all).
    pub samples_per_second: f32,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            spacing: Spacing::Relative(0.5),
            max_copies: 10_000,
            samples_per_second: 240.0,
        }
    }
}

/// One part's path, as reported.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PathReport {
    /// Part index.
    pub part: usize,
    /// Spacing used (mm).
    pub spacing_mm: f32,
    /// Path length over the range (mm).
    pub length_mm: f32,
    /// Copies placed.
    pub copies: usize,
}

impl Settings {
    /// Checks the settings before any work.
    ///
    /// # Errors
    /// A spacing that is not positive.
    pub fn validate(&self) -> Result<()> {
        match self.spacing {
            Spacing::Mm(v) => crate::sculpt::schema::check("spacing", v),
            Spacing::Relative(v) => crate::sculpt::schema::check("spacing_rel", v),
        }?;
        crate::sculpt::schema::check("max_copies", self.max_copies)
    }
}

/// The plan: the frame fitted to the whole swept motion first (spacing is in
/// its millimetres), then each part's stamps at equal distances along its
/// centre's path; a blend group and a differentiation sequence of its own
/// copies per part.
///
/// # Errors
/// As [`stamps`], or non-finite posed geometry.
pub fn plan(settings: &Settings, input: &Input) -> Result<Plan> {
    let t0 = std::time::Instant::now();
    refuse_early(settings, input)?;
    let r = input.range;
    let n = ((r.to - r.from) * 60.0).ceil().clamp(1.0, 2000.0) as usize;
    let probe = pose::pose_stamps(input, &pose::probe_stamps(input, n));
    let frame = Frame::fit_points(probe.iter().flatten().copied(), input.size)?;
    drop(probe);
    let scene = input.scene;
    let tracks = scene.tracks();
    let centre_of = |pts: &[Vec3], part: usize| {
        let n = scene.meshes[scene.parts[part].mesh].positions.len();
        pts[..n].iter().map(|&p| frame.apply(p)).sum::<Vec3>() / n as f32
    };
    // A track's part at a time: a mesh sequence's run that exists then.
    let part_at = |track: usize, t: f32| {
        scene
            .present_in(&tracks[track], t)
            .unwrap_or(tracks[track][0])
    };
    let centres = |t: f32| -> Vec<Vec3> {
        let pose = scene.pose(input.clip, t);
        (0..tracks.len())
            .map(|k| {
                let part = part_at(k, t);
                centre_of(&scene.posed_points(part, &pose), part)
            })
            .collect()
    };
    let centre = |track: usize, t: f32| {
        let part = part_at(track, t);
        centre_of(&scene.posed_points(part, &scene.pose(input.clip, t)), part)
    };
    let diagonal = |track: usize| {
        let part = part_at(track, r.from);
        let (a, b) =
            crate::frame::bounds_of(pose::surface(input, &frame, part, r.from).into_iter());
        a.distance(b)
    };
    let paths = Paths {
        parts: tracks.len(),
        centres: &centres,
        centre: &centre,
        diagonal: &diagonal,
    };
    let (mut stamps, mut reports) = stamps(settings, r, &paths)?;
    for st in &mut stamps {
        st.part = part_at(st.part, st.time);
    }
    for rep in &mut reports {
        rep.part = tracks[rep.part][0];
    }
    let stepping = t0.elapsed().as_secs_f64();
    let posed = pose::pose_stamps(input, &stamps);
    let (solids, stamp_reports) = pose::solids_from_posed(input, &stamps, &posed, &frame);
    let per_part: Vec<Vec<Vec<usize>>> = tracks
        .iter()
        .map(|track| {
            (0..stamps.len())
                .filter(|&i| track.contains(&stamps[i].part))
                .map(|i| vec![i])
                .collect()
        })
        .collect();
    Ok(Plan {
        solids,
        stamp_reports,
        blend_groups: (0..stamps.len()).map(|i| vec![i]).collect(),
        sequences: Some(per_part),
        bridge_along_motion: true,
        paths: reports,
        stepping,
        stamps,
        ..Plan::new(frame)
    })
}

/// Refuses, from 16 chords of every part's path, a job whose copies will
/// pass `max_copies` before anything expensive is sampled. With a relative
/// spacing the count does not depend on the print frame, and a polyline
/// through points of a path is never longer than the path, so a job that
/// fits is never refused here.
fn refuse_early(settings: &Settings, input: &Input) -> Result<()> {
    let Spacing::Relative(f) = settings.spacing else {
        return Ok(());
    };
    let (scene, r) = (input.scene, input.range);
    let tracks = scene.tracks();
    let n = tracks.len();
    let part_at = |k: usize, t: f32| scene.present_in(&tracks[k], t).unwrap_or(tracks[k][0]);
    let centre = |pts: &[Vec3], part: usize| {
        let m = scene.meshes[scene.parts[part].mesh].positions.len();
        pts[..m].iter().copied().sum::<Vec3>() / m as f32
    };
    let mut length = vec![0.0f64; n];
    let mut prev: Option<Vec<Vec3>> = None;
    let mut diagonal = vec![0.0f32; n];
    for k in 0..=16 {
        let t = r.from + (r.to - r.from) * k as f32 / 16.0;
        let pose = scene.pose(input.clip, t);
        let parts: Vec<usize> = (0..n).map(|k| part_at(k, t)).collect();
        let posed: Vec<Vec<Vec3>> = parts
            .iter()
            .map(|&p| scene.posed_points(p, &pose))
            .collect();
        let c: Vec<Vec3> = (0..n).map(|k| centre(&posed[k], parts[k])).collect();
        if k == 0 {
            for (k, pts) in posed.iter().enumerate() {
                let m = scene.meshes[scene.parts[parts[k]].mesh].positions.len();
                let (a, b) = crate::frame::bounds_of(pts[..m].iter().copied());
                diagonal[k] = a.distance(b);
            }
        }
        if let Some(q) = &prev {
            for p in 0..n {
                length[p] += f64::from(c[p].distance(q[p]));
            }
        }
        prev = Some(c);
    }
    let copies: f64 = (0..n)
        .filter(|&p| diagonal[p] > 0.0)
        .map(|p| (length[p] / f64::from(f * diagonal[p]) * (1.0 - 1e-6)).floor() + 1.0)
        .sum();
    if copies > settings.max_copies as f64 {
        return Err(Error::max_copies(
            format!("spatial snapshot needs at least {copies:.0} copies"),
            settings.max_copies,
            "raise {spacing_rel} or {max_copies}",
        ));
    }
    Ok(())
}

/// The motion of the parts, as the spacing needs it (print millimetres).
pub struct Paths<'a> {
    /// How many parts.
    pub parts: usize,
    /// Every part's centre at a time (one pose for all parts).
    pub centres: &'a (dyn Fn(f32) -> Vec<Vec3> + Sync),
    /// One part's centre at a time.
    pub centre: &'a (dyn Fn(usize, f32) -> Vec3 + Sync),
    /// A part's bounding-box diagonal at the first pose.
    pub diagonal: &'a dyn Fn(usize) -> f32,
}

/// One part's sampled path: times, centres and arc length at each.
struct Sampled {
    spacing: f32,
    pts: Vec<Vec3>,
    arc: Vec<f64>,
    inner: usize,
    end_extra: usize,
}

impl Sampled {
    fn copies(&self) -> usize {
        1 + self.inner + self.end_extra
    }
}

/// Stamps for every part, with each part's path report. All paths are
/// sampled and the copies counted before any root is found, so a job over
/// `max_copies` is refused before the expensive part.
///
/// # Errors
/// A non-positive spacing, or more copies than `max_copies`.
pub fn stamps(
    settings: &Settings,
    range: TimeRange,
    paths: &Paths,
) -> Result<(Vec<Stamp>, Vec<PathReport>)> {
    use rayon::prelude::*;
    let n = ((range.to - range.from) * settings.samples_per_second)
        .ceil()
        .max(64.0) as usize;
    let times: Vec<f32> = (0..=n)
        .map(|i| range.from + (range.to - range.from) * i as f32 / n as f32)
        .collect();
    let all: Vec<Vec<Vec3>> = times.par_iter().map(|&t| (paths.centres)(t)).collect();
    let mut sampled = Vec::with_capacity(paths.parts);
    let mut total = 0;
    for part in 0..paths.parts {
        let spacing = match settings.spacing {
            Spacing::Mm(s) => s,
            Spacing::Relative(f) => f * (paths.diagonal)(part),
        };
        if !(spacing.is_finite() && spacing > 0.0) {
            let setting = match settings.spacing {
                Spacing::Mm(_) => "spacing",
                Spacing::Relative(_) => "spacing_rel",
            };
            return Err(Error::setting(
                setting,
                Rule::Positive,
                format!("{spacing} mm for part {part}"),
            ));
        }
        let pts: Vec<Vec3> = all.iter().map(|c| c[part]).collect();
        let mut arc = vec![0.0f64; pts.len()];
        for i in 1..pts.len() {
            arc[i] = arc[i - 1] + f64::from(pts[i].distance(pts[i - 1]));
        }
        let (length, step) = (*arc.last().unwrap_or(&0.0), f64::from(spacing));
        let inner = (length / step * (1.0 - 1e-9)).floor() as usize;
        let end_extra = usize::from(length - inner as f64 * step > 1e-3 * step);
        let s = Sampled {
            spacing,
            pts,
            arc,
            inner,
            end_extra,
        };
        total += s.copies();
        if total > settings.max_copies {
            return Err(Error::max_copies(
                format!(
                    "spatial snapshot needs {total} copies ({} for part {part})",
                    s.copies()
                ),
                settings.max_copies,
                "raise {spacing} or {max_copies}",
            ));
        }
        sampled.push(s);
    }
    let per_part: Vec<Vec<Stamp>> = sampled
        .par_iter()
        .enumerate()
        .map(|(part, s)| part_stamps(part, s, &times, range, paths.centre))
        .collect();
    let reports = sampled
        .iter()
        .enumerate()
        .map(|(part, s)| PathReport {
            part,
            spacing_mm: s.spacing,
            length_mm: *s.arc.last().unwrap_or(&0.0) as f32,
            copies: s.copies(),
        })
        .collect();
    Ok((per_part.into_iter().flatten().collect(), reports))
}

/// One part's stamps: the start, every multiple of the spacing along the
/// path (bisection on the exact pose within the bracketing samples), and the
/// end when it is not on a step.
fn part_stamps(
    part: usize,
    s: &Sampled,
    times: &[f32],
    range: TimeRange,
    centre: &(dyn Fn(usize, f32) -> Vec3 + Sync),
) -> Vec<Stamp> {
    let mut stamps = vec![Stamp {
        part,
        time: range.from,
    }];
    let mut i = 1;
    for k in 1..=s.inner {
        let target = k as f64 * f64::from(s.spacing);
        while s.arc[i] < target {
            i += 1;
        }
        // Bisection on S(t) = arc[i-1] + |c(t) - c(t_{i-1})| within [t_{i-1}, t_i].
        let (mut lo, mut hi) = (times[i - 1], times[i]);
        let base = s.pts[i - 1];
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if s.arc[i - 1] + f64::from(centre(part, mid).distance(base)) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        stamps.push(Stamp {
            part,
            time: 0.5 * (lo + hi),
        });
    }
    if s.end_extra == 1 {
        stamps.push(Stamp {
            part,
            time: range.to,
        });
    }
    stamps
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_distances_on_an_eased_path_with_a_pause_and_a_reversal() {
        // x(t): ease in-out 0 -> 10 over [0,1], rest over [1,2], back to 5 over [2,3].
        let x = |t: f32| -> f32 {
            if t <= 1.0 {
                10.0 * (3.0 * t * t - 2.0 * t * t * t)
            } else if t <= 2.0 {
                10.0
            } else {
                let u = (t - 2.0).min(1.0);
                10.0 - 5.0 * u
            }
        };
        let centre = |_p: usize, t: f32| Vec3::new(x(t), 0.0, 0.0);
        let centres = |t: f32| vec![Vec3::new(x(t), 0.0, 0.0)];
        let paths = Paths {
            parts: 1,
            centres: &centres,
            centre: &centre,
            diagonal: &|_| 1.0,
        };
        let s = Settings {
            spacing: Spacing::Mm(1.0),
            ..Settings::default()
        };
        let (st, rep) = stamps(&s, TimeRange { from: 0.0, to: 3.0 }, &paths).unwrap();
        assert!((rep[0].length_mm - 15.0).abs() < 1e-3);
        assert_eq!(
            st.len(),
            16,
            "15 mm at 1 mm spacing: 16 copies, the last at the end"
        );
        let xs: Vec<f32> = st.iter().map(|s| x(s.time)).collect();
        // Distances along the path are 1 mm apart: forward 0..10 then back to 5.
        for k in 1..st.len() {
            let along = |v: f32, t: f32| if t <= 2.0 { v } else { 20.0 - v };
            let d = along(xs[k], st[k].time) - along(xs[k - 1], st[k - 1].time);
            assert!((d - 1.0).abs() < 0.01, "copy {k}: {d}");
        }
        // No copy during the pause (1 < t < 2), except exactly at x = 10.
        assert!(
            st.iter()
                .filter(|s| s.time > 1.001 && s.time < 1.999)
                .count()
                == 0
        );
        let err = stamps(
            &Settings { max_copies: 5, ..s },
            TimeRange { from: 0.0, to: 3.0 },
            &paths,
        );
        let err = err.unwrap_err();
        assert!(
            matches!(
                err,
                Error::Limit {
                    setting: Some("max_copies"),
                    limit: 5,
                    ..
                }
            ),
            "{err}"
        );
    }
}
