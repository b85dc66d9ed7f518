//! Guaranteed printable meshes from a level set: well-composed repair,
//! dust and cavity cleaning, surface nets.
//!
//! [`mesh_clean`] copies the level set into a [`Field`] of 8³ blocks,
//! repairs it into a *well-composed* inside set
//! ([`wellcomposed::repair`]: only outside voxels are ever turned inside),
//! removes small bodies and fills cavities ([`components::clean`]), meshes
//! it with surface nets ([`nets::surface_nets`]) and writes every change back
//! into the level set, so that the `.vdb` and the mesh agree.
//!
//! # Guarantees
//! Whatever the level set holds (NaN counts as outside, values of exactly 0
//! too), the mesh is closed, 2-manifold at edges and vertices, consistently
//! oriented outward (bodies have positive volume, kept cavities negative),
//! has no repeated-index triangle, and [`TriMesh::welded`] leaves it
//! unchanged: no two vertices share an f32 position (each lies strictly
//! inside its own cell). Its bodies are the report's bodies, one positive
//! shell each, and its negative shells are the kept cavities. Same input,
//! same bytes, on any number of threads.
//!
//! # Limits
//! - The repair can only add material, up to about one voxel where the
//!   surface touched itself at a voxel edge or corner (two spheres touching
//!   at a point become joined by a neck a voxel wide). So pieces that
//!   `volumeToMesh` keeps apart as separate shells touching at an edge or a
//!   corner become one body here (on the 6-copy Knight walk: 90 positive
//!   shells there, 1 body and 12 dust pieces here).
//! - The write-back sets values and signs, it does not re-distance: band
//!   values around removed dust still say "surface near", without a sign
//!   change. Rebuild the level set if distances matter afterwards.
//! - No adaptivity: one vertex per surface cell, about twice as many
//!   triangles as voxels on the surface. [`TriMesh::from_level_set`]
//!   (OpenVDB `volumeToMesh`) remains for adaptive meshes, without the
//!   guarantee.
//! - Self-intersection is not excluded by construction (each vertex stays
//!   in its cell, and each triangle spans the cells around one grid edge);
//!   [`super::intersect::self_intersections`] measures it — zero on the
//!   bundled test models.
//! - Volumes in the report count voxels (`n × voxel³`), not the mesh.
//! - Index coordinates must stay within ±[`super::field::MAX_COORD`].
//!
//! ```
//! use futurist::mesh::solid::{CleanSettings, mesh_field};
//! use futurist::mesh::field::Field;
//! // Two voxels touching along an edge only: critical (C1), not manifold as is.
//! let mut v = vec![1.0f32; 8];
//! v[0] = -1.0; // (0, 0, 0)
//! v[3] = -1.0; // (0, 1, 1)
//! let mut field = Field::from_dense([0, 0, 0], [2, 2, 2], &v, 1.0, 3.0).unwrap();
//! let (mesh, report) = mesh_field(&mut field, &CleanSettings { floor_mm3: 0.0, ..Default::default() });
//! assert!(futurist::mesh::check::check(&mesh).printable());
//! assert_eq!((report.flips, report.bodies), (1, 1));
//! ```

use std::time::Instant;

use super::TriMesh;
use super::components;
use super::field::Field;
use super::nets;
use super::wellcomposed;
use crate::error::Result;
use crate::vdb::LevelSet;

/// What to clean away.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CleanSettings {
    /// Bodies of less volume than this (world units cubed, here mm³) are
    /// removed as dust; cavities under it are filled even when kept.
    pub floor_mm3: f64,
    /// Keep cavities (sealed voids) of at least `floor_mm3`; otherwise every
    /// cavity is filled.
    pub keep_cavities: bool,
}

impl Default for CleanSettings {
    fn default() -> Self {
        Self {
            floor_mm3: 1.0,
            keep_cavities: false,
        }
    }
}

/// Seconds spent in each stage.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct MesherTimings {
    /// Copying leaves and tile signs out of OpenVDB.
    pub export: f64,
    /// Well-composed repair.
    pub repair: f64,
    /// Component labelling, dust removal and cavity filling.
    pub clean: f64,
    /// Surface nets.
    pub nets: f64,
    /// Writing the changes back into the level set.
    pub write_back: f64,
}

/// What [`mesh_clean`] did. Volumes are voxel counts times voxel³.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct CleanReport {
    /// Outside voxels turned inside by the well-composed repair.
    pub flips: usize,
    /// Bodies kept: positive shells of the mesh.
    pub bodies: usize,
    /// Volume of each body kept, in block order.
    pub body_volumes: Vec<f64>,
    /// Dust bodies removed.
    pub dust_removed: usize,
    /// Their total volume.
    pub dust_volume: f64,
    /// Cavities filled.
    pub cavities_filled: usize,
    /// Their total volume.
    pub cavities_filled_volume: f64,
    /// Cavities kept: negative shells of the mesh.
    pub cavities_kept: usize,
    /// Volume of each cavity kept.
    pub cavity_volumes: Vec<f64>,
    /// Voxel values written back into the level set.
    pub voxels_written: usize,
    /// Time per stage.
    pub timings: MesherTimings,
}

/// Repairs, cleans and meshes `field` (see the module documentation). The
/// changes stay recorded in the field ([`Field::changes`]).
pub fn mesh_field(field: &mut Field, settings: &CleanSettings) -> (TriMesh, CleanReport) {
    let mut report = CleanReport::default();
    let t = Instant::now();
    report.flips = wellcomposed::repair(field);
    report.timings.repair = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let cell = field.voxel_size().powi(3);
    let cleaned = components::clean(field, settings.floor_mm3 / cell, settings.keep_cavities);
    let vol = |v: &[u64]| v.iter().map(|&n| n as f64 * cell).collect::<Vec<_>>();
    report.body_volumes = vol(&cleaned.bodies);
    report.bodies = cleaned.bodies.len();
    report.dust_removed = cleaned.dust.len();
    let total = |v: &[u64]| v.iter().sum::<u64>() as f64 * cell;
    report.dust_volume = total(&cleaned.dust);
    report.cavities_filled = cleaned.filled.len();
    report.cavities_filled_volume = total(&cleaned.filled);
    report.cavity_volumes = vol(&cleaned.cavities);
    report.cavities_kept = cleaned.cavities.len();
    report.timings.clean = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mesh = nets::surface_nets(field);
    report.timings.nets = t.elapsed().as_secs_f64();
    report.voxels_written = field.changes().voxel_count();
    (mesh, report)
}

/// Meshes `ls` with the guarantees of the module documentation, after
/// repairing and cleaning it; the repair flips and the cleaning are written
/// back into `ls` (then pruned), so a `.vdb` written afterwards agrees with
/// the mesh.
///
/// # Errors
/// An OpenVDB exception, or a level set beyond ±[`super::field::MAX_COORD`] voxels.
pub fn mesh_clean(ls: &mut LevelSet, settings: &CleanSettings) -> Result<(TriMesh, CleanReport)> {
    let t = Instant::now();
    let mut field = Field::from_level_set(ls)?;
    let export = t.elapsed().as_secs_f64();
    let (mesh, mut report) = mesh_field(&mut field, settings);
    report.timings.export = export;
    let t = Instant::now();
    if !field.changes().is_empty() {
        field.changes().write_into(ls)?;
    }
    report.timings.write_back = t.elapsed().as_secs_f64();
    Ok((mesh, report))
}
