//! Spatial motion snapshot: copies at equal *distances* along each part's own
//! path, not at equal times — the thesis's object-space method.
//!
//! Each part's centre (the mean of its posed vertices, in print millimetres)
//! is sampled densely over the range; the arc length of that polyline gives,
//! by bracketing and bisection on the exact pose, the time at which the centre
//! has travelled each multiple of the spacing. Pauses add no copies, reversals
//! keep counting distance, and the end of the range gets a last copy (which may
//! be closer than the spacing). Limits: the distance between samples is a
//! chord, so on a path that curves sharply within 1/`samples_per_second`
//! seconds the spacing is measured along the chord.

use glam::Vec3;

use super::{Stamp, TimeRange};
use crate::error::{Error, Result};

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

/// Stamps for every part. `centre(part, t)` is the part's centre at time `t`
/// in print millimetres; `diagonal(part)` its bounding-box diagonal (mm) at
/// the first pose.
///
/// # Errors
/// A non-positive spacing, or more copies than `max_copies`.
pub fn stamps(
    settings: &Settings,
    range: TimeRange,
    parts: usize,
    centre: &(dyn Fn(usize, f32) -> Vec3 + Sync),
    diagonal: &dyn Fn(usize) -> f32,
) -> Result<(Vec<Stamp>, Vec<PathReport>)> {
    let n = ((range.to - range.from) * settings.samples_per_second)
        .ceil()
        .max(64.0) as usize;
    let times: Vec<f32> = (0..=n)
        .map(|i| range.from + (range.to - range.from) * i as f32 / n as f32)
        .collect();
    let mut stamps = Vec::new();
    let mut reports = Vec::new();
    for part in 0..parts {
        let spacing = match settings.spacing {
            Spacing::Mm(s) => s,
            Spacing::Relative(f) => f * diagonal(part),
        };
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(Error::Invalid(format!(
                "spacing must be positive: got {spacing} mm for part {part} (use --spacing MM or --spacing-rel F > 0)"
            )));
        }
        let pts: Vec<Vec3> = {
            use rayon::prelude::*;
            times.par_iter().map(|&t| centre(part, t)).collect()
        };
        let mut arc = vec![0.0f64; pts.len()];
        for i in 1..pts.len() {
            arc[i] = arc[i - 1] + f64::from(pts[i].distance(pts[i - 1]));
        }
        let length = *arc.last().unwrap_or(&0.0);
        let step = f64::from(spacing);
        let inner = (length / step * (1.0 - 1e-9)).floor() as usize;
        let end_extra = usize::from(length - inner as f64 * step > 1e-3 * step);
        let copies = 1 + inner + end_extra;
        if stamps.len() + copies > settings.max_copies {
            return Err(Error::Invalid(format!(
                "spatial snapshot needs more than --max-copies {} copies ({} so far, {copies} for part {part}); raise --spacing or --max-copies",
                settings.max_copies,
                stamps.len()
            )));
        }
        stamps.push(Stamp {
            part,
            time: range.from,
        });
        let mut i = 1;
        for k in 1..=inner {
            let target = k as f64 * step;
            while arc[i] < target {
                i += 1;
            }
            // Bisection on S(t) = arc[i-1] + |c(t) - c(t_{i-1})| within [t_{i-1}, t_i].
            let (mut lo, mut hi) = (times[i - 1], times[i]);
            let base = pts[i - 1];
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                let s = arc[i - 1] + f64::from(centre(part, mid).distance(base));
                if s < target {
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
        if end_extra == 1 {
            stamps.push(Stamp {
                part,
                time: range.to,
            });
        }
        reports.push(PathReport {
            part,
            spacing_mm: spacing,
            length_mm: length as f32,
            copies,
        });
    }
    Ok((stamps, reports))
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
        let s = Settings {
            spacing: Spacing::Mm(1.0),
            ..Settings::default()
        };
        let (st, rep) = stamps(&s, TimeRange { from: 0.0, to: 3.0 }, 1, &centre, &|_| 1.0).unwrap();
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
            1,
            &centre,
            &|_| 1.0,
        );
        assert!(err.unwrap_err().to_string().contains("--max-copies"));
    }
}
