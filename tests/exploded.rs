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
            &futurist::progress::Progress::new(),
        )
        .unwrap();
        let r = s.report.exploded.as_ref().unwrap();
        if piece_size == 1 {
            // A piece per triangle, but for those whose blocks would be dust.
            assert!(
                r.pieces <= tris && r.pieces * 10 >= tris * 9,
                "{} of {tris}",
                r.pieces
            );
        } else {
            assert!(
                r.pieces >= tris / piece_size && r.pieces < tris,
                "{} pieces of {tris}",
                r.pieces
            );
        }
        assert_eq!(r.stamps, r.pieces * copies);
        assert_sculpture(&s, "exploded #1");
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
            &futurist::progress::Progress::new(),
        )
        .unwrap();
        assert_sculpture(&s, "exploded #2");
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
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "exploded #3");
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
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "exploded #4");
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
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "exploded #5");
    let r = s.report.exploded.as_ref().unwrap();
    assert!((r.thickness_mm - 2.0 * s.report.voxel_mm as f32).abs() < 1e-4);
    assert!(
        s.report
            .warnings
            .iter()
            .any(|w| w.contains("`thickness` 0.01 mm is thinner than two voxels"))
    );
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
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "exploded #6");
    // Every triangle is a piece, but for the few whose blocks would be dust
    // (under 8 voxels with --min-wall 0), which grow into a neighbour.
    let r = s.report.exploded.as_ref().unwrap();
    assert!(r.pieces <= 4672 && r.pieces >= 4600, "{} pieces", r.pieces);
    assert_eq!(r.stamps, r.pieces * 4);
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
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "exploded #7");
    assert_eq!(s.report.exploded.as_ref().unwrap().stamps, 576 * 8);
}

#[test]
fn pieces_partition_the_surface_and_grow_until_their_blocks_print() {
    let man = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let mesh = &man.meshes[man.parts[0].mesh];
    let pts = man.posed_points(0, &man.pose(Some(0), 0.0));
    let area: Vec<f32> = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| pts[i as usize]);
            0.5 * (b - a).cross(c - a).length()
        })
        .collect();
    let mut sorted = area.clone();
    sorted.sort_by(f32::total_cmp);
    let floor = sorted[sorted.len() / 4];
    let pieces = exploded::pieces(&man, 1, &[floor], std::slice::from_ref(&area));
    let mut seen = vec![0u32; area.len()];
    for p in &pieces {
        for &t in &p.triangles {
            seen[t as usize] += 1;
        }
    }
    assert!(
        seen.iter().all(|&n| n == 1),
        "every triangle in exactly one piece"
    );
    let small = pieces
        .iter()
        .filter(|p| p.triangles.iter().map(|&t| area[t as usize]).sum::<f32>() < floor)
        .count();
    // A piece stays small only when its neighbours were all taken first.
    assert!(
        small * 100 < pieces.len(),
        "{small} of {} pieces small",
        pieces.len()
    );
    assert!(pieces.len() < area.len() && pieces.len() > area.len() / 4);
}

/// At default settings the blocks are rounded by half `--min-wall` (cores
/// dilated): nothing in them is thin, so the full wall check finds nothing
/// and no thickening round runs; with thickening off they keep their sharp
/// edges. Either way the blocks span the thickness asked for.
#[test]
fn blocks_are_printable_by_construction() {
    let man = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let e = exploded::Settings {
        copies: 2,
        ..Default::default()
    };
    let at = |settings: Settings| {
        sculpt(
            &man,
            &Settings {
                technique: exploded(e),
                ..settings
            },
            &futurist::progress::Progress::new(),
        )
        .unwrap()
    };
    let rounded = at(Settings::default());
    let shells = assert_sculpture(&rounded, "rounded blocks");
    assert_no_dust(&shells, "rounded blocks");
    let r = &rounded.report;
    assert!(r.print.problems.is_empty(), "{:?}", r.print.problems);
    assert_eq!(r.print.thinnest_wall, None, "a wall under --min-wall");
    assert!(r.thickening.is_none(), "{:?}", r.thickening);
    let rounding = r.exploded.as_ref().unwrap().rounding_mm;
    assert!((rounding - (0.4 + 0.25 * r.voxel_mm as f32)).abs() < 1e-5);
    let sharp = at(Settings {
        thicken: false,
        ..Settings::default()
    });
    assert_sculpture(&sharp, "sharp blocks");
    assert_eq!(sharp.report.exploded.as_ref().unwrap().rounding_mm, 0.0);
    assert!(sharp.report.print.thinnest_wall.is_some_and(|t| t < 0.8));
    // Rounding takes the blocks' edges and grows their rims by the same
    // radius: the volume stays within a fifth, the bounds within a radius.
    let (a, b) = (r.mesh.volume, sharp.report.mesh.volume);
    assert!((a / b - 1.0).abs() < 0.2, "{a} vs {b}");
    for k in 0..3 {
        let (lo, hi) = (r.mesh.bbox_min[k], r.mesh.bbox_max[k]);
        let (slo, shi) = (sharp.report.mesh.bbox_min[k], sharp.report.mesh.bbox_max[k]);
        assert!((lo - slo).abs() < 0.6 && (hi - shi).abs() < 0.6, "axis {k}");
    }
}
