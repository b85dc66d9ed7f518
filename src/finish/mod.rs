//! The finishing stage: from the composed level set to one checked mesh.
//! Bridging tubes ([`bridge`]), a base ([`base`]), then the mesh -> check ->
//! thicken loop ([`thicken`]), all on one [`Finishing`] state that meshes the
//! solid once per change and hands that mesh along.
//!
//! Guarantees: the returned mesh is the guaranteed mesh of the returned level
//! set ([`crate::mesh::solid::mesh_clean`]) or its reduction
//! ([`crate::mesh::simplify`]: within the tolerance of it both ways, closed,
//! 2-manifold, outward, no crossing, the same bodies, all measured before it
//! is returned; otherwise the full mesh with a warning), and the returned
//! print report is the check of that mesh, its walls probed on the full
//! mesh (see [`thicken`]). With bridging on
//! (the default), bodies the tubes could not join are stood on a base with
//! a strut from each, so the sculpture is one piece; a solid that is one
//! body already is meshed once and left as it is.

pub mod base;
pub mod bridge;
pub mod reduce;
pub mod thicken;

use glam::Vec3;

use crate::compose::smooth_union_into;
use crate::error::{Error, Result};
use crate::mesh::TriMesh;
use crate::mesh::check::MeshReport;
use crate::mesh::simplify::Shape;
use crate::mesh::solid::{CleanReport, CleanSettings, mesh_clean};
use crate::print::{PrintReport, PrintSettings};
use crate::progress::{Progress, Timings};
use crate::vdb::LevelSet;

pub use crate::mesh::simplify::Reduction;
pub use base::BaseReport;
pub use bridge::BridgeReport;
pub use thicken::Thickening;

/// The tolerance, in voxels, a triangle budget may spend when no tolerance
/// is given.
pub const BUDGET_TOLERANCE_VOXELS: f64 = 1.0;

/// The default radius (mm) of base struts when no bridge radius is given.
pub const DEFAULT_STRUT_RADIUS: f32 = 1.5;

/// The smallest body (mm³) a printer can make with walls of `min_wall`:
/// twice the cube of the wall, and at least 8 voxels (a 2-voxel cube) when
/// there is no wall limit.
pub fn dust_floor(min_wall: f32, voxel: f64) -> f64 {
    (2.0 * f64::from(min_wall).powi(3)).max(8.0 * voxel.powi(3))
}

/// The radius (mm) a solid built printable by construction holds in every
/// point (exploded blocks, see [`crate::compose::Solid::rounding`]): half
/// `min_wall` and a quarter voxel, so the walls' sampling does not find a
/// wall of exactly the limit thin; 0 when thin walls are kept or there is
/// no limit.
pub fn rounding(min_wall: f32, thicken: bool, voxel: f64) -> f32 {
    if thicken && min_wall > 0.0 {
        0.5 * min_wall + 0.25 * voxel as f32
    } else {
        0.0
    }
}

/// A level set and, once asked for, its mesh: made once per change of the
/// solid, so bridging, the base and the checks share it. The mesh is the
/// guaranteed one ([`crate::mesh::solid`]): dust removed and cavities
/// filled in the level set first, then closed and 2-manifold by
/// construction.
pub struct Finishing {
    ls: LevelSet,
    mesh: Option<TriMesh>,
    shape: Shape,
    clean: CleanSettings,
    cleaned: Cleaning,
}

/// What cleaning removed, over every meshing of a sculpture.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Cleaning {
    /// Bodies too small to print that were removed.
    pub dust_removed: usize,
    /// Their volume (mm³).
    pub dust_volume_mm3: f64,
    /// Sealed cavities filled.
    pub cavities_filled: usize,
    /// Their volume (mm³).
    pub cavities_filled_mm3: f64,
    /// Cavities kept (surface differentiation's).
    pub cavities_kept: usize,
    /// Voxels added so that the surface is a 2-manifold.
    pub manifold_flips: usize,
    /// The floor (mm³) under which a body is dust.
    pub floor_mm3: f64,
}

impl Cleaning {
    fn add(&mut self, r: &CleanReport) {
        self.dust_removed += r.dust_removed;
        self.dust_volume_mm3 += r.dust_volume;
        self.cavities_filled += r.cavities_filled;
        self.cavities_filled_mm3 += r.cavities_filled_volume;
        self.cavities_kept = r.cavities_kept;
        self.manifold_flips += r.flips;
    }
}

impl Finishing {
    /// The state for `ls`, cleaned by `clean`.
    pub fn new(ls: LevelSet, clean: CleanSettings) -> Self {
        Self {
            ls,
            mesh: None,
            shape: Shape {
                bodies: 0,
                cavities: 0,
            },
            cleaned: Cleaning {
                floor_mm3: clean.floor_mm3,
                ..Cleaning::default()
            },
            clean,
        }
    }

    /// Whether the mesh of the solid as it stands is made.
    pub fn meshed(&self) -> bool {
        self.mesh.is_some()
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
    /// An OpenVDB failure.
    pub fn mesh(&mut self) -> Result<&TriMesh> {
        if self.mesh.is_none() {
            let (m, report) = mesh_clean(&mut self.ls, &self.clean)?;
            self.cleaned.add(&report);
            self.shape = Shape {
                bodies: report.bodies,
                cavities: report.cavities_kept,
            };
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
            smooth_union_into(ls, &other, blend)?;
            *ls = ls.rebuild(0.0, hw)?;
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
    /// The reduced mesh's tolerance (mm), if given: then the mesh is
    /// reduced whatever its size, or with 0 written whole (see
    /// [`reduce::ask`]).
    pub tolerance: Option<f32>,
    /// Triangle budget: a full mesh over it is reduced to it, or refused.
    pub max_triangles: Option<usize>,
    /// Wall and bed checks.
    pub print: PrintSettings,
    /// Thicken walls thinner than `print.min_wall`.
    pub thicken: bool,
    /// Keep sealed cavities (surface differentiation makes them on purpose).
    pub keep_cavities: bool,
}

/// What the finishing stage made.
pub struct Finished {
    /// The final level set.
    pub level_set: LevelSet,
    /// Its checked mesh: the full mesh or its reduction.
    pub mesh: TriMesh,
    /// What reducing did, if the mesh was reduced.
    pub reduction: Option<Reduction>,
    /// Warnings of the finishing (a reduction that was not kept).
    pub warnings: Vec<String>,
    /// The check of `mesh`.
    pub print: PrintReport,
    /// Bridging, if asked for.
    pub bridge: Option<BridgeReport>,
    /// The base, if asked for.
    pub base: Option<BaseReport>,
    /// Thin walls thickened.
    pub thickening: Option<Thickening>,
    /// Dust removed and cavities filled.
    pub cleaning: Cleaning,
}

/// Why a finished sculpture is no sculpture at all (no triangles, no body,
/// or less volume than the dust floor), in words; `None` when it is one.
fn nothing_left(mesh: &MeshReport, cleaned: &Cleaning, voxel: f64) -> Option<String> {
    let floor = cleaned.floor_mm3;
    let dust = if cleaned.dust_removed > 0 {
        format!(
            ": {} pieces ({:.3} mm³ in all) were each below the dust floor of {floor:.3} mm³ and removed",
            cleaned.dust_removed, cleaned.dust_volume_mm3
        )
    } else {
        String::new()
    };
    if mesh.triangles == 0 && cleaned.dust_removed > 0 {
        return Some(format!(
            "nothing is left of the sculpture{dust} (voxels of {voxel} mm)"
        ));
    }
    if mesh.triangles == 0 {
        return Some(format!(
            "nothing is left of the sculpture: the posed parts enclose no volume at voxels of {voxel} mm (flat, or scaled to 0?)"
        ));
    }
    if mesh.bodies == 0 || mesh.volume < floor {
        return Some(format!(
            "the sculpture has {} bodies and {:.3} mm³, less than the dust floor of {floor:.3} mm³{dust}",
            mesh.bodies, mesh.volume
        ));
    }
    None
}

/// Bridges (along the motion `paths` first, made only when there are
/// bodies to join), adds the base (also where bridging left bodies apart),
/// meshes, checks and thickens, then reduces the final mesh when it is asked
/// for (see [`reduce`]); times go into `timings`
/// (`finish`, `mesh` with the reduction, `check` with its verification).
///
/// # Errors
/// An OpenVDB failure, cancellation, or a triangle budget no reduction
/// meets within the tolerance.
pub fn finish(
    ls: LevelSet,
    paths: &dyn Fn() -> Vec<Vec<Vec3>>,
    s: &Settings,
    progress: &Progress,
    timings: &mut Timings,
) -> Result<Finished> {
    let t = std::time::Instant::now();
    let clean = CleanSettings {
        floor_mm3: dust_floor(s.print.min_wall, ls.voxel_size()),
        keep_cavities: s.keep_cavities,
    };
    let mut state = Finishing::new(ls, clean);
    if s.bridge.is_some() {
        // Bridging counts the bodies on the mesh the checks read after.
        progress.begin("mesh");
        state.mesh()?;
        timings.mesh += t.elapsed().as_secs_f64();
    }
    let t = std::time::Instant::now();
    let mut bridge = match s.bridge {
        Some(radius) => Some(bridge::bridge(
            &mut state, paths, radius, s.blend, progress,
        )?),
        None => None,
    };
    let stand = bridge.as_ref().is_some_and(|b| b.bodies_after > 1) && s.base.is_none();
    // Struts that stand bodies the tubes could not join are thick enough
    // for the voxel: 1.5 voxels at least.
    let strut = if stand {
        s.bridge.unwrap_or_default().max(1.5 * state.voxel() as f32)
    } else {
        s.bridge.unwrap_or(DEFAULT_STRUT_RADIUS)
    };
    let thickness = s.base.or(stand.then_some(base::DEFAULT_THICKNESS));
    if thickness.is_some() {
        progress.begin("finish");
    }
    let base = match thickness {
        Some(thickness) => Some(base::base(&mut state, thickness, strut, s.blend)?),
        None => None,
    };
    if let Some(b) = bridge.as_mut().filter(|_| stand) {
        b.on_base = true;
        b.bodies_after = bridge::count_bodies(state.mesh()?);
    }
    timings.finish += t.elapsed().as_secs_f64();
    let (walls, thickening) =
        thicken::check_and_thicken(&mut state, &s.print, s.thicken, progress, timings)?;
    state.mesh()?;
    let full = state.mesh.take().unwrap_or_default();
    let written = reduce::written(full, state.shape, s, state.voxel(), progress, timings)?;
    let print = reduce::check_written(
        &written.mesh,
        written.facts,
        walls,
        &s.print,
        progress,
        timings,
    )?;
    if let Some(why) = nothing_left(&print.mesh, &state.cleaned, state.ls.voxel_size()) {
        return Err(Error::NotPrintable(why));
    }
    Ok(Finished {
        mesh: written.mesh,
        reduction: written.reduction,
        warnings: written.warnings,
        level_set: state.ls,
        print,
        bridge,
        base,
        thickening,
        cleaning: state.cleaned,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::check::check;

    #[test]
    fn nothing_left_says_why() {
        let dust = Cleaning {
            dust_removed: 3,
            dust_volume_mm3: 0.002,
            floor_mm3: 0.5,
            ..Cleaning::default()
        };
        let empty = nothing_left(&check(&TriMesh::default()), &dust, 0.25).unwrap();
        assert!(empty.starts_with("nothing is left of the sculpture: 3 pieces (0.002 mm³ in all) were each below the dust floor of 0.500 mm³"), "{empty}");
        assert!(
            empty.ends_with("and removed (voxels of 0.25 mm)"),
            "{empty}"
        );
        let none = nothing_left(&check(&TriMesh::default()), &Cleaning::default(), 0.25).unwrap();
        assert!(
            none.contains("enclose no volume at voxels of 0.25 mm"),
            "{none}"
        );
        // A 1 mm cube under a 2 mm³ floor.
        let shape = crate::synth::Shape::cuboid([0.5; 3]);
        let cube = TriMesh {
            positions: shape.positions,
            triangles: shape
                .indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect(),
        };
        let floor = Cleaning {
            floor_mm3: 2.0,
            ..Cleaning::default()
        };
        let small = nothing_left(&check(&cube), &floor, 0.1).unwrap();
        assert!(
            small.contains("1 bodies and 1.000 mm³, less than the dust floor of 2.000 mm³"),
            "{small}"
        );
        assert_eq!(nothing_left(&check(&cube), &Cleaning::default(), 0.1), None);
    }
}
