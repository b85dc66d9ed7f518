//! Spatial snapshots spaced by the fastest point of each part: a bar that
//! turns about its own centre (which never moves) and CesiumMan's swinging
//! limbs, against the posed motion and a temporal snapshot.

mod common;

use common::*;
use futurist::mesh::formats::MeshFormat;
use futurist::progress::Progress;
use futurist::scene::Scene;
use futurist::sculpt::{Detail, PartsMode, Settings, Technique, sculpt};
use futurist::synth::{glb, spinning_bar};
use futurist::technique::spatial::{self, SpacingBy};
use futurist::technique::temporal::{self, Steps};
use glam::Vec3;

/// The bar: 2 m long, 0.1 m thick, half a turn in 2 s.
fn bar() -> Scene {
    futurist::scene::load_slice(&glb(&[spinning_bar(2.0, 0.1, 0.5, 2.0)]), None).unwrap()
}

fn spatial_by(by: SpacingBy, detail: Detail) -> Settings {
    Settings {
        technique: Technique::Spatial(spatial::Settings {
            spacing_by: by,
            ..Default::default()
        }),
        detail,
        ..geometry_only()
    }
}

/// The centre of the bar's +X end (mean of its four corners there) at
/// `t`, in the sculpture's print frame.
fn tip(scene: &Scene, frame: &futurist::frame::Frame, t: f32) -> Vec3 {
    let pts = scene.posed_points(0, &scene.pose(Some(0), t));
    let rest = &scene.meshes[0].positions;
    let end: Vec<Vec3> = (0..rest.len())
        .filter(|&i| rest[i].x > 0.0)
        .map(|i| frame.apply(pts[i]))
        .collect();
    assert_eq!(end.len(), 4);
    end.iter().copied().sum::<Vec3>() / 4.0
}

#[test]
fn a_spinning_bar_gets_copies_one_spacing_apart_at_its_tips() {
    let scene = bar();
    let detail = Detail::Resolution(100);
    let s = sculpt(
        &scene,
        &spatial_by(SpacingBy::Fastest, detail),
        &Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "spinning bar, fastest");
    let rep = &s.report;
    let path = &rep.paths[0];
    let times: Vec<f32> = rep.stamps.iter().map(|st| st.time).collect();
    assert!(times.len() >= 4, "half a turn of a bar: {times:?}");
    assert_eq!(path.copies, times.len());
    let tips: Vec<Vec3> = times.iter().map(|&t| tip(&scene, &rep.frame, t)).collect();
    let gaps: Vec<f32> = tips.windows(2).map(|w| w[0].distance(w[1])).collect();
    let spacing = path.spacing_mm;
    // Every copy but the last (the end of the range) is one spacing on.
    for (k, g) in gaps[..gaps.len() - 1].iter().enumerate() {
        assert!(
            (g / spacing - 1.0).abs() < 0.05,
            "tip gap {k}: {g} of {spacing} mm, {gaps:?}"
        );
    }
    assert!(gaps[gaps.len() - 1] <= 1.05 * spacing, "{gaps:?}");
    assert_eq!(*times.last().unwrap(), 2.0);
    // The pace was set by a corner at one end of the bar.
    let pace = path.pace.as_ref().expect("a pace");
    assert!(pace.vertex.is_some(), "{pace:?}");
    assert!(
        pace.place.contains("left") || pace.place.contains("right"),
        "{pace:?}"
    );
    // The eight corners move as far as each other: the one named set at
    // least one copy, and no more than there are.
    assert!((1..times.len()).contains(&pace.copies), "{pace:?}");

    // The union is the fan a temporal snapshot of as many copies makes.
    let temporal = Settings {
        technique: Technique::Temporal(temporal::Settings {
            steps: Steps::Count(times.len()),
            ..Default::default()
        }),
        ..spatial_by(SpacingBy::Fastest, detail)
    };
    let t = sculpt(&scene, &temporal, &Progress::new()).unwrap();
    assert_sculpture(&t, "spinning bar, temporal");
    let (vs, vt) = (rep.mesh.volume, t.report.mesh.volume);
    assert!(
        (vs / vt - 1.0).abs() < 0.03,
        "spatial {vs} vs temporal {vt} mm³"
    );
    // ...and far more than one bar: the half-turn fan, not one copy.
    let one = 100.0 * 5.0 * 5.0;
    assert!(vs > 2.0 * one, "{vs} mm³");

    // By the centre, which never moves: one copy, and a warning saying how
    // many the fastest point gives.
    let c = sculpt(
        &scene,
        &spatial_by(SpacingBy::Centre, detail),
        &Progress::new(),
    )
    .unwrap();
    assert_eq!(c.report.stamps.len(), 1);
    let warning = format!(
        "the part's centre does not move; spacing by its fastest point would give {} copies",
        times.len()
    );
    assert!(
        c.report.warnings.contains(&warning),
        "{:?}",
        c.report.warnings
    );
    assert!(
        !rep.warnings
            .iter()
            .any(|w| w.contains("centre does not move"))
    );
}

#[test]
fn the_command_line_names_the_rule_and_the_point_that_set_the_pace() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("bar.glb");
    std::fs::write(&input, glb(&[spinning_bar(2.0, 0.1, 0.5, 2.0)])).unwrap();
    let (stl, json) = (dir.path().join("bar.stl"), dir.path().join("bar.json"));
    let run = |by: &str| {
        futurist(&[
            "sculpt",
            input.to_str().unwrap(),
            "--technique",
            "spatial",
            "--spacing-by",
            by,
            "--resolution",
            "60",
            "-o",
            stl.to_str().unwrap(),
            "--report",
            json.to_str().unwrap(),
        ])
    };
    let out = run("fastest");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("part 'bar'"))
        .expect(&text);
    assert!(line.contains("paced by vertex"), "{line}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let path = &report["report"]["paths"][0];
    assert_eq!(path["spacing_by"], "fastest");
    let copies = path["copies"].as_u64().unwrap();
    assert!(copies >= 4, "{path}");
    assert!(path["pace"]["vertex"].is_u64(), "{path}");
    assert_eq!(
        report["report"]["settings"]["technique"]["spacing_by"],
        "fastest"
    );

    let out = run("centre");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!(
            "warning: the part's centre does not move; spacing by its fastest point would give {copies} copies"
        )),
        "{err}"
    );
    let out = run("middle");
    assert_eq!(out.status.code(), Some(2), "a bad choice is a usage error");
}

#[test]
fn cesium_man_s_wrists_and_feet_get_more_copies_than_his_torso() {
    let man = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let settings = Settings {
        parts: PartsMode::Joints,
        technique: Technique::Spatial(spatial::Settings::default()),
        detail: Detail::Resolution(80),
        ..Settings::default()
    };
    let s = sculpt(&man, &settings, &Progress::new()).unwrap();
    let shells = assert_sculpture(&s, "CesiumMan spatial by joints, fastest");
    assert_no_dust(&shells, "CesiumMan spatial by joints, fastest");
    let rep = &s.report;
    let path = |name: &str| {
        let p = rep.paths.iter().find(|p| p.part_name.ends_with(name));
        p.unwrap_or_else(|| panic!("no part {name}"))
    };
    let copies = |name: &str| path(name).copies;
    let torso = [
        "Skeleton_torso_joint_1",
        "Skeleton_torso_joint_2",
        "torso_joint_3",
    ]
    .map(copies)
    .into_iter()
    .max()
    .unwrap();
    for limb in [
        "Skeleton_arm_joint_L__2_",
        "Skeleton_arm_joint_R__3_",
        "leg_joint_L_5",
        "leg_joint_R_5",
    ] {
        assert!(
            copies(limb) > torso,
            "{limb}: {} vs torso {torso}",
            copies(limb)
        );
        // Its pace was set by a vertex of its own surface, bound to a joint.
        let pace = path(limb).pace.as_ref().expect("a limb moves");
        assert!(pace.vertex.is_some() && pace.joint.is_some(), "{pace:?}");
    }
    assert_eq!(
        rep.stamps.len(),
        rep.paths.iter().map(|p| p.copies).sum::<usize>()
    );
}

#[test]
fn the_same_input_and_settings_make_the_same_bytes() {
    let scene = bar();
    let settings = spatial_by(SpacingBy::Fastest, Detail::Resolution(60));
    let a = sculpt(&scene, &settings, &Progress::new()).unwrap();
    let b = sculpt(&scene, &settings, &Progress::new()).unwrap();
    assert_eq!(
        MeshFormat::Stl.bytes(&a.mesh),
        MeshFormat::Stl.bytes(&b.mesh)
    );
    assert_eq!(a.report.paths, b.report.paths);
    let times = |s: &futurist::sculpt::Sculpture| -> Vec<u32> {
        s.report.stamps.iter().map(|st| st.time.to_bits()).collect()
    };
    assert_eq!(times(&a), times(&b));
}
