//! The guaranteed mesher on sculptures of the bundled models that are known
//! to give non-manifold or non-printable `volumeToMesh` output at full
//! resolution (see `examples/mesher_compare.rs` for those runs and timings):
//! here at a lower resolution, to stay fast. The `#[ignore]`d test runs the
//! full-resolution cases (`cargo test --release --test mesher_models -- --ignored`).

mod common;

use common::*;
use futurist::mesh::TriMesh;
use futurist::mesh::check::check;
use futurist::mesh::intersect::self_intersections;
use futurist::mesh::solid::{CleanSettings, mesh_clean};
use futurist::sculpt::{Detail, Settings, Technique, sculpt};
use futurist::technique::{elastic, exploded, temporal};

fn cases(scale: f32) -> Vec<(&'static str, &'static str, Settings)> {
    let res = |r: f32| Detail::Resolution((r * scale) as u32);
    vec![
        (
            "elastic CesiumMan --stretch 0.2",
            "CesiumMan/CesiumMan.glb",
            Settings {
                technique: Technique::Elastic(elastic::Settings {
                    stretch: 0.2,
                    ..Default::default()
                }),
                detail: res(400.0),
                ..geometry_only()
            },
        ),
        (
            "elastic RobotExpressive",
            "RobotExpressive/RobotExpressive.glb",
            Settings {
                technique: Technique::Elastic(elastic::Settings::default()),
                detail: res(400.0),
                ..geometry_only()
            },
        ),
        (
            "exploded MorphStressTest copies 3 seed 2",
            "MorphStressTest/MorphStressTest.gltf",
            Settings {
                technique: Technique::Exploded(exploded::Settings {
                    copies: 3,
                    seed: 2,
                    ..Default::default()
                }),
                detail: res(400.0),
                ..geometry_only()
            },
        ),
        (
            "temporal Knight count 6",
            "KayKit_Knight/Knight.glb",
            Settings {
                technique: Technique::Temporal(temporal::Settings {
                    steps: temporal::Steps::Count(6),
                    ..Default::default()
                }),
                detail: res(300.0),
                ..geometry_only()
            },
        ),
    ]
}

fn run(scale: f32, only: Option<usize>) {
    for (i, (what, file, settings)) in cases(scale).into_iter().enumerate() {
        if only.is_some_and(|o| o != i) {
            continue;
        }
        let scene = futurist::scene::load_path(&data(file)).unwrap();
        let mut ls = sculpt(&scene, &settings, &futurist::progress::Progress::new())
            .unwrap()
            .level_set;
        for keep_cavities in [false, true] {
            let s = CleanSettings {
                floor_mm3: 1.0,
                keep_cavities,
            };
            let mut copy = ls.try_clone().unwrap();
            let (mesh, report) = mesh_clean(&mut copy, &s).unwrap();
            let r = check(&mesh);
            assert!(r.printable(), "{what}: {:?}", r.failure());
            assert_eq!(
                (r.bodies, r.cavities),
                (report.bodies, report.cavities_kept),
                "{what}"
            );
            assert_eq!(r.shells, report.bodies + report.cavities_kept, "{what}");
            let w = TriMesh::welded(&mesh.positions, &mesh.triangles);
            assert_eq!(w.positions.len(), mesh.positions.len(), "{what}: welding");
            assert_eq!(
                self_intersections(&mesh, 1000),
                0,
                "{what}: self-intersections"
            );
            eprintln!(
                "{what} (scale {scale}, keep cavities {keep_cavities}): {} triangles, {} flips, {} bodies, {} dust, {} cavities filled, {} kept",
                r.triangles,
                report.flips,
                report.bodies,
                report.dust_removed,
                report.cavities_filled,
                report.cavities_kept
            );
        }
        // The written-back level set remeshes to the same mesh, with nothing to do.
        let (m1, _) = mesh_clean(&mut ls, &CleanSettings::default()).unwrap();
        let (m2, r2) = mesh_clean(&mut ls, &CleanSettings::default()).unwrap();
        assert_eq!(
            (r2.flips, r2.dust_removed, r2.cavities_filled),
            (0, 0, 0),
            "{what}"
        );
        assert_eq!(m1, m2, "{what}");
    }
}

#[test]
fn elastic_cesium_man_stretch_0_2() {
    run(0.4, Some(0));
}

#[test]
fn elastic_robot_expressive() {
    run(0.4, Some(1));
}

#[test]
fn exploded_morph_stress_test_copies_3_seed_2() {
    run(0.4, Some(2));
}

#[test]
fn temporal_knight_count_6() {
    run(0.4, Some(3));
}

#[test]
#[ignore = "full resolution: about a minute"]
fn all_at_full_resolution() {
    run(1.0, None);
}
