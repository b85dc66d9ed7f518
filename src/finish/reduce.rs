//! The written mesh: the full mesh, or its reduction when one is asked for
//! (`tolerance`, a `max_triangles` the full mesh is over); and its check.
//! Without either the full mesh is written: at print resolution the
//! reduction costs more than the rest of the job and can fail its
//! crossing check, so it is not made unasked.
//!
//! Guarantees: a reduced mesh is written only when
//! [`crate::mesh::simplify::reduce`] measured every guarantee on it (closed,
//! 2-manifold, outward, no crossing, the full mesh's bodies and cavities,
//! within the tolerance of the full mesh both ways); otherwise the full mesh
//! is written with a warning saying why, or, when it is over the triangle
//! budget, the job is refused ([`Error::Reduce`]). The facts, crossings and
//! bed of the print report are the written mesh's; its walls are the full
//! mesh's (a reduction moves the surface by at most the tolerance).

use super::Settings;
use crate::error::{Error, Result};
use crate::mesh::TriMesh;
use crate::mesh::simplify::{self, Ask, Reduction, Shape};
use crate::print::{
    Checked, PrintReport, PrintSettings, Schedule, Walls, check_mesh, print_report,
};
use crate::progress::{Progress, Timings};

/// The mesh to write and what became of the reduction.
pub struct Written {
    /// The full mesh or its reduction.
    pub mesh: TriMesh,
    /// What reducing did, when the reduction is what is written.
    pub reduction: Option<Reduction>,
    /// Why a reduction asked for was not kept.
    pub warnings: Vec<String>,
}

/// The tolerance (mm) and budget a reduction of a full mesh of `triangles`
/// is asked for under `s`, or `None` when the full mesh is written as it is.
pub fn ask(s: &Settings, triangles: usize, voxel: f64) -> Option<Ask> {
    let over_budget = s.max_triangles.is_some_and(|n| triangles > n);
    if s.tolerance.is_none() && !over_budget {
        return None;
    }
    Some(Ask {
        tolerance: s
            .tolerance
            .map_or(super::BUDGET_TOLERANCE_VOXELS * voxel, f64::from),
        budget: s.max_triangles,
        voxel,
    })
}

/// The mesh to write from the full mesh `full` of `shape` (see the module
/// documentation); the reduction's time goes into `timings.mesh`.
///
/// # Errors
/// A full mesh over `max_triangles` that no verified reduction brings
/// within it.
pub fn written(
    full: TriMesh,
    shape: Shape,
    s: &Settings,
    voxel: f64,
    progress: &Progress,
    timings: &mut Timings,
) -> Result<Written> {
    let Some(ask) = ask(s, full.triangles.len(), voxel) else {
        return Ok(Written {
            mesh: full,
            reduction: None,
            warnings: Vec::new(),
        });
    };
    progress.checkpoint()?;
    progress.begin("reduce");
    let t = std::time::Instant::now();
    let reduced = simplify::reduce(&full, shape, &ask);
    timings.mesh += t.elapsed().as_secs_f64();
    match reduced {
        Ok(r) => Ok(Written {
            mesh: r.mesh,
            reduction: Some(r.reduction),
            warnings: Vec::new(),
        }),
        Err(f) => match ask.budget.filter(|&n| full.triangles.len() > n) {
            Some(limit) => Err(Error::Reduce {
                limit,
                smallest: f.smallest.unwrap_or(full.triangles.len()),
            }),
            None => Ok(Written {
                warnings: vec![format!(
                    "wrote the full mesh of {} triangles: its reduction within `tolerance` {:.4} mm failed ({})",
                    full.triangles.len(),
                    ask.tolerance,
                    f.why
                )],
                mesh: full,
                reduction: None,
            }),
        },
    }
}

/// The print report of the written `mesh`: its facts, crossings and bed,
/// with the `walls` probed on the full mesh.
///
/// # Errors
/// Cancellation.
pub fn check_written(
    mesh: &TriMesh,
    walls: Walls,
    print: &PrintSettings,
    progress: &Progress,
    timings: &mut Timings,
) -> Result<PrintReport> {
    let t = std::time::Instant::now();
    progress.begin("check");
    let facts_only = PrintSettings {
        min_wall: 0.0,
        ..*print
    };
    let schedule = Schedule {
        crossings: true,
        walls_early: false,
    };
    let checked = check_mesh(mesh, &facts_only, schedule, progress)?;
    let found = print_report(mesh, Checked { walls, ..checked }, print);
    progress.set(1.0);
    timings.check += t.elapsed().as_secs_f64();
    Ok(found)
}
