//! FBX input (ufbx): Blender's FBX exports of the bundled glTF models read
//! and sculpt as the glTF originals do; units and axes are converted; takes
//! are clips picked with `--clip`; broken files are refused with one line
//! and no output. The FBX files were made by tests/data/make/fbx.py (see
//! their folders' SOURCE.md).

mod common;

use common::*;
use futurist::scene::{ReadOptions, Scene};
use futurist::sculpt::{Detail, Settings, Technique, sculpt};
use futurist::technique::temporal;
use glam::Vec3;

fn open(rel: &str) -> Scene {
    futurist::scene::open(&data(rel), &ReadOptions::default()).unwrap()
}

/// Every part's posed points at `time` of clip 0, in one list.
fn posed(scene: &Scene, time: f32) -> Vec<Vec3> {
    let pose = scene.pose(Some(0), time);
    (0..scene.parts.len())
        .flat_map(|p| scene.posed_points(p, &pose))
        .collect()
}

/// The skin and the blend shapes pose as the glTF's: CesiumMan's skinned
/// walk and AnimatedMorphCube's morph weights, at keys both files have
/// (frame k of 24 fps), within a tenth of a millimetre.
#[test]
fn skins_and_blend_shapes_pose_as_the_gltf() {
    for (gltf, fbx, frames) in [
        ("CesiumMan/CesiumMan.glb", "CesiumMan/CesiumMan.fbx", 1..=48),
        (
            "AnimatedMorphCube/AnimatedMorphCube.glb",
            "AnimatedMorphCube/AnimatedMorphCube.fbx",
            0..=100,
        ),
    ] {
        let (a, b) = (open(gltf), open(fbx));
        assert_eq!(b.parts.len(), a.parts.len(), "{fbx}: parts");
        for (pa, pb) in a.parts.iter().zip(&b.parts) {
            let (ma, mb) = (&a.meshes[pa.mesh], &b.meshes[pb.mesh]);
            assert_eq!(
                mb.positions.len(),
                ma.positions.len(),
                "{fbx}: welded vertices"
            );
            assert_eq!(mb.triangles.len(), ma.triangles.len(), "{fbx}: triangles");
            assert_eq!(mb.targets.len(), ma.targets.len(), "{fbx}: morph targets");
            assert_eq!(pb.skin.is_some(), pa.skin.is_some(), "{fbx}: skinned");
        }
        let mut worst = 0.0f32;
        for k in frames.step_by(6) {
            let t = k as f32 / 24.0;
            worst = worst.max(point_set_hausdorff(&posed(&a, t), &posed(&b, t)));
        }
        assert!(
            worst < 1e-4,
            "{fbx}: posed points {worst} m from the glTF's"
        );
    }
}

/// Temporal copies at 0.5, 0.75, …, 1.5 s (frames 12 to 36, keys of both),
/// default settings otherwise.
fn walk(scene: &Scene) -> futurist::sculpt::Sculpture {
    let settings = Settings {
        technique: Technique::Temporal(temporal::Settings {
            steps: temporal::Steps::Count(5),
            ..Default::default()
        }),
        from: Some(0.5),
        to: Some(1.5),
        ..Settings::default()
    };
    sculpt(scene, &settings, &futurist::progress::Progress::new()).unwrap()
}

/// CesiumMan's walk as Blender's FBX (centimetres, Z up) sculpts as the
/// glTF: volumes within 1%, Hausdorff distance within 2 voxels, same bodies.
#[test]
fn cesium_man_fbx_sculpts_as_the_gltf() {
    let a = walk(&open("CesiumMan/CesiumMan.glb"));
    let b = walk(&open("CesiumMan/CesiumMan.fbx"));
    assert_sculpture(&b, "CesiumMan.fbx");
    assert_same_shape(&a, &b, a.report.voxel_mm, "CesiumMan.fbx against the glTF");
}

/// Every technique on Blender's FBX of CesiumMan writes a printable
/// sculpture without dust.
#[test]
fn every_technique_prints_from_fbx() {
    let scene = open("CesiumMan/CesiumMan.fbx");
    let runs = every_technique(
        4,
        &Settings {
            detail: Detail::Resolution(70),
            ..Settings::default()
        },
    );
    for (name, settings) in runs {
        let s = sculpt(&scene, &settings, &futurist::progress::Progress::new())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let shells = assert_sculpture(&s, name);
        assert_no_dust(&shells, name);
    }
}

/// `inspect` names the format, the take, and the unit and axis conversion.
#[test]
fn inspect_shows_takes_units_and_axes() {
    let out = futurist(&["inspect", data("CesiumMan/CesiumMan.fbx").to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "FBX 7.4 binary",
        "centimetres to metres (x 0.01)",
        "Z up to Y up",
        "takes sampled at 24 fps",
        "Walk",
        "skinned",
    ] {
        assert!(text.contains(want), "no '{want}' in:\n{text}");
    }
    let out = futurist(&[
        "inspect",
        "--json",
        data("AsciiBox/AsciiBox.fbx").to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let text = json.to_string();
    for want in ["FBX 7.3 ASCII", "\"Go\"", "\"Back\"", "Z up to Y up"] {
        assert!(text.contains(want), "no {want} in {text}");
    }
}

/// The hand-written ASCII box: 2 cm, moving 10 cm along FBX's X (the
/// scene's X after Z up to Y up) in take "Go" and back in take "Back",
/// picked by name or index.
#[test]
fn ascii_takes_are_clips_picked_by_name_or_index() {
    let scene = open("AsciiBox/AsciiBox.fbx");
    assert_eq!(scene.find_clip("Back").unwrap(), 1);
    assert_eq!(scene.find_clip("0").unwrap(), 0);
    let centre = |clip: usize, t: f32| {
        let pts = {
            let pose = scene.pose(Some(clip), t);
            scene.posed_points(0, &pose)
        };
        pts.iter().copied().sum::<Vec3>() / pts.len() as f32
    };
    for (clip, start, end) in [(0, 0.0, 0.1), (1, 0.1, 0.0)] {
        let (a, m, b) = (centre(clip, 0.0), centre(clip, 0.5), centre(clip, 1.0));
        assert!(
            a.abs_diff_eq(Vec3::new(start, 0.0, 0.0), 1e-6),
            "{clip}: {a}"
        );
        assert!(b.abs_diff_eq(Vec3::new(end, 0.0, 0.0), 1e-6), "{clip}: {b}");
        assert!((m.x - 0.05).abs() < 0.01, "{clip}: halfway {m}");
    }
    let dir = tempfile::tempdir().unwrap();
    for (key, want) in [("Back", "Back"), ("0", "Go")] {
        let report = dir.path().join("r.json");
        let out = futurist(&[
            "sculpt",
            data("AsciiBox/AsciiBox.fbx").to_str().unwrap(),
            "--clip",
            key,
            "--count",
            "3",
            "--resolution",
            "60",
            "-o",
            dir.path().join("box.stl").to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        assert_eq!(json["report"]["clip"][1], want, "--clip {key}");
    }
}

/// A cheap deterministic byte stream.
fn noise(n: usize, mut seed: u64) -> Vec<u8> {
    (0..n)
        .map(|_| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as u8
        })
        .collect()
}

/// Broken copies of the binary and the ASCII file.
fn mutations() -> Vec<(String, Vec<u8>)> {
    let bin = std::fs::read(data("CesiumMan/CesiumMan.fbx")).unwrap();
    let text = std::fs::read(data("AsciiBox/AsciiBox.fbx")).unwrap();
    let mut out = Vec::new();
    for cut in [
        0,
        27,
        100,
        bin.len() / 3,
        bin.len() / 2,
        bin.len() * 9 / 10,
        bin.len() - 1,
    ] {
        out.push((format!("binary cut at {cut}"), bin[..cut].to_vec()));
    }
    // Cut, with the footer put back: ufbx itself must find the hole.
    let footer = &bin[bin.len() - 176..];
    for cut in [
        100,
        5000,
        bin.len() / 3,
        bin.len() / 2,
        bin.len() * 9 / 10,
        bin.len() - 300,
    ] {
        let bytes = [&bin[..cut], footer].concat();
        out.push((format!("binary cut at {cut}, footer kept"), bytes));
    }
    for cut in [text.len() / 4, text.len() / 2, text.len() - 3] {
        out.push((format!("ASCII cut at {cut}"), text[..cut].to_vec()));
    }
    // The vertex array's element count (after "Vertices" and its type 'd').
    let at = bin.windows(10).position(|w| w == b"\x08Verticesd").unwrap() + 10;
    let mut huge = bin.clone();
    huge[at..at + 4].copy_from_slice(&0x7fff_ffffu32.to_le_bytes());
    out.push(("binary vertex count 2^31".into(), huge));
    let mut garbage = bin.clone();
    let mid = bin.len() / 2;
    garbage[mid..mid + 4096].copy_from_slice(&noise(4096, 7));
    out.push(("binary with 4 KB of noise".into(), garbage));
    let mut header = b"Kaydara FBX Binary  \0\x1a\0".to_vec();
    header.extend(noise(2000, 3));
    out.push(("binary magic then noise".into(), header));
    let s = String::from_utf8(text.clone()).unwrap();
    let count = s.replacen("Vertices: *24", "Vertices: *99999999999", 1);
    out.push(("ASCII vertex count 10^11".into(), count.into_bytes()));
    let deep = format!(
        "; FBX 7.3.0 project file\n{}{}",
        "A: {\n".repeat(200_000),
        "}\n".repeat(200_000)
    );
    out.push(("ASCII nested 200 000 deep".into(), deep.into_bytes()));
    let cycle = s
        .replacen(
            "\tModel: 2000,",
            "\tModel: 2001, \"Model::Other\", \"Null\" {\n\t}\n\tModel: 2000,",
            1,
        )
        .replacen(
            "C: \"OO\",2000,0",
            "C: \"OO\",2000,2001\n\tC: \"OO\",2001,2000",
            1,
        );
    out.push(("ASCII nodes parented in a cycle".into(), cycle.into_bytes()));
    let forever = s.replacen(
        "\"LocalStop\", \"KTime\", \"Time\", \"\",46186158000",
        "\"LocalStop\", \"KTime\", \"Time\", \"\",46186158000000000",
        1,
    );
    out.push((
        "ASCII take a million seconds long".into(),
        forever.into_bytes(),
    ));
    let open = format!("{}Extra: {{\n", String::from_utf8(text.clone()).unwrap());
    out.push(("ASCII with a record left open".into(), open.into_bytes()));
    out
}

/// Truncated, patched and noisy files are refused with one line, a
/// non-zero exit and no output file.
#[test]
fn broken_fbx_is_refused_with_one_line_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    for (what, bytes) in mutations() {
        let input = dir.path().join("broken.fbx");
        std::fs::write(&input, &bytes).unwrap();
        let output = dir.path().join("out.stl");
        let started = std::time::Instant::now();
        let out = futurist(&[
            "sculpt",
            input.to_str().unwrap(),
            "--count",
            "2",
            "--resolution",
            "60",
            "-o",
            output.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{what}: accepted");
        assert_eq!(err.trim().lines().count(), 1, "{what}: {err}");
        assert!(
            err.contains("FBX") || err.contains("FUTURIST_MAX"),
            "{what}: {err}"
        );
        assert!(!output.exists(), "{what}: wrote an output");
        assert!(started.elapsed().as_secs() < 10, "{what}: too slow");
    }
}

/// Blender's takes of two objects (a take per object): each take moves one
/// node, and poses as the glTF's clip restricted to that node's channels, at
/// the glTF's keys.
#[test]
fn takes_of_several_objects_are_clips() {
    let fbx = open("BoxAnimated/BoxAnimated-takes.fbx");
    let gltf = open("BoxAnimated/BoxAnimated.glb");
    assert_eq!(fbx.parts.len(), 2);
    assert_eq!(fbx.clips.len(), 2);
    let mut moved = std::collections::BTreeSet::new();
    for (i, clip) in fbx.clips.iter().enumerate() {
        // Blender names the glTF's unnamed node k `Node_k`, or by its mesh.
        let gltf_node = |name: &str| match name.strip_prefix("Node_") {
            Some(k) => k.parse::<usize>().unwrap(),
            None => gltf.parts.iter().find(|p| p.name == name).unwrap().node,
        };
        let nodes: std::collections::BTreeSet<usize> = clip
            .channels
            .iter()
            .map(|c| gltf_node(&fbx.nodes[c.node].name))
            .collect();
        assert_eq!(nodes.len(), 1, "{}: {nodes:?}", clip.name);
        moved.extend(nodes.iter().copied());
        let mut only = gltf.clone();
        only.clips[0].channels.retain(|c| nodes.contains(&c.node));
        assert!(
            !only.clips[0].channels.is_empty(),
            "{}: {nodes:?}",
            clip.name
        );
        // Blender writes a node a take leaves alone at where it stood when
        // exported, so the parts are compared about where they start.
        let from_start = |scene: &Scene, clip: usize, part: usize, t: f32| {
            let at = |t: f32| scene.posed_points(part, &scene.pose(Some(clip), t));
            let start = at(0.0);
            let c = start.iter().copied().sum::<Vec3>() / start.len() as f32;
            at(t).into_iter().map(|p| p - c).collect::<Vec<Vec3>>()
        };
        // At the glTF's keys (Blender interpolates between them its own way)
        // but the last: the glTF's ends at 3.70833 s, frame 88.9999, and
        // Blender bakes the whole frames before it.
        let keys: Vec<f32> = only.clips[0]
            .channels
            .iter()
            .flat_map(|c| c.times.clone())
            .filter(|&t| t < clip.end - 1e-3)
            .collect();
        assert!(keys.len() >= 2, "{}: keys {keys:?}", clip.name);
        for t in keys {
            for p in 0..fbx.parts.len() {
                let q = gltf
                    .parts
                    .iter()
                    .position(|x| x.name == fbx.parts[p].name)
                    .unwrap();
                let d =
                    point_set_hausdorff(&from_start(&fbx, i, p, t), &from_start(&only, 0, q, t));
                assert!(d < 1e-4, "{} part {p} at {t} s: {d} m", clip.name);
            }
        }
    }
    assert_eq!(
        moved.len(),
        2,
        "the two takes move two different nodes: {moved:?}"
    );
}
