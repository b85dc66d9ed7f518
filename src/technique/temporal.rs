//! Temporal motion snapshot: copies of every part at equal time steps, so the
//! spacing of the copies shows the speed of the motion.

use super::{Input, Plan, Stamp, TimeRange, pose};
use crate::error::{Error, Result};
use crate::frame::Frame;

/// How the time steps are chosen.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Steps {
    /// `n` copies, first and last at the ends of the range.
    Count(usize),
    /// A copy every so many seconds from the start (the end is included only
    /// when it falls on a step).
    Every(f32),
}

/// Settings of the temporal snapshot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Settings {
    /// Time steps.
    pub steps: Steps,
    /// Refuse more copies than this (guards `--every` with a tiny step).
    pub max_copies: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            steps: Steps::Count(8),
            max_copies: 10_000,
        }
    }
}

impl Settings {
    /// Checks the settings before any work.
    ///
    /// # Errors
    /// A zero count or a non-positive step.
    pub fn validate(&self) -> Result<()> {
        use crate::sculpt::schema::check;
        match self.steps {
            Steps::Count(n) => check("count", n)?,
            Steps::Every(s) => check("every", s)?,
        }
        check("max_copies", self.max_copies)
    }
}

/// The plan: every part at every time (but where a part does not exist,
/// [`crate::scene::Scene::present`]), the frame fitted to all copies; a
/// blend group and a differentiation copy per time.
///
/// # Errors
/// As [`times`], or non-finite posed geometry.
pub fn plan(settings: &Settings, input: &Input) -> Result<Plan> {
    let mut stamps = stamps(settings, input.range, input.scene.parts.len())?;
    stamps.retain(|st| input.scene.present(st.part, st.time));
    let posed = pose::pose_stamps(input, &stamps);
    let frame = Frame::fit_points(posed.iter().flatten().copied(), input.size)?;
    let (solids, stamp_reports) = pose::solids_from_posed(input, &stamps, &posed, &frame);
    let copies = super::copies_by_time(&stamps);
    Ok(Plan {
        solids,
        stamp_reports,
        blend_groups: copies.clone(),
        sequences: Some(vec![copies]),
        bridge_along_motion: true,
        stamps,
        ..Plan::new(frame)
    })
}

/// The snapshot times in `range`.
///
/// # Errors
/// A zero count, a non-positive step, or more copies than `max_copies`.
pub fn times(settings: &Settings, range: TimeRange) -> Result<Vec<f32>> {
    settings.validate()?;
    let span = range.to - range.from;
    let n = match settings.steps {
        Steps::Count(n) => n,
        Steps::Every(s) => ((f64::from(span) / f64::from(s)) * (1.0 + 1e-6)).floor() as usize + 1,
    };
    if n > settings.max_copies {
        return Err(Error::max_copies(
            format!("{n} copies"),
            settings.max_copies,
            "use fewer copies or raise {max_copies}",
        ));
    }
    Ok((0..n)
        .map(|i| match settings.steps {
            Steps::Count(1) => range.from,
            Steps::Count(n) => {
                if i == n - 1 {
                    range.to
                } else {
                    range.from + span * i as f32 / (n - 1) as f32
                }
            }
            Steps::Every(s) => range.from + s * i as f32,
        })
        .collect())
}

/// Stamps: every part at every time, time-major.
///
/// # Errors
/// As [`times`].
pub fn stamps(settings: &Settings, range: TimeRange, parts: usize) -> Result<Vec<Stamp>> {
    Ok(times(settings, range)?
        .into_iter()
        .flat_map(|time| (0..parts).map(move |part| Stamp { part, time }))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn count_includes_both_ends_and_every_steps_from_start() {
        let r = TimeRange { from: 1.0, to: 3.0 };
        let s = Settings {
            steps: Steps::Count(5),
            ..Settings::default()
        };
        assert_eq!(times(&s, r).unwrap(), vec![1.0, 1.5, 2.0, 2.5, 3.0]);
        let s = Settings {
            steps: Steps::Every(0.75),
            ..Settings::default()
        };
        assert_eq!(times(&s, r).unwrap(), vec![1.0, 1.75, 2.5]);
        let s = Settings {
            steps: Steps::Every(0.5),
            ..Settings::default()
        };
        assert_eq!(times(&s, r).unwrap().len(), 5);
        let s = Settings {
            steps: Steps::Every(1e-7),
            ..Settings::default()
        };
        assert!(
            times(&s, r)
                .unwrap_err()
                .to_string()
                .contains("more than max_copies 10000")
        );
        assert_eq!(
            stamps(
                &Settings {
                    steps: Steps::Count(2),
                    ..Settings::default()
                },
                r,
                3
            )
            .unwrap()
            .len(),
            6
        );
    }
}
