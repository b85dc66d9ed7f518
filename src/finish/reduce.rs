//! The written mesh: the full mesh, or its reduction: when one is asked for
//! (a `tolerance` over 0, a `max_triangles` the full mesh is over) and, by
//! default, when the full mesh has more than [`REDUCE_ABOVE`] triangles
//! (then within [`DEFAULT_TOLERANCE_VOXELS`]); and its check. A `tolerance`
//! of 0 writes the full mesh unless a budget asks for less.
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
use crate::mesh::check::MeshReport;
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
    /// The reduced mesh's facts, as the reduction measured them (no pair
    /// of its triangles crosses): its check need not run again.
    pub facts: Option<MeshReport>,
}

/// Full meshes of more triangles than this are reduced when no
/// `tolerance` is given: a slicer or a file host takes a few million.
pub const REDUCE_ABOVE: usize = 4_000_000;

/// The tolerance (voxels) of a reduction made by default: 0.01 mm at the
/// 0.05 mm voxel of a resin printer's detail.
pub const DEFAULT_TOLERANCE_VOXELS: f64 = 0.2;

/// The tolerance (mm) and budget a reduction of a full mesh of `triangles`
/// is asked for under `s`, or `None` when the full mesh is written as it is;
/// and whether it is the default's (nothing asked for).
pub fn ask(s: &Settings, triangles: usize, voxel: f64) -> Option<(Ask, bool)> {
    let over_budget = s.max_triangles.is_some_and(|n| triangles > n);
    let (tolerance, unasked) = match s.tolerance.map(f64::from) {
        Some(t) if t > 0.0 => (t, false),
        _ if over_budget => (super::BUDGET_TOLERANCE_VOXELS * voxel, false),
        None if triangles > REDUCE_ABOVE => (DEFAULT_TOLERANCE_VOXELS * voxel, true),
        _ => return None,
    };
    let ask = Ask {
        tolerance,
        budget: s.max_triangles,
        voxel,
    };
    Some((ask, unasked))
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
    let Some((ask, unasked)) = ask(s, full.triangles.len(), voxel) else {
        return Ok(Written {
            mesh: full,
            reduction: None,
            warnings: Vec::new(),
            facts: None,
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
            reduction: Some(Reduction {
                unasked,
                ..r.reduction
            }),
            warnings: Vec::new(),
            facts: Some(r.facts),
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
                facts: None,
            }),
        },
    }
}

/// The print report of the written `mesh`: its facts, crossings and bed,
/// with the `walls` probed on the full mesh; a reduced mesh's facts come
/// from its reduction, which found no crossing (`measured`), and are not
/// measured again.
///
/// # Errors
/// Cancellation.
pub fn check_written(
    mesh: &TriMesh,
    measured: Option<MeshReport>,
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
    let checked = match measured {
        Some(facts) => Checked {
            facts,
            walls: Walls::default(),
            crossings: Some(Some(0)),
        },
        None => check_mesh(mesh, &facts_only, schedule, progress)?,
    };
    let found = print_report(mesh, Checked { walls, ..checked }, print);
    progress.set(1.0);
    timings.check += t.elapsed().as_secs_f64();
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_meshes_are_reduced_by_default_and_a_tolerance_of_0_keeps_them_whole() {
        let voxel = 0.05;
        let s = crate::sculpt::Settings::default().finish();
        assert_eq!(ask(&s, REDUCE_ABOVE, voxel), None, "at the threshold");
        let (a, unasked) = ask(&s, REDUCE_ABOVE + 1, voxel).expect("over it");
        assert!(unasked);
        assert!((a.tolerance - 0.01).abs() < 1e-12, "{}", a.tolerance);
        let whole = Settings {
            tolerance: Some(0.0),
            ..s
        };
        assert_eq!(ask(&whole, 10 * REDUCE_ABOVE, voxel), None);
        let budget = Settings {
            max_triangles: Some(1000),
            ..whole
        };
        let (a, unasked) = ask(&budget, 2000, voxel).expect("a budget still asks");
        assert!(!unasked && a.budget == Some(1000));
        let one_voxel = crate::finish::BUDGET_TOLERANCE_VOXELS * voxel;
        assert!((a.tolerance - one_voxel).abs() < 1e-12);
        let asked = Settings {
            tolerance: Some(0.02),
            ..s
        };
        let (a, unasked) = ask(&asked, 10, voxel).expect("asked");
        assert!(!unasked && (a.tolerance - f64::from(0.02f32)).abs() < 1e-12);
    }
}
