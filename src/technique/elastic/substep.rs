//! The sub-stepped advection the one-pass stretch replaced, kept as its
//! test twin: the lag split into sub-steps of at most two voxels; at every
//! sub-step every band voxel takes the velocity of its nearest particle and
//! OpenVDB advects and renormalises the whole band.

use glam::Vec3;
use rayon::prelude::*;

use super::points::{NearMotion, PointGrid};
use super::{Cut, Particles, Trajectories};
use crate::error::Result;
use crate::progress::Progress;
use crate::vdb::LevelSet;

/// Stretches `ls` (print mm) by the particles' lags along their trajectories.
/// Returns the number of sub-steps taken (each one a part of `progress`) and
/// the largest lag displacement (mm).
///
/// # Errors
/// An OpenVDB failure.
pub(super) fn stretch(
    ls: &mut LevelSet,
    particles: &Particles,
    traj: &Trajectories,
    progress: &Progress,
) -> Result<(usize, f32)> {
    let voxel = ls.voxel_size() as f32;
    // Voxels take the velocity of the nearest particle within the cut's
    // radius, zero farther: the surface and the stencils around it move
    // with the particles, the band's far edge is renormalised from them
    // (measured on CesiumMan: the volume within 0.05% of a reach to the
    // band's edge, 12% less advection time).
    let Cut { max_lag, steps } = Cut::of(ls, particles, traj);
    let Some((steps, radius)) = steps else {
        return Ok((0, max_lag));
    };
    for m in 0..steps {
        progress.checkpoint()?;
        progress.part(m, steps);
        let (t0, t1) = (m as f32 / steps as f32, (m + 1) as f32 / steps as f32);
        let p0: Vec<Vec3> = (0..particles.lag.len())
            .into_par_iter()
            .map(|i| particles.position(traj, i, t0))
            .collect();
        let vel: Vec<Vec3> = (0..particles.lag.len())
            .into_par_iter()
            .map(|i| (particles.position(traj, i, t1) - p0[i]) * steps as f32)
            .collect();
        let grid = PointGrid::new(&p0, 2.0 * voxel);
        let near_motion = NearMotion::new(&p0, |i| vel[i] != Vec3::ZERO, radius);
        // The field reaches two voxels past the band: the step writes the
        // band widened by the sub-step's two voxels, each voxel traced back
        // along its own velocity.
        let voxels = ls.active_voxels(2)?;
        let field: Vec<[f32; 3]> = voxels
            .par_iter()
            .map(|ijk| {
                let q = Vec3::new(ijk[0] as f32, ijk[1] as f32, ijk[2] as f32) * voxel;
                if !near_motion.near(q) {
                    return [0.0; 3];
                }
                grid.nearest(q, radius)
                    .map_or([0.0; 3], |i| vel[i as usize].to_array())
            })
            .collect();
        ls.advect(&voxels, &field, 1.0 / steps as f64)?;
    }
    Ok((steps, max_lag))
}

#[cfg(test)]
mod tests {
    use crate::progress::Progress;
    use crate::scene::Scene;
    use crate::sculpt::{Detail, Settings, time_range};
    use crate::technique::{Input, Technique, elastic};
    use crate::vdb::LevelSet;

    /// The composed level set of an elastic job at `at`, before its
    /// stretch, and the stretch.
    fn composed(
        scene: &Scene,
        at: f32,
        stretch: f32,
        resolution: u32,
    ) -> (elastic::Advection, LevelSet) {
        let e = elastic::Settings {
            at: Some(at),
            stretch,
            ..Default::default()
        };
        let s = Settings {
            technique: Technique::Elastic(e),
            detail: Detail::Resolution(resolution),
            ..Settings::default()
        };
        let (clip, range) = time_range(scene, &s).unwrap();
        let shell_part = vec![false; scene.parts.len()];
        let input = Input {
            scene,
            clip,
            range,
            breaks: Vec::new(),
            size: s.size,
            voxel: s.voxel().unwrap(),
            shell_part: &shell_part,
            shell: s.shell,
            min_wall: 0.0,
            dust_floor: 0.0,
            rounding: 0.0,
        };
        let plan = elastic::plan(&e, &input).unwrap();
        let ls = crate::compose::compose(&plan, &s.compose().unwrap(), &Progress::new()).unwrap();
        (plan.advection.unwrap(), ls)
    }

    /// The mean and largest distance (voxels) from `a`'s surface to `b`'s,
    /// both ways (the farther of the two directions).
    fn surface_distance(a: &LevelSet, b: &LevelSet) -> (f64, f64) {
        let voxel = a.voxel_size();
        let one_way = |from: &LevelSet, to: &LevelSet| {
            let pts: Vec<[f32; 3]> = from
                .to_raw_mesh()
                .unwrap()
                .points
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2]])
                .collect();
            let d = to.sample(&pts).unwrap();
            let mean = d.iter().map(|v| f64::from(v.abs())).sum::<f64>() / d.len() as f64;
            let max = d.iter().map(|v| f64::from(v.abs())).fold(0.0, f64::max);
            (mean / voxel, max / voxel)
        };
        let (ab, ba) = (one_way(a, b), one_way(b, a));
        (ab.0.max(ba.0), ab.1.max(ba.1))
    }

    /// Both stretches of one job: (one pass, twin), their sub-steps equal.
    fn both(scene: &Scene, at: f32, stretch: f32, resolution: u32) -> (LevelSet, LevelSet) {
        let (a, mut one) = composed(scene, at, stretch, resolution);
        let mut twin = one.try_clone().unwrap();
        let p = Progress::new();
        let (n1, lag1) =
            super::super::trace::stretch(&mut one, &a.particles, &a.trajectories, u64::MAX, &p)
                .unwrap();
        let (n2, lag2) = super::stretch(&mut twin, &a.particles, &a.trajectories, &p).unwrap();
        assert!(
            n1 > 3 && n1 == n2 && lag1 == lag2,
            "{n1} {n2} {lag1} {lag2}"
        );
        (one, twin)
    }

    #[test]
    fn the_one_pass_stretches_a_sphere_as_the_substepped_twin() {
        use crate::synth::{Object, Shape, Track, glb};
        let sphere = Object {
            name: "ball".into(),
            shape: Shape::icosphere(0.1, 4),
            translation: [0.0; 3],
            track: Some(Track {
                times: vec![0.0, 2.0],
                translations: Some(vec![[0.0; 3], [1.0, 0.0, 0.0]]),
                rotations: None,
                interpolation: "LINEAR",
            }),
        };
        let scene = crate::scene::load_slice(&glb(&[sphere]), None).unwrap();
        let (one, twin) = both(&scene, 1.5, 0.2, 80);
        let (v1, v2) = (one.volume().unwrap(), twin.volume().unwrap());
        let (mean, max) = surface_distance(&one, &twin);
        eprintln!("sphere: volume {v1} vs twin {v2}; distance mean {mean} max {max} voxels");
        assert!(
            (v1 / v2 - 1.0).abs() < 0.02,
            "volume {v1} vs the twin's {v2}"
        );
        assert!(
            mean < 0.2 && max < 0.75,
            "surfaces {mean} (mean), {max} (max) voxels apart"
        );
    }

    #[test]
    fn the_one_pass_stretches_cesium_man_as_the_substepped_twin() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/CesiumMan/CesiumMan.glb");
        let scene = crate::scene::load_path(&path).unwrap();
        let (one, twin) = both(&scene, 0.9, 0.2, 90);
        let (v1, v2) = (one.volume().unwrap(), twin.volume().unwrap());
        let (mean, max) = surface_distance(&one, &twin);
        eprintln!("CesiumMan: volume {v1} vs twin {v2}; distance mean {mean} max {max} voxels");
        assert!(
            (v1 / v2 - 1.0).abs() < 0.02,
            "volume {v1} vs the twin's {v2}"
        );
        assert!(
            mean < 0.15 && max < 1.5,
            "surfaces {mean} (mean), {max} (max) voxels apart"
        );
    }

    /// The one pass traces only near the stretched surface and gives the
    /// rest its cells' corners' side: against every voxel traced, no voxel
    /// changes side and none within a voxel of the surface changes value.
    #[test]
    fn tracing_near_the_surface_gives_every_voxel_its_side() {
        for (model, at, resolution) in [("BoxAnimated", 3.7, 150), ("RecursiveSkeletons", 2.0, 150)]
        {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join(format!("tests/data/{model}/{model}.glb"));
            let scene = crate::scene::load_path(&path).unwrap();
            let (a, ls) = composed(&scene, at, 0.2, resolution);
            let (every, near) =
                super::super::trace::values_both_ways(&ls, &a.particles, &a.trajectories).unwrap();
            assert_eq!(every.len(), near.len());
            let voxel = ls.voxel_size() as f32;
            let sides = every
                .iter()
                .zip(&near)
                .filter(|(e, n)| (**e < 0.0) != (**n < 0.0))
                .count();
            let differ = every.iter().zip(&near).filter(|(e, n)| e != n).count();
            let close_differ = every
                .iter()
                .zip(&near)
                .filter(|(e, n)| e != n && e.abs().min(n.abs()) < voxel)
                .count();
            eprintln!(
                "{model}: {} voxels, {differ} given another value, {close_differ} of them within a voxel of the surface, {sides} on another side",
                every.len()
            );
            assert_eq!(sides, 0, "{model}: voxels on another side");
            assert_eq!(
                close_differ, 0,
                "{model}: voxels near the surface not traced"
            );
            assert!(differ > 0, "{model}: no cell left untraced");
        }
    }
}
