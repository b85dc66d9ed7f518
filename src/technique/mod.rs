//! Techniques decide *which parts at which times*: each produces stamps, and
//! the compositor turns stamps into one solid.

pub mod elastic;
pub mod exploded;
pub mod spatial;
pub mod temporal;

/// One copy of one part at one time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Stamp {
    /// Index into `Scene::parts`.
    pub part: usize,
    /// Clip time in seconds.
    pub time: f32,
}

/// The time range a technique works in, in clip seconds, `from <= to`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TimeRange {
    /// Start (seconds).
    pub from: f32,
    /// End (seconds).
    pub to: f32,
}
