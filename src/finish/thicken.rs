//! Thin walls thickened on the level set, and the mesh -> check -> thicken
//! loop that hands the finished, checked mesh on.

use super::Finishing;
use crate::error::Result;
use crate::print::{PrintReport, PrintSettings, Schedule, check_mesh, print_report};
use crate::progress::{Progress, Timings};
use crate::vdb::LevelSet;

/// What [`thicken`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Thickening {
    /// Rounds of check-and-thicken.
    pub rounds: usize,
    /// Thin-wall voxels grown into beads, over all rounds.
    pub voxels: u64,
    /// The thinnest wall found before thickening (mm).
    pub thinnest_before: Option<f32>,
}

/// Thickens the thin walls found at `thin_points` (see
/// [`crate::print::Walls`]): each thin voxel of the
/// probe and the middle of each thin ray span is grown into a ball of
/// diameter 1.5 `min_wall` (and at least 3 voxels of `ls`, or a coarse grid
/// would not show it) and unioned into `ls`. Only thin
/// regions change; a plate of thickness `t` becomes at least `min_wall`, a
/// tapering tip ends in a round bead.
///
/// # Errors
/// An OpenVDB failure.
pub fn thicken(ls: &mut LevelSet, thin_points: &[[f32; 3]], min_wall: f32) -> Result<u64> {
    if thin_points.is_empty() {
        return Ok(0);
    }
    // A bead is at least a voxel in radius, or a coarse grid would not show it.
    let radius = (0.75 * min_wall).max(1.5 * ls.voxel_size() as f32);
    let radii = vec![radius; thin_points.len()];
    let beads = LevelSet::from_spheres(thin_points, &radii, ls.voxel_size(), ls.half_width())?;
    ls.csg_union(beads)?;
    Ok(thin_points.len() as u64)
}

/// Meshes the solid and checks it with the check `futurist check` runs on
/// the written file (so what `sculpt` reports is what `check` finds); when
/// `thicken`, thickens on the level set what is thin and checks the walls
/// again, up to four rounds. The crossings and the bed are checked once, on
/// the last mesh. Returns the last check and what thickening did.
///
/// # Errors
/// An OpenVDB failure, or a triangle budget no mesh meets.
pub fn check_and_thicken(
    state: &mut Finishing,
    print: &PrintSettings,
    thicken_walls: bool,
    progress: &Progress,
    timings: &mut Timings,
) -> Result<(PrintReport, Option<Thickening>)> {
    let mut thickening: Option<Thickening> = None;
    loop {
        progress.checkpoint()?;
        let t = std::time::Instant::now();
        if !state.meshed() {
            progress.begin("mesh");
        }
        state.mesh()?;
        timings.mesh += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        progress.begin("check");
        // Walls every round; the crossings and the bed once, on the last.
        let mesh = state.mesh()?;
        let rounds = thickening.map_or(0, |t| t.rounds);
        // A round that cannot thicken (no thickening, no walls to find, or
        // the rounds spent) is the last: its crossings are tested beside the
        // rest. A first round's are not, though it is mostly the last: beside
        // the wall probe they would finish sooner, but their arrays would
        // add to the probe's grid at the job's peak memory.
        let last = !thicken_walls || print.min_wall <= 0.0 || rounds == 4;
        let schedule = Schedule {
            crossings: last,
            walls_early: true,
        };
        let checked = check_mesh(mesh, print, schedule, progress)?;
        if last || !checked.facts.printable() || checked.walls.points.is_empty() {
            let found = print_report(mesh, checked, print);
            progress.set(1.0);
            timings.check += t.elapsed().as_secs_f64();
            return Ok((found, thickening));
        }
        timings.check += t.elapsed().as_secs_f64();
        let thin_points = checked.walls.points;
        let thinnest = checked.walls.thinnest;
        let t = std::time::Instant::now();
        progress.begin("thicken");
        let grown = state.edit(|ls| thicken(ls, &thin_points, print.min_wall))?;
        timings.finish += t.elapsed().as_secs_f64();
        thickening = Some(Thickening {
            rounds: rounds + 1,
            voxels: thickening.map_or(0, |t| t.voxels) + grown,
            thinnest_before: thickening.map_or(thinnest, |t| t.thinnest_before),
        });
    }
}
