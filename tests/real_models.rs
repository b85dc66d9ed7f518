//! Temporal snapshots of the real animated models in tests/data: every one
//! must come out closed, manifold and outward, at the right size.

mod common;

use common::*;
use futurist::mesh::check::check;
use futurist::sculpt::{Detail, Settings, Technique, sculpt};
use futurist::technique::temporal::{self, Steps};

fn snapshot(
    file: &str,
    clip: Option<&str>,
    copies: usize,
    resolution: u32,
) -> futurist::sculpt::Sculpture {
    let scene = futurist::scene::load_path(&data(file)).unwrap();
    let s = Settings {
        clip: clip.map(str::to_string),
        technique: Technique::Temporal(temporal::Settings {
            steps: Steps::Count(copies),
            ..Default::default()
        }),
        detail: Detail::Resolution(resolution),
        ..geometry_only()
    };
    let out = sculpt(&scene, &s, &futurist::progress::Progress::new())
        .unwrap_or_else(|e| panic!("{file}: {e}"));
    let m = &out.report.mesh;
    assert!(m.printable(), "{file}: {:?}", m.failure());
    // The checker in the report agrees with a fresh check of the mesh.
    assert_eq!(&check(&out.mesh), m);
    // Longest side is --size (100 mm) within two voxels.
    let longest = (0..3)
        .map(|i| m.bbox_max[i] - m.bbox_min[i])
        .fold(0.0, f32::max);
    let v = out.report.voxel_mm as f32;
    assert!(
        (longest - 100.0).abs() <= 2.0 * v,
        "{file}: longest side {longest}"
    );
    assert_eq!(out.report.stamps.len(), copies * scene.parts.len());
    // What a slicer reads back from the STL is the same printable mesh.
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("x.stl");
    out.write(&stl).unwrap();
    let back = check(&futurist::mesh::formats::read_mesh(&stl).unwrap());
    assert!(
        back.printable(),
        "{file}: STL read back: {:?}",
        back.failure()
    );
    assert_eq!((back.triangles, back.bodies), (m.triangles, m.bodies));
    assert!((back.volume - m.volume).abs() < 1e-6 * m.volume);
    out
}

#[test]
fn cesium_man_walk() {
    let s = snapshot("CesiumMan/CesiumMan.glb", None, 12, 250);
    assert_eq!(
        s.report.mesh.bodies, 1,
        "overlapping walk copies are one body"
    );
    assert_eq!(s.report.parts[0].solid, "closed");
}

#[test]
fn fox_run() {
    let s = snapshot("Fox/Fox.glb", Some("Run"), 6, 250);
    assert_eq!(s.report.clip.as_ref().unwrap().1, "Run");
}

#[test]
fn robot_expressive_walking_with_open_parts_filled() {
    let s = snapshot(
        "RobotExpressive/RobotExpressive.glb",
        Some("Walking"),
        5,
        250,
    );
    assert!(s.report.parts.iter().any(|p| p.solid == "filled"));
    assert!(s.report.warnings.iter().any(|w| w.contains("holes filled")));
}

#[test]
fn knight_walking() {
    snapshot("KayKit_Knight/Knight.glb", Some("Walking_A"), 5, 250);
}

#[test]
fn morph_stress_test_wave() {
    snapshot(
        "MorphStressTest/MorphStressTest.gltf",
        Some("TheWave"),
        4,
        250,
    );
}

#[test]
fn box_animated_non_manifold_input_becomes_shells() {
    let s = snapshot("BoxAnimated/BoxAnimated.glb", None, 4, 200);
    assert!(s.report.parts.iter().all(|p| p.solid == "shell"));
}

#[test]
fn recursive_skeletons_and_rigged_figure() {
    snapshot("RecursiveSkeletons/RecursiveSkeletons.glb", None, 3, 200);
    snapshot("RiggedFigure/RiggedFigure.glb", None, 4, 200);
}

#[test]
fn every_clip_of_the_fox_and_a_zero_length_knight_pose() {
    for clip in ["Survey", "Walk", "Run"] {
        snapshot("Fox/Fox.glb", Some(clip), 3, 150);
    }
    // A zero-length pose clip: all copies coincide, still one good solid.
    let scene = futurist::scene::load_path(&data("KayKit_Knight/Knight.glb")).unwrap();
    let pose = scene
        .clips
        .iter()
        .find(|c| c.duration() == 0.0)
        .expect("Knight has zero-length pose clips");
    let name = pose.name.clone();
    snapshot("KayKit_Knight/Knight.glb", Some(&name), 2, 150);
}
