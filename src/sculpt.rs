//! The whole pipeline for one sculpture: scene -> stamps -> posed solids ->
//! level set -> mesh -> checks. [`sculpt`] is what the CLI and the examples call.
//!
//! Guarantees: the voxel count is estimated before anything is allocated and
//! refused past `max_voxels`; the returned mesh has been checked
//! ([`crate::mesh::check`]) and [`Sculpture::write`] refuses to write one
//! that is not printable. Same scene + same settings = same mesh, bit for bit.

use std::path::Path;
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;

use crate::compose::{self, Differentiate, Solid, Strategy};
use crate::error::{Error, Result};
use crate::finish::{self, BaseReport, BridgeReport};
use crate::mesh::check::MeshReport;
use crate::mesh::formats::MeshFormat;
use crate::mesh::{TriMesh, export};
use crate::print::Frame;
use crate::print::{PrintReport, PrintSettings, Thickening};
use crate::progress::Progress;
use crate::scene::{Repair, Scene};
use crate::technique::spatial::{self, PathReport};
use crate::technique::{Stamp, TimeRange, temporal};
use crate::technique::{elastic, exploded};
use crate::vdb::LevelSet;

/// Which technique makes the stamps.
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
}

/// Motion elasticity, as reported.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ElasticReport {
    /// Time of the sculpture (s).
    pub at: f32,
    /// Surface particles carrying the lag.
    pub particles: usize,
    /// Largest lag displacement (mm).
    pub max_lag_mm: f32,
    /// Advection sub-steps (each at most a voxel).
    pub advection_steps: usize,
}

/// Exploded snapshots, as reported (stamps are not listed one by one).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ExplodedReport {
    /// Pieces the surface was broken into.
    pub pieces: usize,
    /// Blocks placed (pieces x copies).
    pub stamps: usize,
    /// The seed used.
    pub seed: u64,
    /// Block thickness used (mm), after clamping.
    pub thickness_mm: f32,
}

/// What bridging tubes follow between consecutive copies of a part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BridgeFrom {
    /// The path of the part's centre (the thesis's pointer to motion lines).
    #[default]
    Centre,
    /// The paths of three points on the part's surface: the points furthest
    /// ahead and behind along its motion, and its lowest point.
    Surface,
}

/// What counts as a part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PartsMode {
    /// Every node with a mesh is a part (a skinned mesh is one part).
    #[default]
    Nodes,
    /// Skinned meshes are split into one part per dominant joint.
    Joints,
}

/// How detail is chosen.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Detail {
    /// Voxel edge in millimetres.
    Voxel(f64),
    /// Voxels along the longest side.
    Resolution(u32),
}

/// What to do with parts still open after welding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum OpenParts {
    /// Fill holes with fans; parts that still have open edges become shells.
    Fill,
    /// Every part that was open in the file becomes a shell of `shell` mm.
    Shell,
}

/// Every choice of one sculpture.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Settings {
    /// Clip by name or index; `None` for the first clip (or the rest pose).
    pub clip: Option<String>,
    /// Start time (seconds); default the clip's start.
    pub from: Option<f32>,
    /// End time (seconds); default the clip's end.
    pub to: Option<f32>,
    /// Technique and its settings.
    pub technique: Technique,
    /// Longest side of the result, millimetres.
    pub size: f32,
    /// Voxel size or resolution.
    pub detail: Detail,
    /// Refuse jobs needing more narrow-band voxels than this.
    pub max_voxels: u64,
    /// Open-part strategy.
    pub open: OpenParts,
    /// Wall thickness (mm) of shells made from open parts.
    pub shell: f32,
    /// Narrow-band half width in voxels.
    pub half_width: f32,
    /// Mesher adaptivity, 0 (exact, default) ..= 1.
    pub adaptivity: f64,
    /// Rasterisation strategy.
    pub strategy: Strategy,
    /// What counts as a part.
    pub parts: PartsMode,
    /// Surface differentiation, if wanted.
    pub differentiate: Option<Differentiate>,
    /// Fillet radius (mm) where copies are unioned; 0 is the sharp union.
    pub blend: f32,
    /// Tube radius (mm) to bridge separate bodies into one, if wanted.
    pub bridge: Option<f32>,
    /// What the bridging tubes follow.
    pub bridge_from: BridgeFrom,
    /// Plinth thickness (mm) under the sculpture, if wanted.
    pub base: Option<f32>,
    /// Wall and bed checks.
    pub print: PrintSettings,
    /// Thicken walls thinner than `print.min_wall` (else only warn).
    pub thicken: bool,
    /// Reduce the mesh to at most this many triangles.
    pub max_triangles: Option<usize>,
}

/// Default `max_voxels`: about 8 GB of peak memory, a third of a 24 GB machine.
pub const DEFAULT_MAX_VOXELS: u64 = 500_000_000;

impl Default for Settings {
    fn default() -> Self {
        Self {
            clip: None,
            from: None,
            to: None,
            technique: Technique::Temporal(temporal::Settings::default()),
            size: 100.0,
            detail: Detail::Voxel(0.25),
            max_voxels: DEFAULT_MAX_VOXELS,
            open: OpenParts::Fill,
            shell: 1.0,
            half_width: crate::vdb::DEFAULT_HALF_WIDTH,
            adaptivity: 0.0,
            strategy: Strategy::Combined,
            parts: PartsMode::Nodes,
            differentiate: None,
            blend: 0.0,
            bridge: None,
            bridge_from: BridgeFrom::Centre,
            base: None,
            print: PrintSettings::default(),
            thicken: true,
            max_triangles: None,
        }
    }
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

/// One part as reported.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PartReport {
    /// Name.
    pub name: String,
    /// Surface triangles.
    pub triangles: usize,
    /// Skinned.
    pub skinned: bool,
    /// Morph targets.
    pub morph_targets: usize,
    /// How it was made solid: "closed", "filled" or "shell".
    pub solid: &'static str,
    /// Welding and hole filling.
    pub repair: Repair,
}

/// Seconds per stage.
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
}

/// Everything about one sculpture, for `--report`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    /// futurist version.
    pub futurist: String,
    /// OpenVDB version.
    pub openvdb: String,
    /// Clip index and name, if the scene has clips.
    pub clip: Option<(usize, String)>,
    /// Time range used.
    pub time_range: TimeRange,
    /// The settings as given.
    pub settings: Settings,
    /// Voxel edge used (mm).
    pub voxel_mm: f64,
    /// World -> print frame.
    pub frame: Frame,
    /// Estimated narrow-band voxels before rasterising.
    pub estimated_voxels: u64,
    /// Active voxels of the final level set.
    pub active_voxels: u64,
    /// Parts.
    pub parts: Vec<PartReport>,
    /// Every stamp.
    pub stamps: Vec<StampReport>,
    /// Copies per part.
    pub copies_per_part: Vec<usize>,
    /// Spatial snapshots: each part's path length, spacing and copies.
    pub paths: Vec<PathReport>,
    /// Exploded snapshots: pieces, stamps and seed.
    pub exploded: Option<ExplodedReport>,
    /// Motion elasticity: lag and advection.
    pub elastic: Option<ElasticReport>,
    /// Bridging, if asked for.
    pub bridge: Option<BridgeReport>,
    /// The base, if asked for.
    pub base: Option<BaseReport>,
    /// Thin walls thickened.
    pub thickening: Option<Thickening>,
    /// Mesher adaptivity used (raised by `max_triangles`).
    pub adaptivity: f64,
    /// Walls, crossings and bed.
    pub print: PrintReport,
    /// The checked mesh.
    pub mesh: MeshReport,
    /// Stage timings (s).
    pub timings: Timings,
    /// Warnings from loading and sculpting.
    pub warnings: Vec<String>,
}

/// A finished sculpture.
pub struct Sculpture {
    /// The level set.
    pub level_set: LevelSet,
    /// Its outward triangle mesh (print frame, mm).
    pub mesh: TriMesh,
    /// What was done and found.
    pub report: Report,
}

/// The clip and time range `s` selects in `scene`.
///
/// # Errors
/// An unknown clip or an empty or reversed range.
pub fn time_range(scene: &Scene, s: &Settings) -> Result<(Option<usize>, TimeRange)> {
    let clip = match &s.clip {
        Some(key) => Some(scene.find_clip(key)?),
        None if scene.clips.is_empty() => None,
        None => Some(0),
    };
    Ok((clip, resolve_range(scene, clip, s)?))
}

fn resolve_range(scene: &Scene, clip: Option<usize>, s: &Settings) -> Result<TimeRange> {
    let (start, end) = clip.map_or((0.0, 0.0), |c| (scene.clips[c].start, scene.clips[c].end));
    let from = s.from.unwrap_or(start);
    let to = s.to.unwrap_or(end);
    if !(from.is_finite() && to.is_finite()) || from > to {
        return Err(Error::Invalid(format!(
            "time range --from {from} --to {to} is empty or reversed (clip runs {start}..{end} s)"
        )));
    }
    Ok(TimeRange { from, to })
}

/// Makes the sculpture.
///
/// # Errors
/// Bad settings, an unknown clip, too many voxels, or an OpenVDB failure.
/// A mesh that fails the checks is returned, not an error: see
/// [`Sculpture::write`], which refuses it.
pub fn sculpt(scene: &Scene, s: &Settings) -> Result<Sculpture> {
    sculpt_with_progress(scene, s, &Progress::new())
}

/// [`sculpt`], reporting its stages into `progress` (for a progress bar):
/// `pose`, `rasterise`, `advect` (elastic), `finish` (blend, bridge, base),
/// then `mesh` and `check`, and `thicken`, `mesh`, `check` for each round of
/// thickening.
///
/// # Errors
/// As [`sculpt`].
pub fn sculpt_with_progress(scene: &Scene, s: &Settings, progress: &Progress) -> Result<Sculpture> {
    Error::require_positive("--size", s.size)?;
    Error::require_positive("--shell", s.shell)?;
    if scene.parts.is_empty() {
        return Err(Error::Invalid(
            "the scene has no triangle meshes to sculpt".into(),
        ));
    }
    let mut warnings = scene.warnings.clone();
    let (clip, range) = time_range(scene, s)?;
    if clip.is_none() {
        warnings.push("the file has no animation: sculpting the rest pose".into());
    }
    let voxel = match s.detail {
        Detail::Voxel(v) if v.is_finite() && v > 0.0 => v,
        Detail::Resolution(n) if n > 0 => f64::from(s.size) / f64::from(n),
        d => {
            return Err(Error::Invalid(format!(
                "bad detail {d:?}: --voxel and --resolution must be positive"
            )));
        }
    };
    let split;
    let scene = match s.parts {
        PartsMode::Nodes => scene,
        PartsMode::Joints => {
            split = scene.split_by_joints();
            &split
        }
    };

    // Open parts that become shells (exploded blocks are closed by construction).
    let shell_part: Vec<bool> = scene
        .parts
        .iter()
        .map(|p| {
            let r = &scene.meshes[p.mesh].repair;
            !matches!(s.technique, Technique::Exploded(_))
                && (!r.is_solid() || (s.open == OpenParts::Shell && !r.was_closed()))
        })
        .collect();
    let t0 = Instant::now();
    progress.begin("pose");
    let built = match &s.technique {
        Technique::Exploded(e) => {
            if s.differentiate.is_some() {
                return Err(Error::Invalid(
                    "--differentiate works with temporal and spatial snapshots, not exploded"
                        .into(),
                ));
            }
            build_exploded(scene, clip, range, e, s, voxel, &mut warnings)?
        }
        Technique::Elastic(e) => {
            if s.differentiate.is_some() {
                return Err(Error::Invalid(
                    "--differentiate works with temporal and spatial snapshots, not elastic".into(),
                ));
            }
            build_elastic(scene, clip, range, e, s, voxel, &shell_part)?
        }
        _ => build_copies(scene, clip, range, s, &shell_part, t0)?,
    };
    let Built {
        solids,
        stamp_reports,
        stamps,
        frame,
        paths,
        stepping,
        exploded,
        elastic,
    } = built;
    let pose_time = t0.elapsed().as_secs_f64() - stepping;

    let cs = compose::Settings {
        voxel,
        half_width: s.half_width,
        shell: s.shell,
        strategy: s.strategy,
    };
    let mut estimated = compose::estimate_voxels(&solids, &cs);
    if let Some(d) = &s.differentiate {
        // Wider bands for the cutters, and each copy held twice while cutting.
        let hw = compose::cutter_half_width(d, &cs)?;
        estimated = (estimated as f64 * f64::from(hw / cs.half_width) * 2.0) as u64;
    }
    if estimated > s.max_voxels {
        return Err(Error::TooManyVoxels {
            estimated,
            limit: s.max_voxels,
        });
    }
    let t1 = Instant::now();
    progress.begin("rasterise");
    Error::require_non_negative("--blend", s.blend)?;
    let mut level_set = match &s.differentiate {
        None if s.blend > 0.0 => {
            let groups = blend_groups(&stamps, &s.technique);
            compose::union_smooth(&solids, &groups, s.blend, &cs, progress)?
        }
        None => compose::union_all(&solids, &cs, progress)?,
        Some(d) => compose::differentiate(
            &solids,
            &sequences(&stamps, &s.technique, scene.parts.len()),
            d,
            &cs,
            progress,
        )?,
    };
    drop(solids);
    let rasterise = t1.elapsed().as_secs_f64();
    let t_adv = Instant::now();
    let elastic_report = match &elastic {
        Some((particles, traj)) => {
            progress.begin("advect");
            let steps = elastic::stretch(&mut level_set, particles, traj, progress)?;
            Some(ElasticReport {
                at: stamps.first().map_or(range.to, |st| st.time),
                particles: particles.lag.len(),
                max_lag_mm: particles.max_lag(traj),
                advection_steps: steps,
            })
        }
        None => None,
    };
    let advect = t_adv.elapsed().as_secs_f64();
    let t_fin = Instant::now();
    if s.bridge.is_some() || s.base.is_some() {
        progress.begin("finish");
    }
    let bridge = match s.bridge {
        Some(radius) => {
            Error::require_positive("--bridge-radius", radius)?;
            let paths = motion_paths(scene, clip, &stamps, &frame, &s.technique, s.bridge_from);
            Some(finish::bridge(
                &mut level_set,
                &paths,
                radius,
                s.blend,
                s.adaptivity,
            )?)
        }
        None => None,
    };
    let base = match s.base {
        Some(t) => {
            Error::require_positive("--base", t)?;
            Some(finish::base(
                &mut level_set,
                t,
                s.bridge.unwrap_or(1.5),
                s.blend,
                s.adaptivity,
            )?)
        }
        None => None,
    };
    let mut finish_time = t_fin.elapsed().as_secs_f64();
    // Mesh and check (the check `futurist check` runs on the written file);
    // thicken what is thin and try again, up to 4 rounds.
    let (mut mesh_time, mut check_time) = (0.0, 0.0);
    let mut thickening: Option<Thickening> = None;
    let (mesh, adaptivity, print) = loop {
        let t2 = Instant::now();
        progress.begin("mesh");
        let (mesh, adaptivity) = finish::mesh_within(&level_set, s.adaptivity, s.max_triangles)?;
        mesh_time += t2.elapsed().as_secs_f64();
        let t3 = Instant::now();
        let rounds = thickening.map_or(0, |t| t.rounds);
        progress.begin("check");
        let print = crate::print::print_check_metered(&mesh, &s.print, progress)?;
        check_time += t3.elapsed().as_secs_f64();
        if !s.thicken || rounds == 4 || !print.mesh.printable() || print.thin_points.is_empty() {
            break (mesh, adaptivity, print);
        }
        let t4 = Instant::now();
        progress.begin("thicken");
        let grown = crate::print::thicken(&mut level_set, &print)?;
        finish_time += t4.elapsed().as_secs_f64();
        let before = thickening.map_or(print.thinnest_wall, |t| t.thinnest_before);
        thickening = Some(Thickening {
            rounds: rounds + 1,
            voxels: thickening.map_or(0, |t| t.voxels) + grown,
            thinnest_before: before,
        });
    };
    let mesh_report = print.mesh.clone();
    if let Some(b) = &bridge
        && b.bodies_after > 1
    {
        warnings.push(format!(
            "bridging left {} bodies (from {}): raise --bridge-radius",
            b.bodies_after, b.bodies_before
        ));
    }
    if let Some(t) = &thickening {
        warnings.push(format!(
            "walls thinner than --min-wall {} mm (down to {:.2} mm) were thickened in {} round(s)",
            s.print.min_wall,
            t.thinnest_before.unwrap_or(0.0),
            t.rounds
        ));
    }
    for p in print
        .problems
        .iter()
        .skip(usize::from(mesh_report.failure().is_some()))
    {
        warnings.push(p.clone());
    }

    let parts = scene
        .parts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let m = &scene.meshes[p.mesh];
            PartReport {
                name: p.name.clone(),
                triangles: m.triangles.len(),
                skinned: p.skin.is_some(),
                morph_targets: m.targets.len(),
                solid: if shell_part[i] {
                    "shell"
                } else if m.repair.was_closed() {
                    "closed"
                } else {
                    "filled"
                },
                repair: m.repair.clone(),
            }
        })
        .collect::<Vec<_>>();
    for p in &parts {
        match p.solid {
            "shell" => warnings.push(format!(
                "part '{}' is open ({} open edges after filling {} holes): made a {} mm shell",
                p.name, p.repair.open_edges, p.repair.holes_filled, s.shell
            )),
            "filled" => warnings.push(format!(
                "part '{}' was open: {} holes filled ({} boundary edges)",
                p.name, p.repair.holes_filled, p.repair.boundary_edges
            )),
            _ => {}
        }
    }
    let report = Report {
        futurist: env!("CARGO_PKG_VERSION").to_string(),
        openvdb: crate::vdb::openvdb_version(),
        clip: clip.map(|c| (c, scene.clips[c].name.clone())),
        time_range: range,
        settings: s.clone(),
        voxel_mm: voxel,
        frame,
        estimated_voxels: estimated,
        active_voxels: level_set.active_voxel_count(),
        parts,
        copies_per_part: (0..scene.parts.len())
            .map(|p| stamps.iter().filter(|st| st.part == p).count())
            .collect(),
        stamps: stamp_reports,
        paths,
        elastic: elastic_report,
        exploded,
        bridge,
        base,
        thickening,
        adaptivity,
        print,
        mesh: mesh_report,
        timings: Timings {
            stamps: stepping,
            pose: pose_time,
            rasterise,
            advect,
            finish: finish_time,
            mesh: mesh_time,
            check: check_time,
        },
        warnings,
    };
    Ok(Sculpture {
        level_set,
        mesh,
        report,
    })
}

/// What a technique hands the compositor.
struct Built {
    solids: Vec<Solid>,
    stamp_reports: Vec<StampReport>,
    stamps: Vec<Stamp>,
    frame: Frame,
    paths: Vec<PathReport>,
    stepping: f64,
    exploded: Option<ExplodedReport>,
    elastic: Option<(elastic::Particles, elastic::Trajectories)>,
}

/// Temporal and spatial snapshots: whole parts at chosen times.
fn build_copies(
    scene: &Scene,
    clip: Option<usize>,
    range: TimeRange,
    s: &Settings,
    shell_part: &[bool],
    t0: Instant,
) -> Result<Built> {
    let pose_all = |stamps: &[Stamp]| -> Vec<Vec<Vec3>> {
        stamps
            .par_iter()
            .map(|st| scene.posed_points(st.part, &scene.pose(clip, st.time)))
            .collect()
    };
    let fit = |posed: &[Vec<Vec3>]| -> Result<Frame> {
        let (lo, hi) = bounds_of(posed.iter().flatten().copied());
        fit_frame(lo, hi, s.size)
    };
    let (stamps, posed, frame, paths, stepping) = match &s.technique {
        Technique::Exploded(_) | Technique::Elastic(_) => {
            return Err(Error::Invalid(
                "exploded and elastic snapshots have their own builders".into(),
            ));
        }
        Technique::Temporal(t) => {
            let stamps = temporal::stamps(t, range, scene.parts.len())?;
            let posed = pose_all(&stamps);
            let frame = fit(&posed)?;
            (stamps, posed, frame, Vec::new(), 0.0)
        }
        Technique::Spatial(t) => {
            // Fit the frame to the whole swept motion first: spacing is in its millimetres.
            let n = ((range.to - range.from) * 60.0).ceil().clamp(1.0, 2000.0) as usize;
            let probe: Vec<Stamp> = (0..=n)
                .flat_map(|i| {
                    let time = range.from + (range.to - range.from) * i as f32 / n as f32;
                    (0..scene.parts.len()).map(move |part| Stamp { part, time })
                })
                .collect();
            let frame = fit(&pose_all(&probe))?;
            let centre = |part: usize, time: f32| {
                let n = scene.meshes[scene.parts[part].mesh].positions.len();
                let pts = scene.posed_points(part, &scene.pose(clip, time));
                let sum: Vec3 = pts[..n].iter().map(|&p| frame.apply(p)).sum();
                sum / n as f32
            };
            let diagonal = |part: usize| {
                let n = scene.meshes[scene.parts[part].mesh].positions.len();
                let pts = scene.posed_points(part, &scene.pose(clip, range.from));
                let (a, b) = bounds_of(pts[..n].iter().map(|&p| frame.apply(p)));
                a.distance(b)
            };
            let (stamps, paths) = spatial::stamps(t, range, scene.parts.len(), &centre, &diagonal)?;
            let stepping = t0.elapsed().as_secs_f64();
            let posed = pose_all(&stamps);
            (stamps, posed, frame, paths, stepping)
        }
    };
    let (solids, stamp_reports) = solids_from_posed(scene, &stamps, &posed, &frame, shell_part);
    Ok(Built {
        solids,
        stamp_reports,
        stamps,
        frame,
        paths,
        stepping,
        exploded: None,
        elastic: None,
    })
}

/// Posed stamps in the print frame as solids (closed parts with their fills,
/// open ones as shells), with their report entries.
fn solids_from_posed(
    scene: &Scene,
    stamps: &[Stamp],
    posed: &[Vec<Vec3>],
    frame: &Frame,
    shell_part: &[bool],
) -> (Vec<Solid>, Vec<StampReport>) {
    let mut stamp_reports = Vec::with_capacity(stamps.len());
    let solids: Vec<Solid> = stamps
        .iter()
        .zip(posed)
        .map(|(st, pts)| {
            let mesh = &scene.meshes[scene.parts[st.part].mesh];
            let shell = shell_part[st.part];
            let n = if shell {
                mesh.positions.len()
            } else {
                pts.len()
            };
            let mapped: Vec<Vec3> = pts[..n].iter().map(|&p| frame.apply(p)).collect();
            let surface = &mapped[..mesh.positions.len()];
            stamp_reports.push(StampReport {
                part: st.part,
                part_name: scene.parts[st.part].name.clone(),
                time: st.time,
                centre_mm: (surface.iter().copied().sum::<Vec3>() / surface.len() as f32)
                    .to_array(),
            });
            let triangles: Vec<u32> = if shell {
                mesh.triangles.iter().flatten().copied().collect()
            } else {
                mesh.solid_triangles().flatten().collect()
            };
            Solid {
                points: mapped.iter().flat_map(|p| p.to_array()).collect(),
                triangles,
                closed: !shell,
            }
        })
        .collect();
    (solids, stamp_reports)
}

/// Motion elasticity: all parts at `at`, with surface particles whose lags
/// the compositor applies by advection after rasterising.
#[allow(clippy::too_many_arguments)]
fn build_elastic(
    scene: &Scene,
    clip: Option<usize>,
    range: TimeRange,
    e: &elastic::Settings,
    s: &Settings,
    voxel: f64,
    shell_part: &[bool],
) -> Result<Built> {
    Error::require_non_negative("--stretch", e.stretch)?;
    Error::require_positive("--falloff", e.falloff)?;
    let at = e.at.unwrap_or(range.to);
    if !at.is_finite() {
        return Err(Error::Invalid(format!(
            "--at must be a time in seconds, got {at}"
        )));
    }
    let stamps: Vec<Stamp> = (0..scene.parts.len())
        .map(|part| Stamp { part, time: at })
        .collect();
    let pose_parts = |t: f32| -> Vec<Vec<Vec3>> {
        let pose = scene.pose(clip, t);
        (0..scene.parts.len())
            .map(|p| scene.posed_points(p, &pose))
            .collect()
    };
    // The frame: the motion over the fit range (default: the lag window).
    let fit = e.fit.unwrap_or(TimeRange {
        from: at - e.stretch,
        to: at,
    });
    let probes = ((fit.to - fit.from) * 60.0).ceil().clamp(1.0, 2000.0) as usize;
    let (mut lo, mut hi) = bounds_of(std::iter::empty());
    for k in 0..=probes {
        let t = fit.from + (fit.to - fit.from) * k as f32 / probes as f32;
        let (a, b) = bounds_of(pose_parts(t).into_iter().flatten());
        lo = lo.min(a);
        hi = hi.max(b);
    }
    let frame = fit_frame(lo, hi, s.size)?;
    let posed = pose_parts(at);
    let (solids, stamp_reports) = solids_from_posed(scene, &stamps, &posed, &frame, shell_part);

    // Trajectories of every solid point over [at - stretch, at], all parts in one index space.
    let mapped = |t: f32| -> Vec<Vec3> {
        pose_parts(t)
            .into_iter()
            .flatten()
            .map(|p| frame.apply(p))
            .collect()
    };
    let j = ((e.stretch * 120.0).ceil() as usize).clamp(1, 256);
    let samples: Vec<Vec<Vec3>> = (0..=j)
        .map(|k| mapped(at - e.stretch * k as f32 / j as f32))
        .collect();
    let h = 1.0 / 120.0;
    let (ahead, behind) = (mapped(at + h), mapped(at - h));
    let velocity: Vec<Vec3> = ahead
        .iter()
        .zip(&behind)
        .map(|(a, b)| (*a - *b) / (2.0 * h))
        .collect();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut base = 0u32;
    for (p, part) in scene.parts.iter().enumerate() {
        let mesh = &scene.meshes[part.mesh];
        let local: Vec<[u32; 3]> = mesh.solid_triangles().collect();
        // Outward normals whatever the file's winding: flip a part whose solid is inside out.
        let pts = &samples[0][base as usize..base as usize + posed[p].len()];
        let vol: f32 = local
            .iter()
            .map(|t| pts[t[0] as usize].dot(pts[t[1] as usize].cross(pts[t[2] as usize])))
            .sum();
        tris.extend(local.iter().map(|t| {
            let t = t.map(|i| i + base);
            if vol < 0.0 { [t[0], t[2], t[1]] } else { t }
        }));
        base += posed[p].len() as u32;
    }
    let particles = elastic::Particles::sample(&tris, &samples[0], &velocity, voxel as f32, e);
    let traj = elastic::Trajectories {
        samples,
        span: e.stretch,
    };
    Ok(Built {
        solids,
        stamp_reports,
        stamps,
        frame,
        paths: Vec::new(),
        stepping: 0.0,
        exploded: None,
        elastic: Some((particles, traj)),
    })
}

/// Exploded snapshot: blocks over surface pieces, each at its own times.
fn build_exploded(
    scene: &Scene,
    clip: Option<usize>,
    range: TimeRange,
    e: &exploded::Settings,
    s: &Settings,
    voxel: f64,
    warnings: &mut Vec<String>,
) -> Result<Built> {
    let pieces = exploded::pieces(scene, e.piece_size);
    let stamps = exploded::stamps(e, range, pieces.len())?;
    let local: Vec<(Vec<u32>, Vec<[u32; 3]>)> = pieces
        .iter()
        .map(|pc| {
            let tris = &scene.meshes[scene.parts[pc.part].mesh].triangles;
            let mut verts: Vec<u32> = pc
                .triangles
                .iter()
                .flat_map(|&t| tris[t as usize])
                .collect();
            verts.sort_unstable();
            verts.dedup();
            let at = |v: u32| verts.binary_search(&v).expect("vertex of the piece") as u32;
            let lt = pc
                .triangles
                .iter()
                .map(|&t| tris[t as usize].map(at))
                .collect();
            (verts, lt)
        })
        .collect();
    let posed: Vec<Vec<Vec3>> = stamps
        .par_iter()
        .map(|st| {
            let pc = &pieces[st.piece as usize];
            let pose = scene.pose(clip, st.time);
            let f = scene.vertex_poser(pc.part, &pose);
            local[st.piece as usize]
                .0
                .iter()
                .map(|&v| f(v as usize))
                .collect()
        })
        .collect();
    let (lo, hi) = bounds_of(posed.iter().flatten().copied());
    let frame = fit_frame(lo, hi, s.size)?;
    let min_thickness = (2.0 * voxel) as f32;
    let thickness = if e.thickness < min_thickness {
        warnings.push(format!(
            "--thickness {} mm is thinner than two voxels: blocks made {min_thickness:.3} mm thick so they show up",
            e.thickness
        ));
        min_thickness
    } else {
        e.thickness
    };
    let solids: Vec<Solid> = stamps
        .par_iter()
        .zip(&posed)
        .map(|(st, pts)| {
            let mapped: Vec<Vec3> = pts.iter().map(|&p| frame.apply(p)).collect();
            exploded::block(&mapped, &local[st.piece as usize].1, thickness, st.scale)
        })
        .collect();
    let exploded = ExplodedReport {
        pieces: pieces.len(),
        stamps: stamps.len(),
        seed: e.seed,
        thickness_mm: thickness,
    };
    let stamps = stamps
        .iter()
        .map(|st| Stamp {
            part: pieces[st.piece as usize].part,
            time: st.time,
        })
        .collect();
    Ok(Built {
        solids,
        stamp_reports: Vec::new(),
        stamps,
        frame,
        paths: Vec::new(),
        stepping: 0.0,
        exploded: Some(exploded),
        elastic: None,
    })
}

/// Groups of solids that are fused smoothly with each other under `--blend`:
/// a copy per time (temporal, elastic), a stamp each (spatial), a copy index
/// (exploded: the k-th copy of every piece together).
fn blend_groups(stamps: &[Stamp], technique: &Technique) -> Vec<Vec<usize>> {
    match technique {
        Technique::Temporal(_) | Technique::Elastic(_) => sequences(stamps, technique, 0)
            .into_iter()
            .next()
            .unwrap_or_default(),
        Technique::Spatial(_) => (0..stamps.len()).map(|i| vec![i]).collect(),
        Technique::Exploded(e) => {
            let n = e.copies.max(1);
            (0..n)
                .map(|k| (k..stamps.len()).step_by(n).collect())
                .collect()
        }
    }
}

/// The path of each part's centre between its consecutive stamps (print mm),
/// for bridging along the motion. None for exploded snapshots (their pieces
/// are joined by straight tubes) or a single time.
fn motion_paths(
    scene: &Scene,
    clip: Option<usize>,
    stamps: &[Stamp],
    frame: &Frame,
    technique: &Technique,
    from: BridgeFrom,
) -> Vec<Vec<Vec3>> {
    if matches!(technique, Technique::Exploded(_)) {
        return Vec::new();
    }
    let surface = |part: usize, t: f32| -> Vec<Vec3> {
        let n = scene.meshes[scene.parts[part].mesh].positions.len();
        let pts = scene.posed_points(part, &scene.pose(clip, t));
        pts[..n].iter().map(|&p| frame.apply(p)).collect()
    };
    let mut out = Vec::new();
    for part in 0..scene.parts.len() {
        // The vertices whose paths the tubes follow (None: the centre).
        let tracked: Option<Vec<usize>> = match from {
            BridgeFrom::Centre => None,
            BridgeFrom::Surface => {
                let mut times: Vec<f32> = stamps
                    .iter()
                    .filter(|st| st.part == part)
                    .map(|st| st.time)
                    .collect();
                times.sort_by(f32::total_cmp);
                let (Some(&a), Some(&b)) = (times.first(), times.last()) else {
                    continue;
                };
                let (p0, p1) = (surface(part, a), surface(part, b));
                let mean = |v: &[Vec3]| v.iter().copied().sum::<Vec3>() / v.len().max(1) as f32;
                let dir = (mean(&p1) - mean(&p0)).normalize_or(Vec3::X);
                let by = |f: &dyn Fn(Vec3) -> f32| {
                    (0..p0.len())
                        .max_by(|&i, &j| f(p0[i]).total_cmp(&f(p0[j])))
                        .unwrap_or(0)
                };
                let mut v = vec![by(&|p| p.dot(dir)), by(&|p| -p.dot(dir)), by(&|p| -p.z)];
                v.dedup();
                Some(v)
            }
        };
        let centre = |t: f32| -> Vec<Vec3> {
            let pts = surface(part, t);
            match &tracked {
                None => vec![pts.iter().copied().sum::<Vec3>() / pts.len().max(1) as f32],
                Some(v) => v.iter().map(|&i| pts[i]).collect(),
            }
        };
        let mut times: Vec<f32> = stamps
            .iter()
            .filter(|st| st.part == part)
            .map(|st| st.time)
            .collect();
        times.sort_by(f32::total_cmp);
        times.dedup();
        for w in times.windows(2) {
            let samples: Vec<Vec<Vec3>> = (0..=24)
                .map(|k| centre(w[0] + (w[1] - w[0]) * k as f32 / 24.0))
                .collect();
            for track in 0..samples[0].len() {
                out.push(samples.iter().map(|s| s[track]).collect());
            }
        }
    }
    out
}

/// Axis-aligned bounds of points (infinite for none).
/// The print frame for posed world bounds; refuses non-finite ones (which a
/// broken skin or animation makes).
fn fit_frame(lo: Vec3, hi: Vec3, size: f32) -> Result<Frame> {
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(Error::Invalid(
            "posed geometry is not finite (bad skin or animation data)".into(),
        ));
    }
    Ok(Frame::fit(lo, hi, size))
}

fn bounds_of(points: impl Iterator<Item = Vec3>) -> (Vec3, Vec3) {
    points.fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(a, b), p| (a.min(p), b.max(p)),
    )
}

/// Stamps grouped for differentiation: sequences of copies, each copy the
/// stamps at one time. Temporal: one sequence, a copy per time (all parts).
/// Spatial: a sequence per part, a copy per stamp.
fn sequences(stamps: &[Stamp], technique: &Technique, parts: usize) -> Vec<Vec<Vec<usize>>> {
    match technique {
        Technique::Temporal(_) => {
            let mut seq: Vec<Vec<usize>> = Vec::new();
            for (i, st) in stamps.iter().enumerate() {
                match seq.last_mut() {
                    Some(copy) if stamps[copy[0]].time == st.time => copy.push(i),
                    _ => seq.push(vec![i]),
                }
            }
            vec![seq]
        }
        Technique::Exploded(_) | Technique::Elastic(_) => Vec::new(),
        Technique::Spatial(_) => (0..parts)
            .map(|p| {
                (0..stamps.len())
                    .filter(|&i| stamps[i].part == p)
                    .map(|i| vec![i])
                    .collect()
            })
            .collect(),
    }
}

/// Output formats, chosen by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// A mesh file (STL, 3MF, OBJ, PLY, GLB).
    Mesh(MeshFormat),
    /// OpenVDB level set.
    Vdb,
}

impl Format {
    /// The format for `path`'s extension.
    ///
    /// # Errors
    /// An unknown or missing extension.
    pub fn from_path(path: &Path) -> Result<Self> {
        if let Some(m) = MeshFormat::from_path(path) {
            return Ok(Format::Mesh(m));
        }
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("vdb") => Ok(Format::Vdb),
            other => Err(Error::Invalid(format!(
                "{}: unknown output format {:?} (use .stl, .3mf, .obj, .ply, .glb or .vdb)",
                path.display(),
                other.unwrap_or("")
            ))),
        }
    }
}

impl Sculpture {
    /// Writes the sculpture to `path` (format by extension), atomically.
    ///
    /// # Errors
    /// Unknown extension; a mesh that is not printable ([`Error::NotPrintable`]);
    /// I/O errors. Nothing is left at `path` on error.
    pub fn write(&self, path: &Path) -> Result<()> {
        let format = Format::from_path(path)?;
        if let Some(why) = self.report.mesh.failure() {
            return Err(Error::NotPrintable(why));
        }
        match format {
            Format::Mesh(m) => export::write_atomic(path, &m.bytes(&self.mesh)),
            Format::Vdb => {
                export::write_atomic_with(path, |tmp| self.level_set.write_vdb(tmp, "futurist"))
            }
        }
    }
}
