//! Where a long job is: its stages, and how far the current one has gone, for
//! progress bars. The pipeline reports into a [`Progress`]; a display (the
//! command line's bar) reads [`Progress::snapshot`] from another thread.
//! Reporting is a few atomic stores, so OpenVDB's worker threads report
//! too: rasterisation passes its own percentage through an interrupter.
//!
//! A stage's fraction is known when the stage counts something (copies,
//! advection sub-steps, OpenVDB's rasterisation passes) and unknown
//! otherwise (meshing): a display then shows activity without a percentage.
//! Fractions never go backwards within a stage.
//!
//! A [`Progress`] is also how long work is cancelled: [`Progress::cancel`]
//! (or [`cancel_all`], which a Ctrl-C handler calls) makes the pipeline stop
//! at its next stage or at OpenVDB's next interrupter check, returning
//! [`Error::Cancelled`]; nothing is written.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};

use crate::error::{Error, Result};

/// Set by [`cancel_all`]: every job of the process stops.
static CANCEL_ALL: AtomicBool = AtomicBool::new(false);

/// Cancels every job of the process (what a Ctrl-C handler calls).
pub fn cancel_all() {
    CANCEL_ALL.store(true, Ordering::Relaxed);
}

/// One reading of a [`Progress`].
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// The current stage ("" before the first).
    pub stage: &'static str,
    /// How many stages have begun (1 for the first).
    pub index: usize,
    /// Fraction of the current stage done, if it is known.
    pub fraction: Option<f32>,
}

/// A job's progress; see the module docs.
#[derive(Debug, Default)]
pub struct Progress {
    stages: Mutex<Vec<&'static str>>,
    /// f32 bits of the fraction done; NaN when unknown.
    fraction: AtomicU32,
    /// f32 bits of the part of the stage being worked on, `lo..hi`.
    part_lo: AtomicU32,
    part_hi: AtomicU32,
    cancelled: AtomicBool,
}

impl Progress {
    /// A job with no stage begun.
    pub fn new() -> Self {
        let p = Self::default();
        p.fraction.store(f32::NAN.to_bits(), Ordering::Relaxed);
        p.part_hi.store(1.0f32.to_bits(), Ordering::Relaxed);
        p
    }

    /// Asks the job to stop at its next check.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    /// Whether the job (or every job, see [`cancel_all`]) was cancelled.
    /// Called from OpenVDB's threads.
    pub fn cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed) || CANCEL_ALL.load(Ordering::Relaxed)
    }

    /// `Err(Error::Cancelled)` once the job was cancelled.
    ///
    /// # Errors
    /// [`Error::Cancelled`].
    pub fn checkpoint(&self) -> Result<()> {
        if self.cancelled() {
            return Err(Error::Cancelled);
        }
        Ok(())
    }

    /// Begins a stage: its fraction is unknown until something sets it.
    pub fn begin(&self, stage: &'static str) {
        if let Ok(mut s) = self.stages.lock() {
            s.push(stage);
        }
        self.fraction.store(f32::NAN.to_bits(), Ordering::Relaxed);
        self.part_lo.store(0.0f32.to_bits(), Ordering::Relaxed);
        self.part_hi.store(1.0f32.to_bits(), Ordering::Relaxed);
    }

    /// Sets the fraction of the current stage done (clamped to 0..=1, never
    /// below what was set before).
    pub fn set(&self, fraction: f32) {
        let f = if fraction.is_nan() {
            0.0
        } else {
            fraction.clamp(0.0, 1.0)
        };
        let _ = self
            .fraction
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |old| {
                let o = f32::from_bits(old);
                (o.is_nan() || f > o).then_some(f.to_bits())
            });
    }

    /// The work that follows is part `k` of `n` equal parts of the stage:
    /// the stage stands at `k / n`, and [`Progress::within`] reports inside
    /// the part.
    pub fn part(&self, k: usize, n: usize) {
        let n = n.max(1) as f32;
        self.span(k as f32 / n, (k as f32 + 1.0) / n);
    }

    /// The work that follows covers `lo..hi` of the stage: the stage stands
    /// at `lo`, and [`Progress::within`] reports inside the span.
    pub fn span(&self, lo: f32, hi: f32) {
        let (lo, hi) = (lo.clamp(0.0, 1.0), hi.clamp(0.0, 1.0));
        self.part_lo.store(lo.to_bits(), Ordering::Relaxed);
        self.part_hi.store(hi.max(lo).to_bits(), Ordering::Relaxed);
        self.set(lo);
    }

    /// Reports a fraction of the current part (the whole stage unless
    /// [`Progress::part`] divided it). Called from OpenVDB's threads.
    pub fn within(&self, fraction: f32) {
        let lo = f32::from_bits(self.part_lo.load(Ordering::Relaxed));
        let hi = f32::from_bits(self.part_hi.load(Ordering::Relaxed));
        self.set(lo + fraction.clamp(0.0, 1.0) * (hi - lo));
    }

    /// The current stage and how far it has gone.
    pub fn snapshot(&self) -> Snapshot {
        let (stage, index) = self
            .stages
            .lock()
            .map(|s| (s.last().copied().unwrap_or(""), s.len()))
            .unwrap_or(("", 0));
        let f = f32::from_bits(self.fraction.load(Ordering::Relaxed));
        Snapshot {
            stage,
            index,
            fraction: (!f.is_nan()).then_some(f),
        }
    }

    /// Every stage begun so far, in order.
    pub fn stages(&self) -> Vec<&'static str> {
        self.stages.lock().map(|s| s.clone()).unwrap_or_default()
    }
}

/// Seconds per stage of a sculpture.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Timings {
    /// Choosing stamps (for spatial snapshots: sampling paths, root-finding).
    pub stamps: f64,
    /// Posing stamps and mapping them to the print frame.
    pub pose: f64,
    /// Rasterising and CSG.
    pub rasterise: f64,
    /// Level-set advection (motion elasticity).
    pub advect: f64,
    /// Blending, bridging, base and wall thickening.
    pub finish: f64,
    /// Meshing.
    pub mesh: f64,
    /// Checking.
    pub check: f64,
    /// Time as colour: timing the vertices or cutting the bands.
    pub colour: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_parts_and_fractions() {
        let p = Progress::new();
        assert_eq!(p.snapshot().stage, "");
        p.begin("rasterise");
        assert_eq!(p.snapshot().fraction, None);
        p.part(1, 4);
        p.within(0.5);
        assert_eq!(p.snapshot().fraction, Some(0.375));
        p.within(0.1); // never backwards
        assert_eq!(p.snapshot().fraction, Some(0.375));
        p.set(7.0);
        assert_eq!(p.snapshot().fraction, Some(1.0));
        p.begin("mesh");
        let s = p.snapshot();
        assert_eq!((s.stage, s.index, s.fraction), ("mesh", 2, None));
        assert_eq!(p.stages(), ["rasterise", "mesh"]);
        assert!(p.checkpoint().is_ok());
        p.cancel();
        assert!(matches!(p.checkpoint(), Err(Error::Cancelled)));
    }
}
