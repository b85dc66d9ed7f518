//! Exploded snapshots: counts, bounds, seeds, and whole real characters.

mod common;

use common::*;
use futurist::sculpt::{Detail, Settings, Technique, sculpt};
use futurist::technique::exploded::{self, Timing};
use glam::Vec3;

fn exploded(e: exploded::Settings) -> Technique {
    Technique::Exploded(e)
}

#[test]
fn piece_and_stamp_counts_match_the_settings_and_stay_in_the_swept_box() {
    let scene = futurist::scene::load_path(&data("Fox/Fox.glb")).unwrap();
    let tris = scene.meshes[0].triangles.len();
    for (piece_size, copies) in [(1usize, 3usize), (6, 2)] {
        let e = exploded::Settings {
            piece_size,
            copies,
            ..Default::default()
        };
        let s = sculpt(
            &scene,
            &Settings {
                clip: Some("Run".into()),
                technique: exploded(e),
                detail: Detail::Resolution(200),
                ..geometry_only()
            },
        )
        .unwrap();
        let r = s.report.exploded.as_ref().unwrap();
        if piece_size == 1 {
            assert_eq!(r.pieces, tris);
        } else {
            assert!(
                r.pieces >= tris / piece_size && r.pieces < tris,
                "{} pieces of {tris}",
                r.pieces
            );
        }
        assert_eq!(r.stamps, r.pieces * copies);
        assert!(s.report.mesh.printable(), "{:?}", s.report.mesh.failure());
        // The swept box: the fox over the whole clip, densely sampled, in the print frame.
        let clip = &scene.clips[2];
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for k in 0..=200 {
            let pose = scene.pose(Some(2), clip.start + clip.duration() * k as f32 / 200.0);
            for p in scene.posed_points(0, &pose) {
                let q = s.report.frame.apply(p);
                lo = lo.min(q);
                hi = hi.max(q);
            }
        }
        let slack = r.thickness_mm + 2.0 * s.report.voxel_mm as f32;
        let m = &s.report.mesh;
        for k in 0..3 {
            assert!(
                m.bbox_min[k] >= lo[k] - slack && m.bbox_max[k] <= hi[k] + slack,
                "axis {k}: {m:?} vs {lo} {hi}"
            );
        }
    }
}

#[test]
fn same_seed_same_bytes_other_seed_other_arrangement() {
    let scene = futurist::scene::load_path(&data("RiggedSimple/RiggedSimple.glb")).unwrap();
    let run = |seed| {
        let e = exploded::Settings {
            seed,
            copies: 3,
            scale_jitter: 0.2,
            ..Default::default()
        };
        let s = sculpt(
            &scene,
            &Settings {
                technique: exploded(e),
                detail: Detail::Resolution(150),
                ..geometry_only()
            },
        )
        .unwrap();
        assert!(s.report.mesh.printable());
        futurist::mesh::formats::stl_bytes(&s.mesh)
    };
    let a = run(7);
    assert!(a == run(7), "same seed gave different bytes");
    assert!(a != run(8), "another seed gave the same sculpture");
}

#[test]
fn morph_target_and_skinned_models_explode_into_printable_solids() {
    let cube =
        futurist::scene::load_path(&data("AnimatedMorphCube/AnimatedMorphCube.glb")).unwrap();
    let e = exploded::Settings {
        copies: 6,
        timing: Timing::Uniform,
        ..Default::default()
    };
    let s = sculpt(
        &cube,
        &Settings {
            technique: exploded(e),
            detail: Detail::Resolution(200),
            ..geometry_only()
        },
    )
    .unwrap();
    assert!(s.report.mesh.printable(), "{:?}", s.report.mesh.failure());
    let stress = futurist::scene::load_path(&data("MorphStressTest/MorphStressTest.gltf")).unwrap();
    let e = exploded::Settings {
        copies: 2,
        piece_size: 4,
        ..Default::default()
    };
    let s = sculpt(
        &stress,
        &Settings {
            clip: Some("TheWave".into()),
            technique: exploded(e),
            detail: Detail::Resolution(200),
            ..geometry_only()
        },
    )
    .unwrap();
    assert!(s.report.mesh.printable(), "{:?}", s.report.mesh.failure());
}

#[test]
fn thin_blocks_are_clamped_and_said_so() {
    let scene = futurist::scene::load_path(&data("RiggedFigure/RiggedFigure.glb")).unwrap();
    let e = exploded::Settings {
        thickness: 0.01,
        copies: 2,
        ..Default::default()
    };
    let s = sculpt(
        &scene,
        &Settings {
            technique: exploded(e),
            detail: Detail::Resolution(150),
            ..geometry_only()
        },
    )
    .unwrap();
    assert!(s.report.mesh.printable());
    let r = s.report.exploded.as_ref().unwrap();
    assert!((r.thickness_mm - 2.0 * s.report.voxel_mm as f32).abs() < 1e-4);
    assert!(s.report.warnings.iter().any(|w| w.contains("--thickness")));
    assert!(s.report.mesh.volume > 0.0 && s.report.mesh.bodies > 0);
}

/// The scale: every triangle of CesiumMan x 4 and of the Fox x 8, at --resolution 400.
#[test]
fn whole_characters_at_full_resolution() {
    let man = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let e = exploded::Settings {
        copies: 4,
        ..Default::default()
    };
    let s = sculpt(
        &man,
        &Settings {
            technique: exploded(e),
            detail: Detail::Resolution(400),
            ..geometry_only()
        },
    )
    .unwrap();
    assert!(s.report.mesh.printable(), "{:?}", s.report.mesh.failure());
    assert_eq!(s.report.exploded.as_ref().unwrap().stamps, 4672 * 4);
    let fox = futurist::scene::load_path(&data("Fox/Fox.glb")).unwrap();
    let e = exploded::Settings {
        copies: 8,
        ..Default::default()
    };
    let s = sculpt(
        &fox,
        &Settings {
            clip: Some("Walk".into()),
            technique: exploded(e),
            detail: Detail::Resolution(400),
            ..geometry_only()
        },
    )
    .unwrap();
    assert!(s.report.mesh.printable(), "{:?}", s.report.mesh.failure());
    assert_eq!(s.report.exploded.as_ref().unwrap().stamps, 576 * 8);
}
