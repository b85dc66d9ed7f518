//! Temporal snapshots of spheres in generated glTF, against analytic answers.

mod common;

use common::*;
use futurist::mesh::check::check;
use futurist::sculpt::{Settings, Technique, sculpt};
use futurist::synth::{Shape, glb};
use futurist::technique::temporal::{self, Steps};

fn temporal(n: usize) -> Technique {
    Technique::Temporal(temporal::Settings {
        steps: Steps::Count(n),
        ..Default::default()
    })
}

/// A ball of radius 0.1 m moving from the origin to `x` m along x in 1 s.
fn ball_moving_x(x: f32) -> futurist::scene::Scene {
    futurist::scene::load_slice(
        &glb(&[moving_sphere(0.1, &[(0.0, [0.0; 3]), (1.0, [x, 0.0, 0.0])])]),
        None,
    )
    .unwrap()
}

/// Scale (mm per m) that fits a sphere of radius r sweeping `path` m into 100 mm.
fn mm_per_m(r: f64, path: f64) -> f64 {
    100.0 / (path + 2.0 * r)
}

#[test]
fn separate_copies_have_the_analytic_volume_and_one_body_each() {
    let r = 0.1f32;
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(r, &[(0.0, [0.0; 3]), (1.0, [1.0, 0.0, 0.0])])]),
        None,
    )
    .unwrap();
    let s = sculpt(
        &scene,
        &Settings {
            technique: temporal(4),
            bridge: None,
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let m = &s.report.mesh;
    assert!(m.printable(), "{m:?}");
    assert_eq!(m.bodies, 4);
    let k = mm_per_m(0.1, 1.0);
    // The input is an icosphere; compare with its own volume (and the ideal ball, looser).
    let poly = Shape::icosphere(r, 4).volume() * k.powi(3);
    let rel = (m.volume - 4.0 * poly).abs() / (4.0 * poly);
    assert!(rel < 0.02, "volume {} vs {} ({rel})", m.volume, 4.0 * poly);
    assert!((m.volume - 4.0 * ball(0.1 * k)).abs() / (4.0 * ball(0.1 * k)) < 0.03);
    // Bounds: path plus diameter along x = 100 mm, diameter across, within a voxel.
    let v = s.report.voxel_mm as f32;
    let ext = |i: usize| m.bbox_max[i] - m.bbox_min[i];
    assert!((ext(0) - 100.0).abs() <= v, "x extent {}", ext(0));
    let d = (0.2 * k) as f32;
    assert!(
        (ext(1) - d).abs() <= v && (ext(2) - d).abs() <= v,
        "{} {} vs {d}",
        ext(1),
        ext(2)
    );
    // Standing on the bed, centred in x and y.
    assert!(m.bbox_min[2].abs() <= v && (m.bbox_min[0] + m.bbox_max[0]).abs() <= 2.0 * v);
    // Stamps: 4 copies, evenly spaced in time and in x.
    let xs: Vec<f32> = s.report.stamps.iter().map(|st| st.centre_mm[0]).collect();
    assert_eq!(xs.len(), 4);
    for w in xs.windows(2) {
        assert!(((w[1] - w[0]) as f64 - k / 3.0).abs() < 0.01, "{xs:?}");
    }
}

#[test]
fn overlapping_copies_match_the_analytic_union() {
    for d in [0.05f64, 0.1, 0.15] {
        let r = 0.1;
        let scene = futurist::scene::load_slice(
            &glb(&[moving_sphere(
                r as f32,
                &[(0.0, [0.0; 3]), (1.0, [d as f32, 0.0, 0.0])],
            )]),
            None,
        )
        .unwrap();
        let s = sculpt(
            &scene,
            &Settings {
                technique: temporal(2),
                ..geometry_only()
            },
            &futurist::progress::Progress::new(),
        )
        .unwrap();
        let m = &s.report.mesh;
        assert!(m.printable(), "{m:?}");
        assert_eq!(m.bodies, 1);
        let k = mm_per_m(r, d);
        let want = two_balls(r * k, d * k);
        let rel = (m.volume - want).abs() / want;
        assert!(
            rel < 0.02,
            "d={d}: volume {} vs analytic {want} ({rel})",
            m.volume
        );
    }
}

#[test]
fn touching_copies_are_printable_with_twice_the_volume() {
    let r = 0.1;
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(r, &[(0.0, [0.0; 3]), (1.0, [0.2, 0.0, 0.0])])]),
        None,
    )
    .unwrap();
    let s = sculpt(
        &scene,
        &Settings {
            technique: temporal(2),
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let m = &s.report.mesh;
    assert!(m.printable(), "{m:?}");
    let k = mm_per_m(0.1, 0.2);
    let want = 2.0 * Shape::icosphere(0.1, 4).volume() * k.powi(3);
    assert!(
        (m.volume - want).abs() / want < 0.02,
        "{} vs {want}",
        m.volume
    );
}

#[test]
fn gltf_y_up_metres_become_z_up_millimetres() {
    // Rising along glTF +Y: the sculpture is tall in output Z.
    let up = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            0.1,
            &[(0.0, [0.0; 3]), (1.0, [0.0, 1.0, 0.0])],
        )]),
        None,
    )
    .unwrap();
    let s = sculpt(
        &up,
        &Settings {
            technique: temporal(3),
            size: 60.0,
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let m = &s.report.mesh;
    let v = s.report.voxel_mm as f32;
    assert!((m.bbox_max[2] - m.bbox_min[2] - 60.0).abs() <= v, "{m:?}");
    assert!((m.bbox_max[0] - m.bbox_min[0] - 10.0).abs() <= v);
    assert!((s.report.frame.scale - 50.0).abs() < 1e-3);
    // Moving toward the viewer (glTF +Z) goes to output -Y.
    let fwd = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            0.1,
            &[(0.0, [0.0; 3]), (1.0, [0.0, 0.0, 1.0])],
        )]),
        None,
    )
    .unwrap();
    let s = sculpt(
        &fwd,
        &Settings {
            technique: temporal(3),
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let ys: Vec<f32> = s.report.stamps.iter().map(|st| st.centre_mm[1]).collect();
    assert!(ys[0] > ys[1] && ys[1] > ys[2], "{ys:?}");
}

#[test]
fn per_copy_and_combined_strategies_agree() {
    use futurist::compose::Strategy;
    let scene = ball_moving_x(0.5);
    let base = Settings {
        technique: temporal(5),
        ..geometry_only()
    };
    let a = sculpt(&scene, &base, &futurist::progress::Progress::new()).unwrap();
    let b = sculpt(
        &scene,
        &Settings {
            strategy: Strategy::PerCopy,
            ..base
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let (va, vb) = (a.report.mesh.volume, b.report.mesh.volume);
    assert!((va - vb).abs() / va < 0.005, "{va} vs {vb}");
    assert!(check(&b.mesh).printable());
}

#[test]
fn the_same_input_and_settings_give_the_same_bytes() {
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            0.1,
            &[(0.0, [0.0; 3]), (1.0, [0.3, 0.2, 0.0])],
        )]),
        None,
    )
    .unwrap();
    let s = Settings {
        technique: temporal(6),
        ..geometry_only()
    };
    let a = futurist::mesh::formats::stl_bytes(
        &sculpt(&scene, &s, &futurist::progress::Progress::new())
            .unwrap()
            .mesh,
    );
    let b = futurist::mesh::formats::stl_bytes(
        &sculpt(&scene, &s, &futurist::progress::Progress::new())
            .unwrap()
            .mesh,
    );
    assert!(a == b, "STL bytes differ between two runs");
}

#[test]
fn too_many_voxels_is_refused_naming_the_setting() {
    let scene = ball_moving_x(1.0);
    let err = sculpt(
        &scene,
        &Settings {
            technique: temporal(4),
            max_voxels: 1000,
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .err()
    .unwrap();
    // The library names the setting by its key; the command line says
    // --max-voxels (tests/bad_input.rs).
    assert!(
        matches!(err, futurist::Error::TooManyVoxels { limit: 1000, .. })
            && err.to_string().contains("more than max_voxels 1000"),
        "{err}"
    );
}

#[test]
fn snapshots_carry_the_meshing_band_and_a_vdb_the_full_one() {
    let scene = ball_moving_x(1.0);
    let s = Settings {
        technique: temporal(4),
        ..geometry_only()
    };
    // Meshing reads no distance past two voxels: the union is rasterised
    // with that band; a fillet reads farther and gets the full one.
    assert_eq!(s.compose_half_width(), 2.0);
    let blended = Settings {
        blend: 1.0,
        ..s.clone()
    };
    assert_eq!(blended.compose_half_width(), s.half_width);
    let out = sculpt(&scene, &s, &futurist::progress::Progress::new()).unwrap();
    assert_eq!(out.level_set.half_width(), 2.0);
    // A .vdb is written with OpenVDB's band of three, and holds the same
    // solid as the mesh.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("walk.vdb");
    out.write(&path).unwrap();
    let back = futurist::vdb::LevelSet::read_vdb(&path).unwrap();
    assert_eq!(back.half_width(), futurist::vdb::DEFAULT_HALF_WIDTH);
    let (v, m) = (back.volume().unwrap(), out.report.mesh.volume);
    assert!((v - m).abs() / m < 0.01, "vdb {v} vs mesh {m}");
    assert!(back.active_voxel_count() > out.level_set.active_voxel_count());
}
