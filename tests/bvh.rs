//! BVH motion capture: the reader against analytic skeletons and against
//! the glTF its test file was exported from, the body it gives a skeleton,
//! every technique on it, and hostile files refused with one line.

mod common;

use std::path::{Path, PathBuf};

use common::*;
use futurist::scene::{Body, ReadOptions, Scene};
use futurist::sculpt::{Detail, PartsMode, Settings, Technique, sculpt};
use futurist::technique::{elastic, exploded, spatial, sweep, temporal};
use glam::Vec3;

fn open(path: &Path, options: &ReadOptions) -> futurist::Result<Scene> {
    futurist::scene::open(path, options)
}

/// `text` written as `name` in a new temporary folder.
fn written(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

/// The world position of node `name` at `time` of the first clip.
fn at(scene: &Scene, name: &str, time: f32) -> Vec3 {
    let node = scene.nodes.iter().position(|n| n.name == name);
    let node = node.unwrap_or_else(|| panic!("no node {name}"));
    let clip = (!scene.clips.is_empty()).then_some(0);
    scene.pose(clip, time).world[node].w_axis.truncate()
}

fn temporal(n: usize) -> Technique {
    Technique::Temporal(temporal::Settings {
        steps: temporal::Steps::Count(n),
        ..Default::default()
    })
}

/// One joint with rotation channels `order` at `angles` (degrees), its End
/// Site one unit along +X.
fn one_joint(order: &str, angles: [f32; 3]) -> String {
    let names: Vec<String> = order
        .chars()
        .map(|c| format!("{}rotation", c.to_ascii_uppercase()))
        .collect();
    format!(
        "HIERARCHY\nROOT j\n{{\n  OFFSET 0 0 0\n  CHANNELS 3 {}\n  End Site\n  {{\n    OFFSET 1 0 0\n  \
         }}\n}}\nMOTION\nFrames: 1\nFrame Time: 0.04\n{} {} {}\n",
        names.join(" "),
        angles[0],
        angles[1],
        angles[2]
    )
}

#[test]
fn rotation_channels_compose_in_the_order_listed() {
    // BVH composes intrinsically in the order listed: Zxy is Rz·Rx·Ry, applied to the End
    // Site's (1, 0, 0) from the right. Each angle is 90°, given in the channels' order.
    // Zxy: Ry (1,0,0) = (0,0,-1); Rx -> (0,1,0); Rz -> (-1,0,0).
    // Xyz: Rz (1,0,0) = (0,1,0); Ry -> (0,1,0); Rx -> (0,0,1).
    // Xzy with (90, 0, 0): Rx alone leaves (1,0,0); with Zx (90, 90): Rx first, then Rz -> (0,1,0).
    let cases: [(&str, [f32; 3], Vec3); 5] = [
        ("zxy", [90.0, 90.0, 90.0], Vec3::new(-1.0, 0.0, 0.0)),
        ("xyz", [90.0, 90.0, 90.0], Vec3::new(0.0, 0.0, 1.0)),
        ("xzy", [90.0, 0.0, 0.0], Vec3::new(1.0, 0.0, 0.0)),
        ("zxy", [90.0, 90.0, 0.0], Vec3::new(0.0, 1.0, 0.0)),
        // Rz(30)·Rx(0)·Ry(-90): Ry(-90) (1,0,0) = (0,0,1), Rz leaves it.
        ("zxy", [30.0, 0.0, -90.0], Vec3::new(0.0, 0.0, 1.0)),
    ];
    for (order, angles, expect) in cases {
        let (_d, path) = written("j.bvh", &one_joint(order, angles));
        let scene = open(&path, &ReadOptions::default()).unwrap();
        let end = at(&scene, "j/End Site", 0.0);
        assert!(
            end.distance(expect) < 1e-5,
            "{order} {angles:?}: {end} != {expect}"
        );
    }
}

#[test]
fn windows_lines_braces_on_a_line_and_two_roots_are_read() {
    let text = "HIERARCHY\r\nROOT a {\r\n OFFSET 0 0 0\r\n CHANNELS 3 Xposition Yposition \
                Zposition\r\n End Site { OFFSET 0 1 0 }\r\n}\r\nROOT b\r\n{\r\n OFFSET 1 0 \
                0\r\n CHANNELS 0\r\n JOINT c\r\n {\r\n OFFSET 0 0.5 0\r\n CHANNELS 1 \
                yrotation\r\n }\r\n}\r\nMOTION\r\nFrames:2\r\nFrame Time: 0.5\r\n0 0 0 \
                0\r\n1 0 0 90\r\n";
    let (_d, path) = written("two.bvh", text);
    let scene = open(&path, &ReadOptions::default()).unwrap();
    let names: Vec<&str> = scene.nodes.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(names, ["a", "a/End Site", "b", "c"]);
    assert_eq!(scene.skins[0].joints, [0, 2, 3]);
    // The position channels replace a's translation; keys are LINEAR.
    assert!(at(&scene, "a", 0.25).distance(Vec3::new(0.5, 0.0, 0.0)) < 1e-6);
    assert!(at(&scene, "a/End Site", 0.5).distance(Vec3::new(1.0, 1.0, 0.0)) < 1e-6);
    assert!(at(&scene, "c", 0.5).distance(Vec3::new(1.0, 0.5, 0.0)) < 1e-6);
    assert!(
        scene
            .source
            .format
            .starts_with("BVH motion capture, 3 joints, 2 frames at 2 fps")
    );
}

#[test]
fn the_bend_moves_the_end_site_through_a_quarter_circle() {
    let scene = open(&data("bvh/bend.bvh"), &ReadOptions::default()).unwrap();
    assert_eq!(scene.clips.len(), 1);
    assert_eq!(scene.clips[0].name, "bend");
    assert_eq!((scene.clips[0].start, scene.clips[0].end), (0.0, 1.0));
    // The knee bends about Z from 0 to 90° linearly over 1 s (keys every 0.25 s).
    for k in 0..=8 {
        let t = k as f32 / 8.0;
        let a = std::f32::consts::FRAC_PI_2 * t;
        let end = at(&scene, "knee/End Site", t);
        let expect = Vec3::new(1.0 + a.cos(), a.sin(), 0.0);
        assert!(end.distance(expect) < 1e-5, "t {t}: {end} != {expect}");
        assert!(at(&scene, "knee", t).distance(Vec3::X) < 1e-6);
    }
}

/// The union's exact volume (m³) of the bent figure: hip at the origin, the
/// knee at (1, 0, 0), the End Site at (1, 1, 0); capsules of radius r along
/// both bones (L = 1 each), a ball of r at the knee, the torso a ball of R
/// at the hip.
///
/// Around the knee, the ball B and the two capsules' cylinders C1 (x in
/// [0, 1], y² + z² < r²) and C2 (y in [0, 1], (x-1)² + z² < r²): each
/// cylinder holds a half of B, and C1 ∩ C2 is a quarter of the Steinmetz
/// solid of two cylinders of radius r (16 r³ / 3), a quarter of B of it
/// inside B; so
///
/// |B ∪ C1 ∪ C2| = 4/3 π r³ + 2 (π r² L - 2/3 π r³) - (4/3 r³ - 1/3 π r³)
///               = 2 π r² L - (4 - π) r³ / 3.
///
/// The End Site's rounded end adds a half ball, 2/3 π r³. At the hip, the
/// torso T (R > r) holds the first capsule's rounded end and the part of C1
/// with x < √(R² - ρ²) at distance ρ from the axis: ∫₀ʳ √(R² - ρ²) 2πρ dρ =
/// 2/3 π (R³ - (R² - r²)^{3/2}); so T adds 4/3 π R³ less that.
fn bent_volume(r: f64, big_r: f64) -> f64 {
    use std::f64::consts::PI;
    let l = 1.0;
    let knee = 2.0 * PI * r * r * l - (4.0 - PI) * r.powi(3) / 3.0;
    let end = 2.0 / 3.0 * PI * r.powi(3);
    let torso = 4.0 / 3.0 * PI * big_r.powi(3)
        - 2.0 / 3.0 * PI * (big_r.powi(3) - (big_r * big_r - r * r).powf(1.5));
    knee + end + torso
}

#[test]
fn the_bent_skeleton_has_the_capsules_analytic_volume() {
    let scene = open(&data("bvh/bend.bvh"), &ReadOptions::default()).unwrap();
    // limb 0.15 x 1 = 0.15 (within 1.5%..8% of the size 2); the torso 1.5 x 0.15.
    let (r, big_r) = (0.15, 0.225);
    let s = sculpt(
        &scene,
        &Settings {
            technique: temporal(1),
            from: Some(1.0),
            detail: Detail::Resolution(100),
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let shells = assert_sculpture(&s, "bent skeleton");
    assert_eq!(shells.bodies.len(), 1);
    let k = f64::from(s.report.frame.scale);
    let expect = bent_volume(r, big_r) * k.powi(3);
    let m = &s.report.mesh;
    let rel = (m.volume - expect) / expect;
    assert!(rel.abs() < 0.02, "volume {} vs {expect} ({rel})", m.volume);
    // The box: x from -R to 1 + r, y from -R to 1 + r (the End Site's end), z ±R.
    let v = s.report.voxel_mm;
    let ext = |i: usize| f64::from(m.bbox_max[i] - m.bbox_min[i]);
    let side = (1.0 + r + big_r) * k;
    assert!((ext(0) - side).abs() <= 2.0 * v, "x {} vs {side}", ext(0));
    assert!(
        (ext(1) - 2.0 * big_r * k).abs() <= 2.0 * v,
        "depth {}",
        ext(1)
    );
    assert!(
        (ext(2) - side).abs() <= 2.0 * v,
        "height {} vs {side}",
        ext(2)
    );
}

#[test]
fn cesium_man_bvh_follows_the_gltf_joints() {
    // Blender exported the glTF's walk at its 24 fps from frame 1 (t = 1/24 s): BVH frame k is
    // the glTF's time (k + 1) / 24.
    let bvh = open(&data("CesiumMan/CesiumMan.bvh"), &ReadOptions::default()).unwrap();
    let gltf = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let joints: Vec<&str> = bvh.skins[0]
        .joints
        .iter()
        .map(|&j| bvh.nodes[j].name.as_str())
        .collect();
    assert_eq!(joints.len(), 19);
    let mut worst = 0.0f32;
    for k in [0usize, 7, 20, 33, 47] {
        let t = k as f32 / 24.0;
        for name in &joints {
            let d = at(&bvh, name, t).distance(at(&gltf, name, t + 1.0 / 24.0));
            worst = worst.max(d);
        }
    }
    assert!(worst < 2e-3, "a joint is {worst} m from the glTF's");
    assert_eq!(
        bvh.source.format,
        "BVH motion capture, 19 joints, 48 frames at 24 fps"
    );
}

fn techniques() -> Vec<(&'static str, Technique, PartsMode)> {
    vec![
        ("temporal", temporal(8), PartsMode::Nodes),
        (
            "spatial by joints",
            Technique::Spatial(spatial::Settings::default()),
            PartsMode::Joints,
        ),
        (
            "exploded",
            Technique::Exploded(exploded::Settings {
                copies: 2,
                ..Default::default()
            }),
            PartsMode::Nodes,
        ),
        (
            "elastic",
            Technique::Elastic(elastic::Settings::default()),
            PartsMode::Nodes,
        ),
        (
            "sweep",
            Technique::Sweep(sweep::Settings::default()),
            PartsMode::Nodes,
        ),
    ]
}

#[test]
fn cesium_man_bvh_sculpts_with_every_technique() {
    let scene = open(&data("CesiumMan/CesiumMan.bvh"), &ReadOptions::default()).unwrap();
    for (name, technique, parts) in techniques() {
        let what = format!("CesiumMan.bvh {name}");
        let s = sculpt(
            &scene,
            &Settings {
                technique,
                parts,
                detail: Detail::Resolution(80),
                ..Settings::default()
            },
            &futurist::progress::Progress::new(),
        )
        .unwrap_or_else(|e| panic!("{what}: {e}"));
        let shells = assert_sculpture(&s, &what);
        assert_no_dust(&shells, &what);
        if name == "temporal" {
            assert_eq!(shells.bodies.len(), 1, "{what}: {:?}", shells.bodies);
        }
    }
}

#[test]
fn sticks_are_printable_and_thinner() {
    let sticks = ReadOptions {
        body: Body::Sticks,
        ..ReadOptions::default()
    };
    let path = data("CesiumMan/CesiumMan.bvh");
    let thin = open(&path, &sticks).unwrap();
    let full = open(&path, &ReadOptions::default()).unwrap();
    let settings = Settings {
        technique: temporal(3),
        detail: Detail::Resolution(90),
        ..Settings::default()
    };
    let progress = futurist::progress::Progress::new();
    let a = sculpt(&thin, &settings, &progress).unwrap();
    let shells = assert_sculpture(&a, "sticks");
    assert_no_dust(&shells, "sticks");
    let b = sculpt(&full, &settings, &progress).unwrap();
    assert!(
        a.report.mesh.volume < 0.5 * b.report.mesh.volume,
        "sticks {} vs capsules {}",
        a.report.mesh.volume,
        b.report.mesh.volume
    );
}

/// Mutations of the analytic file: (what, text, the line to blame).
fn mutations() -> Vec<(&'static str, String, usize)> {
    let good = std::fs::read_to_string(data("bvh/bend.bvh")).unwrap();
    let lines: Vec<&str> = good.lines().collect();
    let with = |i: usize, new: &str| {
        let mut l = lines.clone();
        l[i] = new;
        l.join("\n") + "\n"
    };
    let cut = |n: usize| lines[..n].join("\n") + "\n";
    let mut deep = String::from("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\n");
    for _ in 0..100_001 {
        deep.push_str("JOINT j\n{\nOFFSET 0 1 0\nCHANNELS 0\n");
    }
    vec![
        ("truncated in the hierarchy", cut(9), 9),
        ("truncated in the frames", cut(21), 21),
        ("a frame cut short", good[..good.len() - 6].to_string(), 23),
        ("too many values", with(19, "0 0 0 0 0 0 0 0 0 0"), 20),
        ("too few values", with(20, "0 0 0 0 0 0 0 0"), 21),
        ("nan", with(21, "0 0 0 0 0 nan 45 0 0"), 22),
        ("inf", with(7, "\t\tOFFSET 1.0 inf 0.0"), 8),
        ("1e400", with(22, "0 0 0 1e400 0 0 67.5 0 0"), 23),
        ("not a number", with(3, "\tOFFSET 0.0 zero 0.0"), 4),
        ("Frame Time 0", with(17, "Frame Time: 0"), 18),
        ("Frame Time negative", with(17, "Frame Time: -0.04"), 18),
        (
            "huge Frames",
            with(16, "Frames: 999999999999999999999999"),
            17,
        ),
        ("Frames past the limit", with(16, "Frames: 2000000000"), 17),
        (
            "CHANNELS 7",
            with(8, "CHANNELS 7 Zrotation Xrotation Yrotation"),
            9,
        ),
        ("huge CHANNELS", with(8, "CHANNELS 4000000000 Zrotation"), 9),
        (
            "a channel twice",
            with(8, "CHANNELS 3 Zrotation Xrotation Zrotation"),
            9,
        ),
        ("more frames than said", with(16, "Frames: 4"), 23),
        ("absurd depth", deep, 400_002),
        ("not BVH", with(0, "HIERARCH"), 1),
    ]
}

#[test]
fn hostile_files_are_refused_with_one_line_naming_the_line() {
    for (what, text, line) in mutations() {
        let (dir, path) = written("bad.bvh", &text);
        let started = std::time::Instant::now();
        let e = open(&path, &ReadOptions::default())
            .map(|_| ())
            .unwrap_err();
        let words = e.to_string();
        assert!(
            started.elapsed().as_secs_f64() < 2.0,
            "{what}: took {:?}",
            started.elapsed()
        );
        assert!(!words.contains('\n'), "{what}: {words}");
        assert!(
            words.contains(&format!("bad.bvh: line {line}: ")),
            "{what}: {words}"
        );
        // Through the binary: exit 1, one line, nothing written.
        if matches!(what, "nan" | "huge Frames" | "truncated in the frames") {
            let out = dir.path().join("out.stl");
            let run = futurist(&[
                "sculpt",
                path.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ]);
            let err = String::from_utf8_lossy(&run.stderr);
            assert_eq!(run.status.code(), Some(1), "{what}: {err}");
            assert_eq!(err.trim_end().lines().count(), 1, "{what}: {err}");
            assert!(!out.exists(), "{what}: wrote output");
        }
    }
}

#[test]
fn every_truncation_of_a_real_file_is_refused_or_read() {
    // Cut anywhere before the last value, the file is refused with one line (a cut inside the
    // last number leaves a shorter number, which no reader can tell).
    let good = std::fs::read(data("CesiumMan/CesiumMan.bvh")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.bvh");
    let whole = good.trim_ascii_end();
    let last = whole.iter().rposition(u8::is_ascii_whitespace).unwrap() + 1;
    let cuts = (0..last).step_by(97).chain([last]);
    for n in cuts {
        std::fs::write(&path, &good[..n]).unwrap();
        match open(&path, &ReadOptions::default()) {
            Ok(_) => panic!("a cut at byte {n} of {last} was read"),
            Err(e) => {
                let words = e.to_string();
                assert!(
                    !words.contains('\n') && words.contains("cut.bvh"),
                    "{n}: {words}"
                );
            }
        }
    }
}

#[test]
fn inspect_names_joints_frames_and_fps() {
    let run = futurist(&["inspect", data("CesiumMan/CesiumMan.bvh").to_str().unwrap()]);
    let out = String::from_utf8_lossy(&run.stdout);
    assert_eq!(run.status.code(), Some(0), "{out}");
    assert!(
        out.contains("BVH motion capture, 19 joints, 48 frames at 24 fps"),
        "{out}"
    );
    assert!(out.contains("CesiumMan"), "{out}");
    // Read by content: a BVH named .glb is still BVH.
    let text = std::fs::read_to_string(data("bvh/bend.bvh")).unwrap();
    let (_d, path) = written("bend.glb", &text);
    let scene = open(&path, &ReadOptions::default()).unwrap();
    assert!(
        scene
            .source
            .format
            .starts_with("BVH motion capture, 2 joints, 5 frames at 4 fps")
    );
}
