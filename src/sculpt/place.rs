//! Compositions: several finished sculptures (the same or other inputs,
//! clips, techniques) placed into one solid — the thesis's crowd of walkers.
//! Each is moved, turned about +Z and scaled, and the placed meshes are
//! rasterised together at the finest voxel among them, cleaned and meshed
//! with the guaranteed mesher, then checked as any sculpture is.

use glam::{Mat4, Quat, Vec3};

use super::{Sculpture, write_solid};
use crate::error::{Error, Result, Rule};
use crate::finish::dust_floor;
use crate::mesh::TriMesh;
use crate::mesh::solid::{CleanReport, CleanSettings, mesh_clean};
use crate::print::{PrintReport, PrintSettings, print_check};
use crate::vdb::{DEFAULT_HALF_WIDTH, LevelSet};

/// Where one sculpture goes in a composition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Moved by this (mm), after turning and scaling.
    pub offset: [f32; 3],
    /// Turned about +Z by this many degrees.
    pub rotate_z_deg: f32,
    /// Scaled about the origin by this factor (positive).
    pub scale: f32,
}

impl Default for Placement {
    fn default() -> Self {
        Self {
            offset: [0.0; 3],
            rotate_z_deg: 0.0,
            scale: 1.0,
        }
    }
}

impl Placement {
    /// Checks the placement.
    ///
    /// # Errors
    /// A scale that is not positive (`scale_by`), an offset or turn that is
    /// not finite (`offset`, `rotate_z`).
    pub fn validate(&self) -> Result<()> {
        crate::sculpt::schema::check("scale_by", self.scale)?;
        if let Some(c) = self.offset.iter().find(|c| !c.is_finite()) {
            return Err(Error::setting("offset", Rule::Finite, c));
        }
        if !self.rotate_z_deg.is_finite() {
            return Err(Error::setting("rotate_z", Rule::Finite, self.rotate_z_deg));
        }
        Ok(())
    }
}

/// The composed solid.
pub struct Composition {
    /// Its level set.
    pub level_set: LevelSet,
    /// Its mesh.
    pub mesh: TriMesh,
    /// The check of `mesh`.
    pub print: PrintReport,
    /// What cleaning removed.
    pub cleaning: CleanReport,
}

/// Places every sculpture and fuses them into one checked solid.
///
/// # Errors
/// No pieces, a non-positive or non-finite scale or offset, or an OpenVDB
/// failure.
pub fn compose_placed(
    pieces: &[(&Sculpture, Placement)],
    print: &PrintSettings,
) -> Result<Composition> {
    let (mut points, mut tris): (Vec<f32>, Vec<u32>) = (Vec::new(), Vec::new());
    let mut voxel = f64::INFINITY;
    for (i, (s, p)) in pieces.iter().enumerate() {
        p.validate().map_err(|e| Error::Placement {
            index: i + 1,
            error: Box::new(e),
        })?;
        voxel = voxel.min(s.report.voxel_mm);
        let xf = Mat4::from_scale_rotation_translation(
            Vec3::splat(p.scale),
            Quat::from_rotation_z(p.rotate_z_deg.to_radians()),
            Vec3::from(p.offset),
        );
        let base = (points.len() / 3) as u32;
        points.extend(
            s.mesh
                .positions
                .iter()
                .flat_map(|q| xf.transform_point3(Vec3::from(*q)).to_array()),
        );
        tris.extend(s.mesh.triangles.iter().flatten().map(|v| v + base));
    }
    if tris.is_empty() {
        return Err(Error::setting("place", Rule::AtLeast(1), 0));
    }
    let mut level_set = LevelSet::from_mesh(
        &points,
        &tris,
        voxel,
        DEFAULT_HALF_WIDTH,
        &crate::progress::Progress::new(),
    )?;
    let clean = CleanSettings {
        floor_mm3: dust_floor(print.min_wall, voxel),
        keep_cavities: false,
    };
    let (mesh, cleaning) = mesh_clean(&mut level_set, &clean)?;
    let print = print_check(&mesh, print, &crate::progress::Progress::new())?;
    Ok(Composition {
        level_set,
        mesh,
        print,
        cleaning,
    })
}

impl Composition {
    /// Writes the composition like [`Sculpture::write`].
    ///
    /// # Errors
    /// As [`Sculpture::write`].
    pub fn write(&self, path: &std::path::Path) -> Result<()> {
        write_solid(path, &self.mesh, &self.level_set, self.print.mesh.failure())
    }
}
