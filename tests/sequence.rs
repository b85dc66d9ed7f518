//! Mesh sequences (a file per frame, `walk_####.obj` or a folder): read as
//! a scene whose runs of corresponding frames interpolate linearly and
//! whose changes of topology take the nearer frame; CesiumMan's walk
//! written as OBJ frames sculpts as the glTF does; every technique prints;
//! bad sequences are refused in one line with no output.

mod common;

use std::path::Path;
use std::process::Command;

use common::*;
use futurist::mesh::TriMesh;
use futurist::mesh::formats::MeshFormat;
use futurist::progress::Progress;
use futurist::scene::{ReadOptions, Scene, open};
use futurist::sculpt::{Detail, Sculpture, Settings, Technique, sculpt};
use futurist::technique::{elastic, exploded, spatial, sweep, temporal};

/// An axis-aligned box of half edge `h` about `c`, wound outward; with
/// `fan`, its top face is four triangles about a centre vertex (nine
/// vertices instead of eight, the same solid).
fn cube(c: [f32; 3], h: f32, fan: bool) -> TriMesh {
    let mut positions: Vec<[f32; 3]> = (0..8)
        .map(|i| {
            let s = |bit: u32| if i & bit != 0 { h } else { -h };
            [c[0] + s(1), c[1] + s(2), c[2] + s(4)]
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let mut triangles = Vec::new();
    for (k, q) in quads.iter().enumerate() {
        if fan && k == 1 {
            positions.push([c[0], c[1], c[2] + h]);
            for i in 0..4 {
                triangles.push([q[i], q[(i + 1) % 4], 8]);
            }
        } else {
            triangles.push([q[0], q[1], q[2]]);
            triangles.push([q[0], q[2], q[3]]);
        }
    }
    TriMesh {
        positions,
        triangles,
    }
}

/// Writes `frames` as `dir/stem_NNNN.ext` in `format`.
fn write_frames(dir: &Path, stem: &str, format: MeshFormat, ext: &str, frames: &[(u64, TriMesh)]) {
    std::fs::create_dir_all(dir).unwrap();
    for (n, m) in frames {
        std::fs::write(dir.join(format!("{stem}_{n:04}.{ext}")), format.bytes(m)).unwrap();
    }
}

fn read_at(path: &Path, fps: f32) -> Scene {
    let options = ReadOptions {
        frame_rate: fps,
        ..ReadOptions::default()
    };
    open(path, &options).unwrap()
}

/// Part `part`'s surface vertices at `t`.
fn posed(scene: &Scene, part: usize, t: f32) -> Vec<[f32; 3]> {
    let n = scene.meshes[scene.parts[part].mesh].positions.len();
    let clip = (!scene.clips.is_empty()).then_some(0);
    scene.posed_points(part, &scene.pose(clip, t))[..n]
        .iter()
        .map(|p| p.to_array())
        .collect()
}

fn settings(technique: Technique, resolution: u32) -> Settings {
    Settings {
        technique,
        detail: Detail::Resolution(resolution),
        ..Settings::default()
    }
}

fn temporal_between(from: f32, to: f32, count: usize, resolution: u32) -> Settings {
    Settings {
        from: Some(from),
        to: Some(to),
        ..settings(
            Technique::Temporal(temporal::Settings {
                steps: temporal::Steps::Count(count),
                ..Default::default()
            }),
            resolution,
        )
    }
}

fn sculpted(scene: &Scene, s: &Settings, what: &str) -> Sculpture {
    let out = sculpt(scene, s, &Progress::new()).unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_sculpture(&out, what);
    out
}

#[test]
fn cesium_man_as_an_obj_sequence_sculpts_as_the_gltf() {
    let gltf = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    assert_eq!(gltf.parts.len(), 1);
    let mesh = &gltf.meshes[gltf.parts[0].mesh];
    // Its keys are at 1/24 s steps from 1/24 to 2 s: frames 1..=48 at 24 fps.
    let frames: Vec<(u64, TriMesh)> = (1..=48u64)
        .map(|k| {
            let pts = posed(&gltf, 0, k as f32 / 24.0);
            (
                k,
                TriMesh {
                    positions: pts,
                    triangles: mesh.triangles.clone(),
                },
            )
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), "walk", MeshFormat::Obj, "obj", &frames);
    let seq = read_at(&dir.path().join("walk_####.obj"), 24.0);
    assert_eq!(seq.parts.len(), 1, "one run: every frame corresponds");
    assert_eq!(seq.meshes[0].targets.len(), 47);
    assert_eq!((seq.clips[0].start, seq.clips[0].end), (1.0 / 24.0, 2.0));
    // Copies on the frames 12, 18, ..., 36 (0.25 s apart), at the default voxel.
    let s = Settings {
        detail: Settings::default().detail,
        ..temporal_between(0.5, 1.5, 5, 80)
    };
    let a = sculpted(&gltf, &s, "CesiumMan glTF");
    let b = sculpted(&seq, &s, "CesiumMan OBJ sequence");
    assert_same_shape(
        &a,
        &b,
        a.report.voxel_mm,
        "CesiumMan: glTF and OBJ sequence",
    );
}

#[test]
fn a_copy_between_corresponding_frames_is_their_linear_blend() {
    // Frame k (10 fps): a box at x = 0.3 k² m, half edge 0.1 + 0.02 k.
    let frames: Vec<(u64, TriMesh)> = (0..=4u64)
        .map(|k| {
            let kf = k as f32;
            (k, cube([0.3 * kf * kf, 0.0, 0.0], 0.1 + 0.02 * kf, false))
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    write_frames(
        &dir.path().join("obj"),
        "box",
        MeshFormat::Obj,
        "obj",
        &frames,
    );
    write_frames(
        &dir.path().join("stl"),
        "box",
        MeshFormat::Stl,
        "stl",
        &frames,
    );
    let obj = read_at(&dir.path().join("obj/box_####.obj"), 10.0);
    // STL has no shared vertices: welded, it is the same scene (a folder this time).
    let stl = read_at(&dir.path().join("stl"), 10.0);
    assert_eq!((obj.parts.len(), stl.parts.len()), (1, 1));
    let (f1, f2) = (&frames[1].1.positions, &frames[2].1.positions);
    for t in [0.1f32, 0.15, 0.2, 0.125] {
        let u = (t - 0.1) / 0.1;
        let want: Vec<[f32; 3]> = f1
            .iter()
            .zip(f2)
            .map(|(x, y)| [0, 1, 2].map(|i| x[i] + (y[i] - x[i]) * u))
            .collect();
        // The STL's vertices are welded in the order its triangles meet them.
        let sorted = |mut v: Vec<[f32; 3]>| {
            v.sort_by(|a, b| a.partial_cmp(b).unwrap());
            v
        };
        let (a, b) = (posed(&obj, 0, t), sorted(posed(&stl, 0, t)));
        assert_eq!(a.len(), 8);
        for (p, q) in a
            .iter()
            .zip(&want)
            .chain(b.iter().zip(&sorted(want.clone())))
        {
            for i in 0..3 {
                assert!((p[i] - q[i]).abs() < 1e-5, "t {t}: {p:?} not {q:?}");
            }
        }
    }
    // Sculpted: frame 0 and the halfway copy at 0.15 s (x 0.75, half edge
    // 0.13; the true motion would put it at x 0.675).
    let s = Settings {
        print: futurist::print::PrintSettings {
            min_wall: 0.0,
            bed: None,
            probe_voxel: None,
        },
        thicken: false,
        ..temporal_between(0.0, 0.15, 2, 100)
    };
    let out = sculpted(&obj, &s, "moving box");
    let m = &out.report.mesh;
    let scale: f64 = 100.0 / (0.75 + 0.13 + 0.1);
    let volume = (0.2f64.powi(3) + 0.26f64.powi(3)) * scale.powi(3);
    assert!(
        (m.volume / volume - 1.0).abs() < 0.02,
        "volume {} not {volume}",
        m.volume
    );
    let long = (0..3)
        .map(|i| m.bbox_max[i] - m.bbox_min[i])
        .fold(0.0, f32::max);
    assert!(
        (long - 100.0).abs() < 2.0 * out.report.voxel_mm as f32,
        "{long}"
    );
}

/// Frames 0..=3 at 10 fps of a box moving along x; frames 2 and 3 have a
/// fanned top face (nine vertices), so the topology changes between 1 and 2.
fn changing_boxes(dir: &Path) -> Vec<(u64, TriMesh)> {
    let frames: Vec<(u64, TriMesh)> = (0..=3u64)
        .map(|k| {
            (
                k,
                cube([0.4 * k as f32, 0.0, 0.0], 0.1 + 0.05 * k as f32, k >= 2),
            )
        })
        .collect();
    write_frames(dir, "box", MeshFormat::Obj, "obj", &frames);
    frames
}

#[test]
fn a_changing_topology_takes_the_nearer_frame_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let frames = changing_boxes(dir.path());
    let scene = read_at(&dir.path().join("box_####.obj"), 10.0);
    assert_eq!(scene.parts.len(), 2, "runs 0-1 and 2-3");
    assert!(
        scene.warnings[0].contains("1->2 (8 -> 9 vertices)"),
        "{:?}",
        scene.warnings
    );
    // 0.14 s is nearer frame 1, 0.16 s nearer frame 2: each exists alone then.
    for (t, part, frame) in [(0.14f32, 0usize, 1usize), (0.16, 1, 2), (0.15, 1, 2)] {
        assert!(
            scene.present(part, t) && !scene.present(1 - part, t),
            "t {t}"
        );
        assert_eq!(posed(&scene, part, t), frames[frame].1.positions, "t {t}");
    }
    // Sculpted at 0 and 0.16 s: frame 0's box and frame 2's, and the report says so.
    let s = temporal_between(0.0, 0.16, 2, 100);
    let out = sculpted(&scene, &s, "changing boxes");
    assert!(
        out.report
            .warnings
            .iter()
            .any(|w| w.contains("took the nearer frame: 0.160 s took frame 2")),
        "{:?}",
        out.report.warnings
    );
    assert_eq!(out.report.stamps.len(), 2, "one part exists at each time");
    let scale: f64 = 100.0 / (0.8 + 0.2 + 0.1);
    let volume = (0.2f64.powi(3) + 0.4f64.powi(3)) * scale.powi(3);
    let v = out.report.mesh.volume;
    assert!((v / volume - 1.0).abs() < 0.02, "volume {v} not {volume}");
    // The spatial snapshot by the centre follows the frame's centre across
    // the change: along x from 0 to 0.4 m, a jump to 0.8 m, on to 1.2 m.
    let by = |spacing_by| {
        let t = spatial::Settings {
            spacing_by,
            ..Default::default()
        };
        settings(Technique::Spatial(t), 60)
    };
    // By the fastest point (the default) it follows both runs too.
    let out = sculpted(&scene, &by(spatial::SpacingBy::Fastest), "changing boxes");
    let parts: Vec<usize> = out.report.stamps.iter().map(|s| s.part).collect();
    assert!(parts.contains(&0) && parts.contains(&1), "{parts:?}");
    let out = sculpted(
        &scene,
        &by(spatial::SpacingBy::Centre),
        "changing boxes, spatial",
    );
    let path = &out.report.paths[0];
    let length = 1.2 * 100.0 / (1.2 + 0.25 + 0.1);
    assert!(
        (path.length_mm / length - 1.0).abs() < 0.01,
        "{path:?}, not {length} mm"
    );
    let parts: Vec<usize> = out.report.stamps.iter().map(|s| s.part).collect();
    assert!(parts.contains(&0) && parts.contains(&1), "{parts:?}");
    // `inspect` lists the runs.
    let shown = futurist(&["inspect", "--json", dir.path().to_str().unwrap()]);
    assert!(shown.status.success());
    let json: serde_json::Value = serde_json::from_slice(&shown.stdout).unwrap();
    let runs = json["sequence"]["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    assert_eq!(
        (runs[0]["vertices"].as_u64(), runs[1]["vertices"].as_u64()),
        (Some(8), Some(9))
    );
}

#[test]
fn every_technique_writes_printable_output() {
    let wave = read_at(&data("SequenceWave/wave_####.obj"), 24.0);
    let remesh = read_at(&data("SequenceRemesh"), 24.0);
    assert_eq!(wave.parts.len(), 1);
    assert!(remesh.parts.len() > 5, "a run per change of topology");
    let pieces = exploded::Settings {
        piece_size: 24,
        copies: 2,
        ..exploded::Settings::DEFAULT
    };
    let techniques = [
        Technique::Temporal(temporal::Settings::default()),
        Technique::Spatial(spatial::Settings::default()),
        Technique::Exploded(pieces),
        Technique::Sweep(sweep::Settings::default()),
    ];
    for (name, scene) in [("wave", &wave), ("remesh", &remesh)] {
        for t in techniques {
            let what = format!("{name} {}", t.name());
            let mut s = settings(t, 50);
            if matches!(t, Technique::Exploded(_)) {
                // Many small blocks: the wall probe is tested elsewhere.
                s = Settings {
                    technique: t,
                    detail: s.detail,
                    ..geometry_only()
                };
            }
            let out = sculpted(scene, &s, &what);
            assert!(out.report.mesh.volume > 0.0, "{what}");
        }
    }
    let elastic = Technique::Elastic(elastic::Settings {
        at: Some(0.75),
        stretch: 0.3,
        ..elastic::Settings::DEFAULT
    });
    let out = sculpted(&wave, &settings(elastic, 50), "wave elastic");
    assert!(out.report.elastic.as_ref().unwrap().max_lag_mm > 1.0);
    let Err(refused) = sculpt(&remesh, &settings(elastic, 60), &Progress::new()) else {
        panic!("elastic across a change of topology was not refused");
    };
    let why = refused.to_string();
    assert!(
        why.contains("are not the same points") && why.contains("vertices"),
        "{why}"
    );
}

/// Runs `futurist sculpt input -o out.stl` with `env`; asserts a one-line
/// refusal containing `says` and no output file.
fn refused(input: &Path, env: &[(&str, &str)], says: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.stl");
    let run = Command::new(env!("CARGO_BIN_EXE_futurist"))
        .args([
            "sculpt",
            input.to_str().unwrap(),
            "--resolution",
            "40",
            "-o",
        ])
        .arg(&out)
        .envs(env.iter().copied())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{}: {err}", input.display());
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains(says), "{err} does not say {says}");
    assert!(!out.exists(), "no output on refusal");
}

#[test]
fn bad_sequences_refuse_in_one_line_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let box_at = |k: u64| (k, cube([k as f32, 0.0, 0.0], 0.2, false));
    let good = dir.path().join("good");
    write_frames(
        &good,
        "walk",
        MeshFormat::Obj,
        "obj",
        &(1..=5).map(box_at).collect::<Vec<_>>(),
    );
    refused(&good.join("none_####.obj"), &[], "no file matches");
    refused(
        &good.join("walk_####.fbx"),
        &[],
        "must end in .obj, .ply or .stl",
    );
    refused(
        &good.join("walk_####.obj"),
        &[("FUTURIST_MAX_KEYFRAMES", "3")],
        "5 frames in mesh sequence",
    );
    refused(
        &good.join("walk_####.obj"),
        &[("FUTURIST_MAX_TRIANGLES", "30")],
        "FUTURIST_MAX_TRIANGLES",
    );
    let gap = dir.path().join("gap");
    write_frames(
        &gap,
        "walk",
        MeshFormat::Obj,
        "obj",
        &[box_at(1), box_at(2), box_at(4)],
    );
    refused(&gap.join("walk_####.obj"), &[], "frame 3 is missing");
    let corrupt = dir.path().join("corrupt");
    write_frames(
        &corrupt,
        "walk",
        MeshFormat::Obj,
        "obj",
        &(1..=3).map(box_at).collect::<Vec<_>>(),
    );
    std::fs::write(corrupt.join("walk_0002.obj"), "v 1 2\nf 1 2 3\n").unwrap();
    refused(&corrupt, &[], "walk_0002.obj");
    let two = dir.path().join("two");
    write_frames(
        &two,
        "walk",
        MeshFormat::Obj,
        "obj",
        &[box_at(1), box_at(2)],
    );
    write_frames(&two, "run", MeshFormat::Obj, "obj", &[box_at(1), box_at(2)]);
    refused(&two, &[], "more than one sequence");
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    refused(&empty, &[], "no numbered .obj, .ply or .stl files");
}
