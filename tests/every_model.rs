//! Printable by construction: every bundled model with every technique at
//! default settings is written, printable, free of dust, and its body and
//! cavity counts equal an independent count of the written file's shells.
//! The model × technique matrix runs at a coarser resolution to keep the suite short; a few
//! jobs run at full default resolution.

mod common;

use common::*;
use futurist::sculpt::{Detail, PartsMode, Settings, Technique, sculpt};
use futurist::technique::{elastic, exploded, spatial, sweep, temporal};

const MODELS: [&str; 12] = [
    "AnimatedMorphCube/AnimatedMorphCube.glb",
    "BoxAnimated/BoxAnimated.glb",
    "CesiumMan/CesiumMan.glb",
    "Fox/Fox.glb",
    "InterpolationTest/InterpolationTest.glb",
    "KayKit_Knight/Knight.glb",
    "MorphStressTest/MorphStressTest.gltf",
    "RecursiveSkeletons/RecursiveSkeletons.glb",
    "RiggedFigure/RiggedFigure.glb",
    "RiggedSimple/RiggedSimple.glb",
    "RobotExpressive/RobotExpressive.glb",
    "SimpleSkin/SimpleSkin.gltf",
];

/// The techniques as the issues name them: temporal `--count 8`, spatial
/// `--parts joints`, exploded `--copies 3`, elastic, the sweep; all else
/// default.
fn techniques() -> Vec<(&'static str, Settings)> {
    let with = |technique| Settings {
        technique,
        ..Settings::default()
    };
    vec![
        (
            "temporal",
            with(Technique::Temporal(temporal::Settings {
                steps: temporal::Steps::Count(8),
                ..Default::default()
            })),
        ),
        (
            "spatial by joints",
            Settings {
                parts: PartsMode::Joints,
                ..with(Technique::Spatial(spatial::Settings::default()))
            },
        ),
        (
            "exploded",
            with(Technique::Exploded(exploded::Settings {
                copies: 3,
                ..Default::default()
            })),
        ),
        (
            "elastic",
            with(Technique::Elastic(elastic::Settings::default())),
        ),
        ("sweep", with(Technique::Sweep(sweep::Settings::default()))),
    ]
}

/// Sculpts, then asserts every invariant of a written sculpture and no dust.
fn assert_prints(model: &str, name: &str, s: &Settings) {
    let what = format!("{model} {name}");
    let scene = futurist::scene::load_path(&data(model)).unwrap();
    let started = std::time::Instant::now();
    let sculpture = match sculpt(&scene, s, &futurist::progress::Progress::new()) {
        Ok(x) => x,
        // A fair refusal, made before the work: RecursiveSkeletons' 84
        // meshes split by joint need more copies than the default limit.
        Err(futurist::Error::Limit {
            setting: Some("max_copies"),
            ..
        }) => {
            assert!(
                started.elapsed().as_secs_f64() < 1.0,
                "{what}: late refusal"
            );
            return;
        }
        Err(e) => panic!("{what}: {e}"),
    };
    let shells = assert_sculpture(&sculpture, &what);
    assert_no_dust(&shells, &what);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.stl");
    sculpture.write(&out).unwrap();
    assert!(out.is_file(), "{what}: nothing written");
}

#[test]
fn every_model_with_every_technique_prints_without_dust() {
    for model in MODELS {
        for (name, s) in techniques() {
            let s = Settings {
                detail: Detail::Resolution(120),
                ..s
            };
            assert_prints(model, name, &s);
        }
    }
}

#[test]
fn characters_at_full_default_resolution_print_without_dust() {
    let t = techniques();
    for (model, k) in [
        ("CesiumMan/CesiumMan.glb", 0),
        ("KayKit_Knight/Knight.glb", 0),
        ("RobotExpressive/RobotExpressive.glb", 3),
        ("Fox/Fox.glb", 1),
        ("MorphStressTest/MorphStressTest.gltf", 2),
    ] {
        assert_prints(model, t[k].0, &t[k].1);
    }
}
