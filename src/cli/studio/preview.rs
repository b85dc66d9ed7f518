//! A preview's sculpture: the library's [`sculpt`](futurist::sculpt::sculpt)
//! of the preview recipe ([`super::recipes::preview_recipe`]) with its wall
//! probe no finer than the preview's own voxel
//! ([`PrintSettings::probe_voxel`](futurist::print::PrintSettings)), so the
//! check costs what the preview's grid does, and where wall thickening
//! changed the solid.
//!
//! Guarantees: the mesh, the check and the thickening are the library's for
//! the preview's settings. When thickening grew anything, the solid is
//! sculpted again without it and the changed places are the finished mesh's
//! vertices more than half a voxel outside that unthickened solid (measured
//! on its level set): what thickening added, not what it was asked to
//! thicken. Limits: that second sculpt doubles the preview's time when
//! walls are thin, and with `thicken` the solids a technique rounds by
//! construction (exploded blocks) differ from the unthickened ones there
//! too, which the changes then include.

use futurist::mesh::TriMesh;
use futurist::progress::Progress;
use futurist::sculpt::Sculpture;
use futurist::sculpt::Settings;
use futurist::sculpt::recipe::Recipe;
use futurist::vdb::LevelSet;

/// A preview's sculpture and what thickening changed in it.
pub struct Preview {
    /// The sculpture at the preview's settings.
    pub sculpture: Sculpture,
    /// The finished mesh's vertices (print mm) where thickening changed
    /// the solid; empty when it changed nothing.
    pub thickened: Vec<[f32; 3]>,
}

/// Sculpts the preview recipe `p` into `progress`.
///
/// # Errors
/// What [`Recipe::settings`], reading the input and the library's sculpt
/// refuse, and cancellation.
pub fn sculpt(p: &Recipe, progress: &Progress) -> futurist::Result<Preview> {
    let mut s = p.settings()?;
    s.print.probe_voxel = Some(s.voxel()?);
    let scene = p.open_input()?;
    let sculpture = futurist::sculpt::sculpt(&scene, &s, progress)?;
    let grown = sculpture.report.thickening.is_some_and(|t| t.voxels > 0);
    let thickened = if grown {
        let plain = Settings {
            thicken: false,
            ..s
        };
        let before = futurist::sculpt::sculpt(&scene, &plain, progress)?;
        changed(&sculpture.mesh, &before.level_set)?
    } else {
        Vec::new()
    };
    Ok(Preview {
        sculpture,
        thickened,
    })
}

/// The vertices of `mesh` more than half a voxel outside the solid
/// `before`.
///
/// # Errors
/// An OpenVDB failure.
pub fn changed(mesh: &TriMesh, before: &LevelSet) -> futurist::Result<Vec<[f32; 3]>> {
    let distance = before.sample(&mesh.positions)?;
    let half = 0.5 * before.voxel_size() as f32;
    Ok(mesh
        .positions
        .iter()
        .zip(distance)
        .filter(|(_, d)| *d > half)
        .map(|(p, _)| *p)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ball of 10 mm grown by a bead at its pole: the bead's vertices,
    /// and only they, are changed.
    #[test]
    fn changed_is_what_was_added() {
        let voxel = 0.5;
        let ball = LevelSet::from_spheres(&[[0.0; 3]], &[10.0], voxel, 3.0).expect("ball");
        let mut grown = ball.try_clone().expect("clone");
        let bead = LevelSet::from_spheres(&[[0.0, 0.0, 11.0]], &[3.0], voxel, 3.0).expect("bead");
        grown.csg_union(bead).expect("union");
        let raw = grown.to_raw_mesh().expect("mesh");
        let mesh = TriMesh {
            positions: raw.points.chunks(3).map(|p| [p[0], p[1], p[2]]).collect(),
            triangles: raw
                .triangles
                .chunks(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect(),
        };
        let moved = changed(&mesh, &ball).expect("sampled");
        assert!(!moved.is_empty(), "the bead shows");
        for p in &moved {
            let off_pole = (p[0] * p[0] + p[1] * p[1] + (p[2] - 11.0).powi(2)).sqrt();
            assert!(off_pole < 3.0 + voxel as f32, "{p:?} is on the bead");
        }
        let same = changed(&mesh, &grown).expect("sampled");
        assert!(same.is_empty(), "nothing changed against itself");
    }
}
