//! Spacing by the centre (the thesis's rule): copies at equal distances
//! along each part's centre's path.
//!
//! Each part's centre (the mean of its posed vertices, in print millimetres)
//! is sampled densely over the range; the arc length of that polyline gives,
//! by bracketing and bisection on the exact pose, the time at which the centre
//! has travelled each multiple of the spacing. Pauses add no copies, reversals
//! keep counting distance, and the end of the range gets a last copy (which may
//! be closer than the spacing). A mesh sequence's track follows the centre of
//! the run that exists at each time, so it follows the motion of the points
//! where frames correspond and jumps with the frame's centre where they do not.
//! Limits: the distance between samples is a chord, so on a path that
//! curves sharply within 1/`samples_per_second` seconds the spacing is
//! measured along the chord; a part that turns about its centre gets one copy.

use glam::Vec3;

use super::super::{Input, Stamp, TimeRange};
use super::{PathReport, Settings, Spacing, SpacingBy, part_at};
use crate::error::{Error, Result};
use crate::frame::Frame;

/// The mean of points.
pub fn centre_of(points: &[Vec3]) -> Vec3 {
    points.iter().copied().sum::<Vec3>() / points.len().max(1) as f32
}

/// Every track's stamps along its centre's path (their `part` the track)
/// and its path report.
///
/// # Errors
/// As [`stamps`].
pub fn track_stamps(
    settings: &Settings,
    input: &Input,
    frame: &Frame,
    tracks: &[Vec<usize>],
) -> Result<(Vec<Stamp>, Vec<PathReport>)> {
    let scene = input.scene;
    let r = input.range;
    let centre_of = |pts: &[Vec3], part: usize| {
        let n = scene.meshes[scene.parts[part].mesh].positions.len();
        pts[..n].iter().map(|&p| frame.apply(p)).sum::<Vec3>() / n as f32
    };
    let centres = |t: f32| -> Vec<Vec3> {
        let pose = scene.pose(input.clip, t);
        (0..tracks.len())
            .map(|k| {
                let part = part_at(scene, tracks, k, t);
                centre_of(&scene.posed_points(part, &pose), part)
            })
            .collect()
    };
    let centre = |track: usize, t: f32| {
        let part = part_at(scene, tracks, track, t);
        centre_of(&scene.posed_points(part, &scene.pose(input.clip, t)), part)
    };
    let diagonal = |track: usize| {
        let part = part_at(scene, tracks, track, r.from);
        let (a, b) = crate::frame::bounds_of(
            crate::technique::pose::surface(input, frame, part, r.from).into_iter(),
        );
        a.distance(b)
    };
    let paths = Paths {
        parts: tracks.len(),
        centres: &centres,
        centre: &centre,
        diagonal: &diagonal,
    };
    stamps(settings, r, &paths)
}

/// Refuses, from 16 chords of every part's path, a job whose copies will
/// pass `max_copies` before anything expensive is sampled. With a relative
/// spacing the count does not depend on the print frame, and a polyline
/// through points of a path is never longer than the path, so a job that
/// fits is never refused here.
pub fn refuse_early(settings: &Settings, input: &Input) -> Result<()> {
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
        let spacing = settings.spacing_of((paths.diagonal)(part), part)?;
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
            part_name: String::new(),
            spacing_by: SpacingBy::Centre,
            spacing_mm: s.spacing,
            length_mm: *s.arc.last().unwrap_or(&0.0) as f32,
            copies: s.copies(),
            pace: None,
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
            spacing_by: SpacingBy::Centre,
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
