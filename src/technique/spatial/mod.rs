//! Spatial motion snapshot: copies at equal *distances* of each part's
//! motion, not at equal times — the thesis's object-space method, carried
//! past its own limit.
//!
//! Two rules say what travels the spacing (`spacing_by`):
//! - [`SpacingBy::Fastest`] (the default, [`pace`]): a new copy when any
//!   point of the part's surface is one spacing (straight) from where it was
//!   at the last copy, so rotations, swings and deformations get copies in
//!   proportion to how far the surface moves;
//! - [`SpacingBy::Centre`] (the thesis's, [`centre`]): a copy at every
//!   multiple of the spacing along the path of the part's centre, so a part
//!   that turns about its centre gets one copy (and a warning saying how
//!   many the fastest point would give).
//!
//! The spacing is millimetres of the print frame (fitted to the whole swept
//! motion first) or a multiple of the part's bounding-box diagonal at the
//! start of the range. A mesh sequence's runs are one track
//! ([`crate::scene::Scene::tracks`]): the points where frames correspond,
//! the frames' centres where they do not. The report gives every part's
//! copies and the point that set the pace ([`Pace`]).

pub mod centre;
pub mod pace;

use glam::Vec3;

use super::{Input, Plan, Stamp, pose};
use crate::error::{Error, Result, Rule};
use crate::frame::Frame;
use crate::scene::Scene;

/// How far apart copies are.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    /// Millimetres of motion (print frame).
    Mm(f32),
    /// A multiple of the part's bounding-box diagonal at its first pose, so
    /// small parts get more frequent copies than large ones.
    Relative(f32),
}

/// What travels the spacing between two copies of a part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpacingBy {
    /// The point of the part's surface that has moved furthest (straight)
    /// since the last copy.
    Fastest,
    /// The part's centre, along its path (the thesis's rule).
    Centre,
}

/// Settings of the spatial snapshot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Settings {
    /// Spacing of copies.
    pub spacing: Spacing,
    /// What travels the spacing.
    pub spacing_by: SpacingBy,
    /// Refuse more copies than this (all parts together).
    pub max_copies: usize,
    /// Motion samples per second of animation (at least 64 in all).
    pub samples_per_second: f32,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            spacing: Spacing::Relative(0.5),
            spacing_by: SpacingBy::Fastest,
            max_copies: 10_000,
            samples_per_second: 240.0,
        }
    }
}

/// The point that set a part's pace.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Pace {
    /// The surface vertex (index into the part's welded mesh) that set the
    /// most copies; `None`: the part's centre.
    pub vertex: Option<usize>,
    /// How many of the part's copies (after its first) it set (the end of
    /// the range's by having moved furthest then).
    pub copies: usize,
    /// Where it was at the part's first copy (print mm).
    pub at_mm: [f32; 3],
    /// Where it is on the part, in words ("the top left of the part").
    pub place: String,
    /// The joint it follows most, for a skinned part.
    pub joint: Option<String>,
}

/// One part's path, as reported.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PathReport {
    /// Part index.
    pub part: usize,
    /// Part name.
    pub part_name: String,
    /// What travelled the spacing.
    pub spacing_by: SpacingBy,
    /// Spacing used (mm).
    pub spacing_mm: f32,
    /// Distance over the range (mm): the centre's path length, or for the
    /// fastest point the displacements measured between successive copies.
    pub length_mm: f32,
    /// Copies placed.
    pub copies: usize,
    /// The point that set the pace; `None` when the part has one copy.
    pub pace: Option<Pace>,
}

impl PathReport {
    /// The report as one line of words.
    pub fn line(&self) -> String {
        let head = format!(
            "part '{}': {} cop{} every {:.1} mm",
            self.part_name,
            self.copies,
            if self.copies == 1 { "y" } else { "ies" },
            self.spacing_mm
        );
        match &self.pace {
            None if self.spacing_by == SpacingBy::Centre => {
                format!("{head}; its centre did not move")
            }
            None => format!("{head}; no point travelled the spacing"),
            Some(p) if p.vertex.is_none() => {
                format!("{head} of its centre's {:.1} mm path", self.length_mm)
            }
            Some(p) => {
                let joint = p
                    .joint
                    .as_ref()
                    .map_or(String::new(), |j| format!(", on joint '{j}'"));
                format!(
                    "{head}, paced by vertex {} at {}{joint} (set {} of them)",
                    p.vertex.unwrap_or(0),
                    p.place,
                    p.copies
                )
            }
        }
    }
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

    /// The spacing (mm) of a part whose bounding-box diagonal is `diagonal`.
    ///
    /// # Errors
    /// A spacing that comes out not positive (a part of no size).
    pub fn spacing_of(&self, diagonal: f32, part: usize) -> Result<f32> {
        let (spacing, setting) = match self.spacing {
            Spacing::Mm(s) => (s, "spacing"),
            Spacing::Relative(f) => (f * diagonal, "spacing_rel"),
        };
        if spacing.is_finite() && spacing > 0.0 {
            return Ok(spacing);
        }
        Err(Error::setting(
            setting,
            Rule::Positive,
            format!("{spacing} mm for part {part}"),
        ))
    }
}

/// The part of track `track` that exists at `t`.
fn part_at(scene: &Scene, tracks: &[Vec<usize>], track: usize, t: f32) -> usize {
    scene
        .present_in(&tracks[track], t)
        .unwrap_or(tracks[track][0])
}

/// The plan: the frame fitted to the whole swept motion first (spacing is in
/// its millimetres), then each part's stamps by `spacing_by`; a blend group
/// and a differentiation sequence of its own copies per part.
///
/// # Errors
/// Too many copies, a spacing that is not positive, or non-finite posed
/// geometry.
pub fn plan(settings: &Settings, input: &Input) -> Result<Plan> {
    let t0 = std::time::Instant::now();
    if settings.spacing_by == SpacingBy::Centre {
        centre::refuse_early(settings, input)?;
    }
    let r = input.range;
    let n = ((r.to - r.from) * 60.0).ceil().clamp(1.0, 2000.0) as usize;
    let probe = pose::pose_stamps(input, &pose::probe_stamps(input, n));
    let frame = Frame::fit_points(probe.iter().flatten().copied(), input.size)?;
    drop(probe);
    let scene = input.scene;
    let tracks = scene.tracks();
    let (mut stamps, mut reports, warnings) = match settings.spacing_by {
        SpacingBy::Centre => centre_stamps(settings, input, &frame, &tracks)?,
        SpacingBy::Fastest => fastest_stamps(settings, input, &frame, &tracks)?,
    };
    for st in &mut stamps {
        st.part = part_at(scene, &tracks, st.part, st.time);
    }
    for rep in &mut reports {
        rep.part = tracks[rep.part][0];
        rep.part_name.clone_from(&scene.parts[rep.part].name);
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
        warnings,
        ..Plan::new(frame)
    })
}

/// Stamps (their `part` a track), reports and warnings of one rule.
type Planned = (Vec<Stamp>, Vec<PathReport>, Vec<String>);

/// The scene's motion in the print frame, track by track, for [`pace`].
struct SceneMotion<'a> {
    input: &'a Input<'a>,
    frame: &'a Frame,
    tracks: &'a [Vec<usize>],
}

impl pace::Motion for SceneMotion<'_> {
    type Pose = crate::scene::Pose;
    fn pose(&self, t: f32) -> Self::Pose {
        self.input.scene.pose(self.input.clip, t)
    }
    fn shape(&self, track: usize, pose: &Self::Pose, t: f32) -> pace::Shape {
        let scene = self.input.scene;
        let part = part_at(scene, self.tracks, track, t);
        let n = scene.meshes[scene.parts[part].mesh].positions.len();
        let pts = scene.posed_points(part, pose);
        pace::Shape {
            part,
            points: pts[..n].iter().map(|&p| self.frame.apply(p)).collect(),
        }
    }
    fn corresponds(&self, a: usize, b: usize) -> bool {
        let scene = self.input.scene;
        let (a, b) = (
            &scene.meshes[scene.parts[a].mesh],
            &scene.meshes[scene.parts[b].mesh],
        );
        a.positions.len() == b.positions.len() && a.triangles == b.triangles
    }
    fn one_part(&self, track: usize) -> bool {
        self.tracks[track].len() == 1
    }
}

/// Every track's surface at the start of the range (print frame).
fn first_surfaces(input: &Input, frame: &Frame, tracks: &[Vec<usize>]) -> Vec<Vec<Vec3>> {
    let t = input.range.from;
    (0..tracks.len())
        .map(|k| pose::surface(input, frame, part_at(input.scene, tracks, k, t), t))
        .collect()
}

/// The bounding-box diagonal of points (mm).
fn diagonal(points: &[Vec3]) -> f32 {
    let (a, b) = crate::frame::bounds_of(points.iter().copied());
    a.distance(b)
}

/// The copies by the fastest point of every track, with their reports.
fn fastest_stamps(
    settings: &Settings,
    input: &Input,
    frame: &Frame,
    tracks: &[Vec<usize>],
) -> Result<Planned> {
    let first = first_surfaces(input, frame, tracks);
    let spacings = first
        .iter()
        .enumerate()
        .map(|(k, pts)| settings.spacing_of(diagonal(pts), k))
        .collect::<Result<Vec<f32>>>()?;
    let motion = SceneMotion {
        input,
        frame,
        tracks,
    };
    let all: Vec<usize> = (0..tracks.len()).collect();
    let grid = pace::grid(input.range, settings.samples_per_second);
    let walked = pace::walk(&motion, &all, &spacings, &grid, settings.max_copies)?;
    let mut stamps = Vec::new();
    let mut reports = Vec::new();
    for (k, w) in walked.iter().enumerate() {
        stamps.extend(w.times.iter().map(|&time| Stamp { part: k, time }));
        reports.push(PathReport {
            part: k,
            part_name: String::new(),
            spacing_by: SpacingBy::Fastest,
            spacing_mm: w.spacing,
            length_mm: w.measured as f32,
            copies: w.times.len(),
            pace: pace_of(input.scene, w),
        });
    }
    Ok((stamps, reports, Vec::new()))
}

/// The point that set most of a walk's copies (the lowest vertex of those
/// that set as many), described.
fn pace_of(scene: &Scene, w: &pace::Walked) -> Option<Pace> {
    let mut counts: std::collections::BTreeMap<Option<usize>, usize> = Default::default();
    for p in &w.pacers {
        *counts.entry(*p).or_default() += 1;
    }
    let (&vertex, &copies) = counts
        .iter()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))?;
    let pts = &w.first.points;
    let at = vertex.map_or_else(
        || pts.iter().copied().sum::<Vec3>() / pts.len().max(1) as f32,
        |v| pts[v],
    );
    Some(Pace {
        vertex,
        copies,
        at_mm: at.to_array(),
        place: vertex.map_or_else(|| "the centre".into(), |_| place(pts, at)),
        joint: vertex.and_then(|v| joint_of(scene, w.first.part, v)),
    })
}

/// Where `p` is among `points`, in words: for each print axis, the outer
/// third it is in (left/right, front/back, bottom/top).
fn place(points: &[Vec3], p: Vec3) -> String {
    let (lo, hi) = crate::frame::bounds_of(points.iter().copied());
    let words = [["left", "right"], ["front", "back"], ["bottom", "top"]];
    let mut said: Vec<&str> = Vec::new();
    for axis in [2, 0, 1] {
        let extent = hi[axis] - lo[axis];
        if extent <= 0.0 {
            continue;
        }
        let u = (p[axis] - lo[axis]) / extent;
        if u < 1.0 / 3.0 {
            said.push(words[axis][0]);
        } else if u > 2.0 / 3.0 {
            said.push(words[axis][1]);
        }
    }
    if said.is_empty() {
        "the middle of the part".into()
    } else {
        format!("the {} of the part", said.join(" "))
    }
}

/// The joint vertex `v` of `part` follows most, if the part is skinned.
fn joint_of(scene: &Scene, part: usize, v: usize) -> Option<String> {
    let p = &scene.parts[part];
    let inf = scene.meshes[p.mesh].influences.get(v)?;
    let skin = &scene.skins[p.skin?];
    let slot =
        (0..usize::from(inf.count)).max_by(|&a, &b| inf.weights[a].total_cmp(&inf.weights[b]))?;
    let node = *skin.joints.get(usize::from(inf.joints[slot]))?;
    Some(scene.nodes[node].name.clone())
}

/// The copies along every track's centre, with their reports, and a warning
/// for each part whose centre stays put while its points move.
fn centre_stamps(
    settings: &Settings,
    input: &Input,
    frame: &Frame,
    tracks: &[Vec<usize>],
) -> Result<Planned> {
    let (stamps, mut reports) = centre::track_stamps(settings, input, frame, tracks)?;
    let first = first_surfaces(input, frame, tracks);
    let still: Vec<usize> = (0..tracks.len())
        .filter(|&k| reports[k].copies == 1)
        .collect();
    let motion = SceneMotion {
        input,
        frame,
        tracks,
    };
    let spacings: Vec<f32> = still.iter().map(|&k| reports[k].spacing_mm).collect();
    let grid = pace::grid(input.range, settings.samples_per_second);
    let walked = pace::walk(&motion, &still, &spacings, &grid, settings.max_copies);
    let mut warnings = Vec::new();
    for (i, &k) in still.iter().enumerate() {
        let n = match &walked {
            Ok(w) if w[i].times.len() > 1 => w[i].times.len().to_string(),
            Ok(_) => continue,
            Err(_) => format!("more than {}", settings.max_copies),
        };
        let text = format!(
            "the part's centre does not move; spacing by its fastest point would give {n} copies"
        );
        warnings.push(if tracks.len() == 1 {
            text
        } else {
            format!("part '{}': {text}", input.scene.parts[tracks[k][0]].name)
        });
    }
    for (k, rep) in reports.iter_mut().enumerate() {
        let c = centre::centre_of(&first[k]);
        rep.pace = (rep.copies > 1).then(|| Pace {
            vertex: None,
            copies: rep.copies - 1,
            at_mm: c.to_array(),
            place: "the centre".into(),
            joint: None,
        });
    }
    Ok((stamps, reports, warnings))
}
