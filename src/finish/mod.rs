//! The finishing stage: from the composed level set to one checked mesh.
//! Bridging tubes ([`bridge`]), a base ([`base`]), then the mesh -> check ->
//! thicken loop ([`thicken`]), all on one [`Finishing`] state that meshes the
//! solid once per change and hands that mesh along.
//!
//! Guarantees: the returned mesh is the mesh of the returned level set, and
//! the returned print report is the check of that mesh.

pub mod base;
pub mod bridge;
pub mod mesh;
pub mod thicken;

use glam::Vec3;

use crate::compose::smooth_union_into;
use crate::error::Result;
use crate::mesh::TriMesh;
use crate::print::{PrintReport, PrintSettings};
use crate::progress::{Progress, Timings};
use crate::vdb::LevelSet;

pub use base::BaseReport;
pub use bridge::BridgeReport;
pub use thicken::Thickening;

/// The default radius (mm) of base struts when no bridge radius is given.
pub const DEFAULT_STRUT_RADIUS: f32 = 1.5;

/// A level set and, once asked for, its mesh: made once per change of the
/// solid, so bridging, the base and the checks share it.
pub struct Finishing {
    ls: LevelSet,
    mesh: Option<TriMesh>,
    adaptivity: f64,
    adaptivity_used: f64,
    max_triangles: Option<usize>,
}

impl Finishing {
    /// The state for `ls`, meshed at `adaptivity` within `max_triangles`.
    pub fn new(ls: LevelSet, adaptivity: f64, max_triangles: Option<usize>) -> Self {
        Self {
            ls,
            mesh: None,
            adaptivity,
            adaptivity_used: adaptivity,
            max_triangles,
        }
    }

    /// The level set as it stands.
    pub fn level_set(&self) -> &LevelSet {
        &self.ls
    }

    /// Voxel edge (mm).
    pub fn voxel(&self) -> f64 {
        self.ls.voxel_size()
    }

    /// The mesh of the level set as it stands (made if the solid changed).
    ///
    /// # Errors
    /// An OpenVDB failure, or a triangle budget no mesh meets.
    pub fn mesh(&mut self) -> Result<&TriMesh> {
        if self.mesh.is_none() {
            let (m, a) = mesh::mesh_within(&self.ls, self.adaptivity, self.max_triangles)?;
            self.adaptivity_used = a;
            self.mesh = Some(m);
        }
        Ok(self.mesh.get_or_insert_with(TriMesh::default))
    }

    /// The level set and its mesh together.
    ///
    /// # Errors
    /// As [`Finishing::mesh`].
    pub fn solid(&mut self) -> Result<(&LevelSet, &TriMesh)> {
        self.mesh()?;
        Ok((&self.ls, self.mesh.get_or_insert_with(TriMesh::default)))
    }

    /// Changes the solid through `f`; its mesh is made again when next asked.
    ///
    /// # Errors
    /// Whatever `f` returns.
    pub fn edit<T>(&mut self, f: impl FnOnce(&mut LevelSet) -> Result<T>) -> Result<T> {
        self.mesh = None;
        f(&mut self.ls)
    }

    /// Unions `other` in, with a fillet of `blend` when it is positive (on
    /// bands widened to cover it, renormalised back to this band after).
    ///
    /// # Errors
    /// A blend wider than a band can hold, or an OpenVDB failure.
    pub fn union(&mut self, other: LevelSet, blend: f32) -> Result<()> {
        self.edit(|ls| {
            if blend <= 0.0 {
                return ls.csg_union(other);
            }
            let hw = ls.half_width();
            let mut wide = ls.try_clone()?;
            smooth_union_into(&mut wide, &other, blend)?;
            *ls = wide.rebuild(0.0, hw)?;
            Ok(())
        })
    }
}

/// Settings of the finishing stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Tube radius (mm) to bridge separate bodies into one, if wanted.
    pub bridge: Option<f32>,
    /// Plinth thickness (mm), if wanted.
    pub base: Option<f32>,
    /// Fillet radius (mm) of tubes and base; 0 is sharp.
    pub blend: f32,
    /// Mesher adaptivity, 0 ..= 1.
    pub adaptivity: f64,
    /// Triangle budget.
    pub max_triangles: Option<usize>,
    /// Wall and bed checks.
    pub print: PrintSettings,
    /// Thicken walls thinner than `print.min_wall`.
    pub thicken: bool,
}

/// What the finishing stage made.
pub struct Finished {
    /// The final level set.
    pub level_set: LevelSet,
    /// Its checked mesh.
    pub mesh: TriMesh,
    /// Adaptivity used (raised by the triangle budget).
    pub adaptivity: f64,
    /// The check of `mesh`.
    pub print: PrintReport,
    /// Bridging, if asked for.
    pub bridge: Option<BridgeReport>,
    /// The base, if asked for.
    pub base: Option<BaseReport>,
    /// Thin walls thickened.
    pub thickening: Option<Thickening>,
}

/// Bridges (along `paths` first), adds the base, meshes, checks and
/// thickens; times go into `timings` (`finish`, `mesh`, `check`).
///
/// # Errors
/// An OpenVDB failure, or a triangle budget no mesh meets.
pub fn finish(
    ls: LevelSet,
    paths: &[Vec<Vec3>],
    s: &Settings,
    progress: &Progress,
    timings: &mut Timings,
) -> Result<Finished> {
    let t = std::time::Instant::now();
    let mut state = Finishing::new(ls, s.adaptivity, s.max_triangles);
    if s.bridge.is_some() || s.base.is_some() {
        progress.begin("finish");
    }
    let bridge = match s.bridge {
        Some(radius) => Some(bridge::bridge(&mut state, paths, radius, s.blend)?),
        None => None,
    };
    let strut = s.bridge.unwrap_or(DEFAULT_STRUT_RADIUS);
    let base = match s.base {
        Some(thickness) => Some(base::base(&mut state, thickness, strut, s.blend)?),
        None => None,
    };
    timings.finish += t.elapsed().as_secs_f64();
    let (print, thickening) =
        thicken::check_and_thicken(&mut state, &s.print, s.thicken, progress, timings)?;
    state.mesh()?;
    Ok(Finished {
        mesh: state.mesh.take().unwrap_or_default(),
        adaptivity: state.adaptivity_used,
        level_set: state.ls,
        print,
        bridge,
        base,
        thickening,
    })
}
