//! The whole pipeline for one sculpture, as a short list of stages:
//! settings (validated before any work) -> technique plan -> estimate ->
//! compose (rasterise, CSG, smooth union) -> advect (elasticity) -> finish
//! (bridge, base, mesh -> check -> thicken) -> report. [`sculpt`] is what
//! the CLI and the examples call.
//!
//! Guarantees: every setting is checked before anything is posed; the voxel
//! count is estimated before anything is allocated and refused past
//! `max_voxels`; the returned mesh has been checked ([`crate::mesh::check`])
//! and [`Sculpture::write`] refuses to write one that is not printable. Same
//! scene + same settings = same mesh, bit for bit.

pub mod place;
pub mod recipe;
mod report;
pub mod schema;
mod settings;

use std::path::Path;
use std::time::Instant;

pub use crate::progress::Timings;
pub use crate::technique::elastic::ElasticReport;
pub use crate::technique::exploded::ExplodedReport;
pub use crate::technique::pose::BridgeFrom;
pub use crate::technique::sweep::SweepReport;
pub use crate::technique::{StampReport, Technique};
pub use report::{PartReport, Report};
pub use settings::{
    DEFAULT_FPS, DEFAULT_MAX_VOXELS, DEFAULT_PALETTE, DEFAULT_SHELL, DEFAULT_SIZE, DEFAULT_VOXEL,
    Detail, MAX_FRAMES, MESHING_HALF_WIDTH, OpenParts, PartsMode, Settings, elastic_sequence,
    time_range,
};

use crate::colour::palette::{Palette, Rgb};
use crate::error::{Error, Result};
use crate::mesh::formats::{MeshFormat, Part};
use crate::mesh::{TriMesh, export};
use crate::progress::Progress;
use crate::scene::Scene;
use crate::technique::{Input, pose};
use crate::vdb::LevelSet;

/// A finished sculpture.
pub struct Sculpture {
    /// The level set.
    pub level_set: LevelSet,
    /// Its outward triangle mesh (print frame, mm).
    pub mesh: TriMesh,
    /// The time of every vertex of `mesh` (`--colour time`).
    pub times: Option<Vec<f32>>,
    /// The sculpture cut into time bands (`--colour bands N`).
    pub bands: Vec<crate::colour::bands::Band>,
    /// The plan's posed solids in time order, for the see-through and
    /// edges previews ([`crate::render::Style`]).
    pub copies: crate::render::Copies,
    /// What was done and found.
    pub report: Report,
}

/// Makes the sculpture, reporting its stages into `progress` (for a
/// progress bar; [`Progress::new`] when nobody watches) and stopping with
/// [`Error::Cancelled`] when it is cancelled: `pose`, `rasterise`, `advect`
/// (elastic), `mesh`, `finish` (bridging bodies apart, re-meshing as it
/// joins them; a base), `mesh` again after a base, and `check`, and
/// `thicken`, `mesh`, `check` for each round of thickening.
///
/// # Errors
/// Bad settings, an unknown clip, too many voxels, cancellation, or an
/// OpenVDB failure. A mesh that fails the checks is returned, not an
/// error: see [`Sculpture::write`], which refuses it.
pub fn sculpt(scene: &Scene, s: &Settings, progress: &Progress) -> Result<Sculpture> {
    s.validate()?;
    if scene.parts.is_empty() {
        return Err(Error::Invalid(
            "the scene has no triangle meshes to sculpt".into(),
        ));
    }
    let (clip, range) = time_range(scene, s)?;
    let split;
    let scene = match s.parts {
        PartsMode::Nodes => scene,
        PartsMode::Joints => {
            split = scene.split_by_joints();
            &split
        }
    };
    let shell_part = shell_parts(scene, s);
    let voxel = s.voxel()?;
    let input = Input {
        scene,
        clip,
        range,
        breaks: s.colour.breaks(range),
        size: s.size,
        voxel,
        shell_part: &shell_part,
        shell: s.shell,
        min_wall: s.print.min_wall,
        dust_floor: crate::finish::dust_floor(s.print.min_wall, voxel),
        rounding: crate::finish::rounding(s.print.min_wall, s.thicken, voxel),
    };
    let mut timings = Timings::default();
    let t = Instant::now();
    progress.begin("pose");
    let mut plan = s.technique.plan(&input)?;
    progress.checkpoint()?;
    timings.stamps = plan.stepping;
    timings.pose = t.elapsed().as_secs_f64() - plan.stepping;
    let composed = compose(&plan, s, progress, &mut timings)?;
    let paths = || match s.bridge {
        Some(_) if plan.bridge_along_motion => {
            pose::motion_paths(&input, &plan.stamps, &plan.frame, s.bridge_from)
        }
        _ => Vec::new(),
    };
    let finished = crate::finish::finish(
        composed.level_set,
        &paths,
        &s.finish(),
        progress,
        &mut timings,
    )?;
    let t = Instant::now();
    let cs = s.compose()?;
    let coloured =
        crate::colour::colour(&plan, &finished, &colour_input(&input, s, &cs), progress)?;
    timings.colour = t.elapsed().as_secs_f64();
    let facts = report::Facts {
        input: &input,
        settings: s,
        estimated_voxels: composed.estimated_voxels,
        elastic: composed.elastic,
        timings,
    };
    let reach = colour_input(&input, s, &cs).reach as f32 + s.blend;
    let palette = Palette::parse(&s.palette)?;
    let copies = crate::render::Copies::from_plan(&mut plan, input.range, &palette, reach);
    let report = report::assemble(facts, plan, &finished, &coloured);
    Ok(Sculpture {
        level_set: finished.level_set,
        mesh: finished.mesh,
        times: coloured.times,
        bands: coloured.bands,
        copies,
        report,
    })
}

/// What the colour stage needs: the reach of its search covers how far the
/// surface may lie from the solid it came from (half a shell, an exploded
/// block's rounding, a wall thickened to `--min-wall`), plus two voxels.
fn colour_input<'a>(
    input: &Input,
    s: &Settings,
    compose: &'a crate::compose::Settings,
) -> crate::colour::ColourInput<'a> {
    let shell = if input.shell_part.iter().any(|&o| o) {
        0.5 * input.shell
    } else {
        0.0
    };
    let offset = shell.max(input.rounding).max(0.5 * input.min_wall);
    crate::colour::ColourInput {
        colouring: s.colour,
        range: input.range,
        compose,
        min_wall: input.min_wall,
        floor_mm3: input.dust_floor,
        reach: f64::from(offset) + 2.0 * input.voxel,
    }
}

/// The composed level set, before finishing.
struct Composed {
    level_set: LevelSet,
    estimated_voxels: u64,
    elastic: Option<ElasticReport>,
}

/// Estimates the voxels (refusing past `max_voxels`), composes the plan's
/// solids and applies its advection.
fn compose(
    plan: &crate::technique::Plan,
    s: &Settings,
    progress: &Progress,
    timings: &mut Timings,
) -> Result<Composed> {
    let cs = s.compose()?;
    let estimated_voxels = s.colour.voxel_factor(crate::compose::estimate(plan, &cs)?);
    if estimated_voxels > s.max_voxels {
        return Err(Error::TooManyVoxels {
            estimated: estimated_voxels,
            limit: s.max_voxels,
        });
    }
    let t = Instant::now();
    progress.begin("rasterise");
    let mut level_set = crate::compose::compose(plan, &cs, progress)?;
    progress.checkpoint()?;
    timings.rasterise = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let elastic = match &plan.advection {
        Some(a) => {
            progress.begin("advect");
            Some(a.apply(&mut level_set, s.max_voxels, progress)?)
        }
        None => None,
    };
    timings.advect = t.elapsed().as_secs_f64();
    Ok(Composed {
        level_set,
        estimated_voxels,
        elastic,
    })
}

/// For every part: rasterise it as a shell. Open parts that filling could
/// not close become shells, and with [`OpenParts::Shell`] every part that
/// was open in the file; exploded blocks are closed by construction.
fn shell_parts(scene: &Scene, s: &Settings) -> Vec<bool> {
    scene
        .parts
        .iter()
        .map(|p| {
            let r = &scene.meshes[p.mesh].repair;
            s.technique.stamps_whole_parts()
                && (!r.is_solid() || (s.open == OpenParts::Shell && !r.was_closed()))
        })
        .collect()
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
    ///
    /// With time as colour: `--colour time` writes vertex colours (not
    /// STL, which holds none); `--colour bands` writes one object of a part
    /// per band (3MF, GLB, OBJ; PLY as one mesh coloured by band), or for
    /// STL the whole sculpture at `path` and each band beside it
    /// ([`Sculpture::band_paths`]). A `.vdb` is always the whole level set.
    pub fn write(&self, path: &Path) -> Result<()> {
        let format = Format::from_path(path)?;
        if let Some(why) = self.report.mesh.failure() {
            return Err(Error::NotPrintable(why));
        }
        if let Some((k, b)) = self
            .bands
            .iter()
            .enumerate()
            .find(|(_, b)| !b.print.printable())
        {
            return Err(Error::NotPrintable(format!(
                "band {} {}",
                k + 1,
                b.print.problems.join("; ")
            )));
        }
        let m = match format {
            Format::Vdb => {
                return export::write_atomic_with(path, |tmp| {
                    self.level_set.write_vdb_full_band(tmp, "futurist")
                });
            }
            Format::Mesh(m) => m,
        };
        let palette = Palette::parse(&self.report.settings.palette)?;
        if !self.bands.is_empty() {
            let colours = palette.bands(self.bands.len());
            let parts: Vec<Part> = self
                .bands
                .iter()
                .zip(&colours)
                .enumerate()
                .map(|(k, (b, &colour))| Part {
                    name: format!("band {} ({:.2}-{:.2} s)", k + 1, b.from, b.to),
                    mesh: &b.mesh,
                    colour,
                })
                .collect();
            if m != MeshFormat::Stl {
                return export::write_atomic(path, &m.parts_bytes(&parts)?);
            }
            for (p, part) in self.band_paths(path).iter().zip(&parts) {
                export::write_atomic_with(p, |tmp| m.write_file(part.mesh, tmp))?;
            }
        } else if let Some(times) = &self.times {
            let colours = crate::colour::paint(times, self.report.time_range, &palette);
            let base = palette.at(0.5);
            return export::write_atomic(path, &m.coloured_bytes(&self.mesh, &colours, base)?);
        }
        export::write_atomic_with(path, |tmp| m.write_file(&self.mesh, tmp))
    }

    /// The files a band's STL goes to beside `path` (`out_band1.stl`, ...);
    /// empty without bands or for other formats.
    pub fn band_paths(&self, path: &Path) -> Vec<std::path::PathBuf> {
        match MeshFormat::from_path(path) {
            Some(MeshFormat::Stl) if !self.bands.is_empty() => {
                crate::mesh::formats::band_paths(path, self.bands.len())
            }
            _ => Vec::new(),
        }
    }

    /// The mesh a preview shows and the colour of each of its vertices: the
    /// sculpture coloured by time, its bands each in its colour, or the
    /// plain sculpture (`None`).
    ///
    /// # Errors
    /// A palette that does not parse.
    pub fn preview(&self) -> Result<(std::borrow::Cow<'_, TriMesh>, Option<Vec<Rgb>>)> {
        let palette = Palette::parse(&self.report.settings.palette)?;
        if !self.bands.is_empty() {
            let colours = palette.bands(self.bands.len());
            let mut mesh = TriMesh::default();
            let mut per_vertex = Vec::new();
            for (b, &c) in self.bands.iter().zip(&colours) {
                mesh.append(&b.mesh);
                per_vertex.extend(std::iter::repeat_n(c, b.mesh.positions.len()));
            }
            return Ok((std::borrow::Cow::Owned(mesh), Some(per_vertex)));
        }
        let colours = self
            .times
            .as_ref()
            .map(|t| crate::colour::paint(t, self.report.time_range, &palette));
        Ok((std::borrow::Cow::Borrowed(&self.mesh), colours))
    }
}

/// Writes `mesh` (or, for `.vdb`, `ls`) to `path` atomically, unless
/// `failure` says the mesh is not printable.
fn write_solid(path: &Path, mesh: &TriMesh, ls: &LevelSet, failure: Option<String>) -> Result<()> {
    let format = Format::from_path(path)?;
    if let Some(why) = failure {
        return Err(Error::NotPrintable(why));
    }
    match format {
        Format::Mesh(m) => export::write_atomic_with(path, |tmp| m.write_file(mesh, tmp)),
        Format::Vdb => {
            export::write_atomic_with(path, |tmp| ls.write_vdb_full_band(tmp, "futurist"))
        }
    }
}
