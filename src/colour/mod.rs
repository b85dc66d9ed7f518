//! Time as colour: every point of the output knows when the animation put it
//! there ([`time`]), and the solid can be partitioned by time into bands for
//! printers with several materials ([`bands`]); [`palette`] maps a time to
//! an sRGB colour.
//!
//! Nothing of this is computed unless [`Colouring`] asks for it: the plain
//! path rasterises, meshes and checks exactly as before.
//!
//! Colours are 8-bit sRGB ([`palette::Rgb`]) everywhere in the library; a
//! format whose colours are linear (glTF) is converted when written, with
//! [`palette::srgb_to_linear`] and back with [`palette::linear_to_srgb`], so
//! that a round trip gives the same bytes. The writers that store colours
//! are in [`crate::mesh::formats`] ([`MeshFormat::coloured_bytes`] and
//! [`MeshFormat::parts_bytes`]); the coloured preview is
//! [`crate::render::render_coloured`].
//!
//! [`MeshFormat::coloured_bytes`]: crate::mesh::formats::MeshFormat::coloured_bytes
//! [`MeshFormat::parts_bytes`]: crate::mesh::formats::MeshFormat::parts_bytes

pub mod bands;
pub mod palette;
pub mod time;

use crate::error::{Error, Result};
use crate::technique::TimeRange;

/// How the output shows time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase", tag = "mode", content = "bands")]
pub enum Colouring {
    /// One colour (what every format holds).
    #[default]
    None,
    /// Every vertex coloured by its time.
    Time,
    /// The solid partitioned by time into this many solids.
    Bands(usize),
}

/// How the output shows time, by name (a recipe's `colour` key; the band
/// count is its `bands` key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// One colour.
    #[default]
    None,
    /// Every vertex coloured by its time.
    Time,
    /// The solid cut by time into `bands` solids.
    Bands,
}

impl Colouring {
    /// The colouring `mode` names, with `bands` bands when it cuts.
    pub fn of(mode: Mode, bands: usize) -> Self {
        match mode {
            Mode::None => Self::None,
            Mode::Time => Self::Time,
            Mode::Bands => Self::Bands(bands),
        }
    }

    /// Its mode and, when it cuts bands, their count.
    pub fn mode(&self) -> (Mode, Option<usize>) {
        match self {
            Self::None => (Mode::None, None),
            Self::Time => (Mode::Time, None),
            Self::Bands(n) => (Mode::Bands, Some(*n)),
        }
    }
}

/// Bands when none are counted (`--colour bands`).
pub const DEFAULT_BANDS: usize = 4;

/// The most bands a sculpture may be cut into (each band is a level set and
/// a mesh of its own).
pub const MAX_BANDS: usize = 16;

impl Colouring {
    /// Checks the band count.
    ///
    /// # Errors
    /// Fewer than 2 or more than [`MAX_BANDS`] bands.
    pub fn validate(&self) -> Result<()> {
        match *self {
            Self::Bands(n) => crate::sculpt::schema::check("bands", n),
            _ => Ok(()),
        }
    }

    /// Refuses bands of motion elasticity (checked with the settings, and
    /// again by [`bands::partition`] for a library caller).
    ///
    /// # Errors
    /// Bands asked of a plan with advection.
    pub fn check_bands_of(&self, elastic: bool) -> Result<()> {
        if matches!(self, Self::Bands(_)) && elastic {
            return Err(Error::setting(
                "colour",
                crate::error::Rule::Refused {
                    why: "motion elasticity is one stretched surface with no copies to band",
                    instead: "time",
                },
                "bands",
            ));
        }
        Ok(())
    }

    /// The voxels a job holds at its peak, from the `composed` voxels of
    /// its sculpture: with `n` bands, the unions of later bands (about half
    /// the sculpture each, on average) and the bands themselves (the
    /// sculpture again, with the boundaries between them) are held
    /// together, `(n + 4) / 2` times as many, so `--max-voxels` refuses
    /// before any of them is made.
    pub fn voxel_factor(&self, composed: u64) -> u64 {
        match *self {
            Self::Bands(n) => composed.saturating_mul(n as u64 + 4) / 2,
            _ => composed,
        }
    }

    /// The times between bands over `range` (evenly spaced; none unless
    /// bands are asked for).
    pub fn breaks(&self, range: TimeRange) -> Vec<f32> {
        match *self {
            Self::Bands(n) if n > 1 => (1..n)
                .map(|k| range.from + (range.to - range.from) * k as f32 / n as f32)
                .collect(),
            _ => Vec::new(),
        }
    }
}

/// The colour of each of `times` in `palette`, the palette spanning
/// `range` (a range of no length is the palette's middle).
pub fn paint(times: &[f32], range: TimeRange, palette: &palette::Palette) -> Vec<palette::Rgb> {
    let span = range.to - range.from;
    times
        .iter()
        .map(|&t| {
            let u = if span > 0.0 {
                (t - range.from) / span
            } else {
                0.5
            };
            palette.at(u)
        })
        .collect()
}

/// Whether `path` can hold what `colouring` makes: STL holds no vertex
/// colour (bands are written one STL each), so `--colour time` into an STL
/// is refused before any work.
///
/// # Errors
/// `--colour time` with an STL output.
pub fn check_output(path: &std::path::Path, colouring: Colouring) -> Result<()> {
    use crate::mesh::formats::{MeshFormat, NO_COLOUR};
    let holds = MeshFormat::from_path(path).is_none_or(MeshFormat::holds_colour);
    if !holds && colouring == Colouring::Time {
        return Err(Error::Invalid(format!("{}: {NO_COLOUR}", path.display())));
    }
    Ok(())
}

/// What the colour stage needs besides the plan and the finished solid.
pub struct ColourInput<'a> {
    /// How to colour.
    pub colouring: Colouring,
    /// The time range the palette spans.
    pub range: TimeRange,
    /// How the plan's solids are rasterised (for the bands).
    pub compose: &'a crate::compose::Settings,
    /// The thinnest wall (mm; 0: no limit).
    pub min_wall: f32,
    /// The smallest piece (mm³).
    pub floor_mm3: f64,
    /// How far (mm) the surface may lie from the solid it came from
    /// (shells, rounding, thickening): the reach of the nearest-source
    /// search.
    pub reach: f64,
}

/// What colouring made: per-vertex times of the sculpture's mesh, or bands.
#[derive(Default)]
pub struct Coloured {
    /// The time of every vertex of the sculpture's mesh (`--colour time`).
    pub times: Option<Vec<f32>>,
    /// The bands (`--colour bands N`), in time order; empty ones left out.
    pub bands: Vec<bands::Band>,
}

/// Times the mesh's vertices (`--colour time`) or cuts the sculpture into
/// bands (`--colour bands N`); nothing when no colour is asked for.
///
/// # Errors
/// Bands of a technique without copies, an OpenVDB failure or cancellation.
pub fn colour(
    plan: &crate::technique::Plan,
    finished: &crate::finish::Finished,
    c: &ColourInput,
    progress: &crate::progress::Progress,
) -> Result<Coloured> {
    match c.colouring {
        Colouring::None => Ok(Coloured::default()),
        Colouring::Time => {
            progress.begin("colour");
            let sources = match &plan.advection {
                Some(a) => {
                    let (points, times) = a.lagged_points();
                    time::Sources::from_points(&points, &times)
                }
                None => time::Sources::from_plan(plan),
            };
            let tie = 0.5 * finished.level_set.voxel_size();
            let times = time::vertex_times(&finished.mesh, &sources, c.reach, tie, c.range.from);
            Ok(Coloured {
                times: Some(times),
                bands: Vec::new(),
            })
        }
        Colouring::Bands(count) => {
            progress.begin("bands");
            let s = bands::BandSettings {
                count,
                range: c.range,
                compose: c.compose,
                min_wall: c.min_wall,
                floor_mm3: c.floor_mm3,
            };
            Ok(Coloured {
                times: None,
                bands: bands::partition(&finished.level_set, plan, &s, progress)?,
            })
        }
    }
}

/// Time as colour, as reported.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ColourReport {
    /// What was asked for.
    pub mode: Colouring,
    /// The palette.
    pub palette: String,
    /// The time the palette starts at (s).
    pub from_s: f32,
    /// The time it ends at (s).
    pub to_s: f32,
    /// The earliest and latest time a vertex got (`--colour time`).
    pub vertex_times_s: Option<(f32, f32)>,
    /// What the colours mean (`--colour time`): five times from the
    /// palette's start to its end, each with its colour (`#RRGGBB`).
    pub legend: Vec<(f32, String)>,
    /// Every band, in time order.
    pub bands: Vec<BandReport>,
}

/// One band, as reported.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BandReport {
    /// 1-based, in time order.
    pub band: usize,
    /// Its span (s).
    pub from_s: f32,
    /// End of its span (s).
    pub to_s: f32,
    /// Its colour (`#RRGGBB`), as the 3MF, GLB and preview show it.
    pub colour: String,
    /// Volume (mm³).
    pub volume_mm3: f64,
    /// Separate pieces.
    pub bodies: usize,
    /// Pieces it took from neighbours (too thin or small alone).
    pub pieces_merged_in: usize,
    /// Dust its meshing removed (mm³).
    pub dust_mm3: f64,
    /// Why its mesh is not printable, if it is not.
    pub problem: Option<String>,
}

impl ColourReport {
    /// The report of `coloured`, made as `colouring` and `palette` asked
    /// over `range`; `None` when no colour was asked for.
    pub fn of(
        coloured: &Coloured,
        colouring: Colouring,
        palette: &str,
        range: TimeRange,
    ) -> Option<Self> {
        if colouring == Colouring::None {
            return None;
        }
        let vertex_times_s = coloured.times.as_ref().map(|t| {
            t.iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                })
        });
        let p = palette::Palette::parse(palette).unwrap_or_default();
        let legend = match coloured.times {
            Some(_) => (0..5)
                .map(|k| {
                    let u = k as f32 / 4.0;
                    let t = range.from + (range.to - range.from) * u;
                    (t, palette::hex_string(p.at(u)))
                })
                .collect(),
            None => Vec::new(),
        };
        let colours = p.bands(coloured.bands.len());
        let bands = coloured
            .bands
            .iter()
            .zip(&colours)
            .enumerate()
            .map(|(i, (b, &c))| BandReport {
                band: i + 1,
                from_s: b.from,
                to_s: b.to,
                colour: palette::hex_string(c),
                volume_mm3: b.volume_mm3,
                bodies: b.bodies,
                pieces_merged_in: b.merged_in,
                dust_mm3: b.dust_mm3,
                problem: b.print.problems.first().cloned(),
            })
            .collect();
        Some(ColourReport {
            mode: colouring,
            palette: palette.to_string(),
            from_s: range.from,
            to_s: range.to,
            vertex_times_s,
            legend,
            bands,
        })
    }
}
