//! Techniques decide *which parts at which times, and how*: each one turns
//! the scene into a [`Plan`] — posed solids in the print frame plus the rules
//! by which the compositor groups them — and owns its settings, their
//! validation and its report.
//!
//! Adding a technique: a module here with `Settings` (`Default`,
//! `validate`), a `plan(&Input) -> Result<Plan>` function and its report
//! type, then one variant in [`Technique`] and one arm in each of its three
//! matches. Nothing else in the pipeline names techniques.

pub mod elastic;
pub mod exploded;
pub mod pose;
pub mod spatial;
pub mod sweep;
pub mod temporal;

use crate::compose::Solid;
use crate::error::Result;
use crate::frame::Frame;
use crate::scene::Scene;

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

/// Which technique makes the sculpture, with its settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "name", rename_all = "lowercase")]
pub enum Technique {
    /// Copies at equal time steps.
    Temporal(temporal::Settings),
    /// Copies at equal distances along each part's path.
    Spatial(spatial::Settings),
    /// The surface at one time, stretched back along its own motion.
    Elastic(elastic::Settings),
    /// Surface pieces as blocks, each at its own seeded random times.
    Exploded(exploded::Settings),
    /// Everything the solids occupy at any instant of the range.
    Sweep(sweep::Settings),
}

impl Default for Technique {
    fn default() -> Self {
        Technique::Temporal(temporal::Settings::default())
    }
}

/// A technique by name, without its settings (what a recipe's `technique`
/// key and the command line's `--technique` choose).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Copies at equal time steps.
    #[default]
    Temporal,
    /// Copies at equal distances along each part's own path.
    Spatial,
    /// Surface pieces as blocks, each at its own seeded random times.
    Exploded,
    /// The surface at one time stretched back along its own motion.
    Elastic,
    /// Everything the solids occupy at any instant of the range: the continuous trace.
    Sweep,
}

impl Kind {
    /// The name, as recipes and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Temporal => "temporal",
            Kind::Spatial => "spatial",
            Kind::Exploded => "exploded",
            Kind::Elastic => "elastic",
            Kind::Sweep => "sweep",
        }
    }
}

impl Technique {
    /// Which technique this is.
    pub fn kind(&self) -> Kind {
        match self {
            Technique::Temporal(_) => Kind::Temporal,
            Technique::Spatial(_) => Kind::Spatial,
            Technique::Elastic(_) => Kind::Elastic,
            Technique::Exploded(_) => Kind::Exploded,
            Technique::Sweep(_) => Kind::Sweep,
        }
    }

    /// The technique's name as recipes and the command line spell it.
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// Checks the technique's own settings, before any work.
    ///
    /// # Errors
    /// The first setting that breaks its rule.
    pub fn validate(&self) -> Result<()> {
        match self {
            Technique::Temporal(t) => t.validate(),
            Technique::Spatial(t) => t.validate(),
            Technique::Elastic(t) => t.validate(),
            Technique::Exploded(t) => t.validate(),
            Technique::Sweep(t) => t.validate(),
        }
    }

    /// The plan for `input`.
    ///
    /// # Errors
    /// Too many copies, non-finite posed geometry, or the technique's own
    /// refusals.
    pub fn plan(&self, input: &Input) -> Result<Plan> {
        match self {
            Technique::Temporal(t) => temporal::plan(t, input),
            Technique::Spatial(t) => spatial::plan(t, input),
            Technique::Elastic(t) => elastic::plan(t, input),
            Technique::Exploded(t) => exploded::plan(t, input),
            Technique::Sweep(t) => sweep::plan(t, input),
        }
    }

    /// Whether its plans have copies in sequence, for surface differentiation.
    pub fn differentiates(&self) -> bool {
        matches!(self, Technique::Temporal(_) | Technique::Spatial(_))
    }

    /// Whether the technique stamps whole parts (and so makes open parts
    /// into shells); exploded blocks are closed by construction.
    pub fn stamps_whole_parts(&self) -> bool {
        !matches!(self, Technique::Exploded(_))
    }
}

/// What a technique plans from.
pub struct Input<'a> {
    /// The scene, parts already split as the settings ask.
    pub scene: &'a Scene,
    /// The clip, if the scene has one.
    pub clip: Option<usize>,
    /// The time range.
    pub range: TimeRange,
    /// Times the plan must not smear a solid across (the boundaries of
    /// time bands, [`crate::colour::bands`]): a sweep samples there and
    /// starts a new run; empty when there are no bands.
    pub breaks: Vec<f32>,
    /// Longest side of the result (mm).
    pub size: f32,
    /// Voxel edge (mm).
    pub voxel: f64,
    /// For every part: rasterise it as a shell (it is open).
    pub shell_part: &'a [bool],
    /// Wall thickness (mm) of the shells open parts become.
    pub shell: f32,
    /// The thinnest printable wall (mm; 0: no limit).
    pub min_wall: f32,
    /// The least volume (mm³) a piece may have: smaller ones are dust,
    /// removed before meshing (exploded pieces grow until they pass it).
    pub dust_floor: f64,
    /// The radius (mm) of the ball every exploded block holds, so that no
    /// wall is thinner than `--min-wall` by construction
    /// ([`crate::finish::rounding`]).
    pub rounding: f32,
}

/// One stamp as reported: part, time and where it landed.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StampReport {
    /// Part index.
    pub part: usize,
    /// Part name.
    pub part_name: String,
    /// Clip time (s).
    pub time: f32,
    /// Centre of the stamp's bounding box in the print frame (mm).
    pub centre_mm: [f32; 3],
}

/// When a solid's surface was where it is (clip seconds), for time as
/// colour ([`crate::colour`]): one time for the whole solid (a copy, a
/// block), or one per point (a sweep's run, whose points are its samples).
#[derive(Debug, Clone, PartialEq)]
pub enum SolidTime {
    /// Every point at this time.
    At(f32),
    /// Point `i` at `times[i]` (as many as the solid's points).
    Points(Vec<f32>),
}

impl SolidTime {
    /// The time of point `i`.
    pub fn of_point(&self, i: u32) -> f32 {
        match self {
            Self::At(t) => *t,
            Self::Points(t) => t[i as usize],
        }
    }

    /// The earliest and latest time.
    pub fn span(&self) -> (f32, f32) {
        match self {
            Self::At(t) => (*t, *t),
            Self::Points(t) => t
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                }),
        }
    }
}

/// What a technique hands the compositor: solids and how to group them.
pub struct Plan {
    /// What is rasterised, print frame (mm): for the snapshots one posed
    /// solid per stamp, in the stamps' order; for a sweep, each run's first
    /// solid and its swept solid, part by part.
    pub solids: Vec<Solid>,
    /// The parts and times the plan posed (what bridging follows and the
    /// report counts); for the snapshots, stamp `i` is solid `i`.
    pub stamps: Vec<Stamp>,
    /// Stamps as reported (empty where there are too many to list).
    pub stamp_reports: Vec<StampReport>,
    /// World -> print frame.
    pub frame: Frame,
    /// Groups of solids fused smoothly with each other under `--blend`.
    pub blend_groups: Vec<Vec<usize>>,
    /// Sequences of copies (each copy a list of solids) for surface
    /// differentiation; `None` when the technique cannot differentiate.
    pub sequences: Option<Vec<Vec<Vec<usize>>>>,
    /// Bridging tubes may follow each part's motion between its stamps.
    pub bridge_along_motion: bool,
    /// Advection to apply after rasterising (motion elasticity).
    pub advection: Option<elastic::Advection>,
    /// Spatial snapshots: each part's path.
    pub paths: Vec<spatial::PathReport>,
    /// Exploded snapshots: pieces and blocks.
    pub exploded: Option<exploded::ExplodedReport>,
    /// The sweep: samples, intervals and speed.
    pub sweep: Option<sweep::SweepReport>,
    /// The area (mm²) the level set's band can follow, where it is much
    /// less than the solids' (a sweep's solids are mostly buried); `None`:
    /// the solids' area.
    pub band_area: Option<f64>,
    /// When each solid was there, one per solid; empty: solid `i` is at
    /// stamp `i`'s time (the snapshots).
    pub times: Vec<SolidTime>,
    /// Seconds spent choosing times (apart from posing).
    pub stepping: f64,
    /// Warnings (clamped settings and the like).
    pub warnings: Vec<String>,
}

impl Plan {
    /// An empty plan in `frame`, to be filled by a technique.
    pub fn new(frame: Frame) -> Self {
        Self {
            solids: Vec::new(),
            stamps: Vec::new(),
            stamp_reports: Vec::new(),
            frame,
            blend_groups: Vec::new(),
            sequences: None,
            bridge_along_motion: false,
            advection: None,
            paths: Vec::new(),
            exploded: None,
            sweep: None,
            band_area: None,
            times: Vec::new(),
            stepping: 0.0,
            warnings: Vec::new(),
        }
    }
}

impl Plan {
    /// When point `point` of solid `solid` was there (see [`Plan::times`]).
    pub fn time_of(&self, solid: usize, point: u32) -> f32 {
        match self.times.get(solid) {
            Some(t) => t.of_point(point),
            None => self.stamps.get(solid).map_or(0.0, |s| s.time),
        }
    }

    /// The earliest and latest time of solid `solid`.
    pub fn span_of(&self, solid: usize) -> (f32, f32) {
        match self.times.get(solid) {
            Some(t) => t.span(),
            None => {
                let t = self.time_of(solid, 0);
                (t, t)
            }
        }
    }
}

/// Copies made of the stamps at each distinct time, in time order: the
/// blend groups and the one differentiation sequence of snapshots that
/// stamp every part at every time.
pub(crate) fn copies_by_time(stamps: &[Stamp]) -> Vec<Vec<usize>> {
    let mut seq: Vec<Vec<usize>> = Vec::new();
    for (i, st) in stamps.iter().enumerate() {
        match seq.last_mut() {
            Some(copy) if stamps[copy[0]].time == st.time => copy.push(i),
            _ => seq.push(vec![i]),
        }
    }
    seq
}
