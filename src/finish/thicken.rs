//! Thin walls thickened on the level set, and the mesh -> check -> thicken
//! loop that hands the finished, checked mesh on.

use super::Finishing;
use crate::error::Result;
use crate::print::{Outline, PrintSettings, Walls, walls_of_mesh};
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

/// Meshes the solid and probes its walls as `futurist check` does on a file
/// ([`walls_of_mesh`]); when `thicken`, thickens on the level set what is
/// thin and probes again, up to four rounds. Returns the last round's walls
/// and what thickening did.
///
/// Each round checks only the walls: the mesh is the guaranteed mesher's,
/// closed, 2-manifold and outward by construction, and its facts, crossings
/// and bed are checked once, on the mesh that is written (see
/// [`super::reduce::check_written`]).
///
/// # Errors
/// An OpenVDB failure, or cancellation.
pub fn check_and_thicken(
    state: &mut Finishing,
    print: &PrintSettings,
    thicken_walls: bool,
    progress: &Progress,
    timings: &mut Timings,
) -> Result<(Walls, Option<Thickening>)> {
    let mut thickening: Option<Thickening> = None;
    loop {
        progress.checkpoint()?;
        let t = std::time::Instant::now();
        if !state.meshed() {
            progress.begin("mesh");
        }
        let mesh = state.mesh()?;
        timings.mesh += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        progress.begin("check");
        let rounds = thickening.map_or(0, |t| t.rounds);
        let walls = if print.min_wall > 0.0 && !mesh.triangles.is_empty() {
            let outline = Outline {
                finest: print.probe_voxel,
                ..Outline::of(mesh)
            };
            walls_of_mesh(mesh, &outline, print.min_wall, progress)?
        } else {
            Walls::default()
        };
        timings.check += t.elapsed().as_secs_f64();
        let last = !thicken_walls || print.min_wall <= 0.0 || rounds == 4;
        if last || walls.points.is_empty() {
            return Ok((walls, thickening));
        }
        let t = std::time::Instant::now();
        progress.begin("thicken");
        let grown = state.edit(|ls| thicken(ls, &walls.points, print.min_wall))?;
        timings.finish += t.elapsed().as_secs_f64();
        thickening = Some(Thickening {
            rounds: rounds + 1,
            voxels: thickening.map_or(0, |t| t.voxels) + grown,
            thinnest_before: thickening.map_or(walls.thinnest, |t| t.thinnest_before),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::solid::CleanSettings;

    /// The thin points the loop finds on a ball of 1 mm radius, thin at a
    /// 3 mm limit, with the probe's finest voxel at `probe_voxel`.
    fn thin_points(probe_voxel: Option<f64>) -> usize {
        let ball = LevelSet::from_spheres(&[[0.0; 3]], &[1.0], 0.05, 3.0).expect("ball");
        let mut state = Finishing::new(ball, CleanSettings::default());
        let print = PrintSettings {
            min_wall: 3.0,
            bed: None,
            probe_voxel,
        };
        let progress = Progress::new();
        let (walls, _) = check_and_thicken(
            &mut state,
            &print,
            false,
            &progress,
            &mut Timings::default(),
        )
        .expect("checked");
        assert!(walls.thinnest.is_some(), "a ball under the limit is thin");
        walls.points.len()
    }

    /// A preview's probe voxel reaches the rounds' wall probe: on a grid
    /// four times coarser than the probe's own (1/48 of the 2 mm ball), a
    /// thin solid holds some 64 times fewer thin voxel centres.
    #[test]
    fn the_rounds_probe_no_finer_than_asked() {
        let own = thin_points(None);
        let coarse = thin_points(Some(4.0 * 2.0 / 48.0));
        assert!(coarse > 0, "the coarse probe finds the ball thin");
        assert!(
            coarse * 20 < own,
            "{coarse} thin points on the coarse probe, {own} on its own"
        );
    }
}
