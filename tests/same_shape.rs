//! The comparison the format tests use (`common::assert_same_shape`) can fail:
//! it measures a known offset and a known change of volume.

mod common;

use common::*;
use futurist::sculpt::{Sculpture, Settings, Technique, sculpt};
use futurist::synth::glb;
use futurist::technique::temporal::{self, Steps};

/// Two temporal copies of a ball of `radius` m moving 1 m along x, at 80 voxels.
fn two_balls_moving(radius: f32) -> Sculpture {
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            radius,
            &[(0.0, [0.0; 3]), (1.0, [1.0, 0.0, 0.0])],
        )]),
        None,
    )
    .unwrap();
    let settings = Settings {
        technique: Technique::Temporal(temporal::Settings {
            steps: Steps::Count(2),
            ..Default::default()
        }),
        detail: futurist::sculpt::Detail::Resolution(80),
        ..geometry_only()
    };
    sculpt(&scene, &settings, &futurist::progress::Progress::new()).unwrap()
}

#[test]
fn hausdorff_measures_an_offset_of_three_voxels() {
    let s = two_balls_moving(0.1);
    let voxel = s.report.voxel_mm;
    let same = one_sided_hausdorff(&s.mesh, &s.mesh, voxel);
    assert!(same < 0.1 * voxel, "a mesh against itself: {same} mm");
    let mut moved = s.mesh.clone();
    for p in &mut moved.positions {
        p[1] += 3.0 * voxel as f32;
    }
    let d = one_sided_hausdorff(&moved, &s.mesh, voxel);
    assert!(
        (d - 3.0 * voxel).abs() < 0.15 * voxel,
        "3 voxels up: {d} mm for a voxel of {voxel} mm"
    );
    assert_same_shape(&s, &s, voxel, "the same sculpture");
}

#[test]
fn a_larger_ball_is_not_the_same_shape() {
    let a = two_balls_moving(0.1);
    let b = two_balls_moving(0.106);
    let voxel = a.report.voxel_mm;
    let verdict = std::panic::catch_unwind(|| assert_same_shape(&a, &b, voxel, "radius 6% more"));
    assert!(
        verdict.is_err(),
        "a 6% larger radius passed as the same shape"
    );
}
