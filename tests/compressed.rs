//! Compressed and quantized glTF: what `gltf-transform draco`, `meshopt`,
//! `quantize` and `optimize` write reads as the original does. The files in
//! tests/data are the bundled models put through @gltf-transform/cli by
//! tests/data/make/compressed.sh (see their folders' SOURCE.md).
//!
//! CesiumMan sculpts the same read four ways (volumes within 1%, symmetric
//! Hausdorff distance within 2 voxels, same body count); a morph model and a
//! second skinned model pose to the same points within their quantisation;
//! broken streams are refused with one line.

mod common;

use common::*;
use futurist::progress::Progress;
use futurist::scene::{Scene, load_path, load_slice};
use futurist::sculpt::{Detail, Sculpture, Settings, Technique, sculpt};
use futurist::technique::temporal;
use glam::Vec3;
use serde_json::{Value, json};

/// The JSON and BIN chunk of a GLB file in tests/data.
fn glb(path: &str) -> (Value, Vec<u8>) {
    split_glb(&std::fs::read(data(path)).unwrap())
}

/// Default settings, copies every 0.25 s from 0.5 s to 1.5 s: on CesiumMan's
/// keys (every 1/24 s from 1/24 s).
fn walk() -> Settings {
    Settings {
        technique: Technique::Temporal(temporal::Settings {
            steps: temporal::Steps::Every(0.25),
            ..Default::default()
        }),
        from: Some(0.5),
        to: Some(1.5),
        ..Settings::default()
    }
}

/// [`walk`] of the file at `path`, checked printable.
fn sculpted(path: &str) -> Sculpture {
    let scene = load_path(&data(path)).unwrap();
    let s = sculpt(&scene, &walk(), &Progress::new()).unwrap();
    assert_sculpture(&s, path);
    s
}

#[test]
fn cesium_man_sculpts_the_same_compressed_three_ways() {
    let plain = sculpted("CesiumMan/CesiumMan.glb");
    for (file, extension) in [
        ("CesiumMan-draco.glb", "KHR_draco_mesh_compression"),
        ("CesiumMan-meshopt.glb", "EXT_meshopt_compression"),
        ("CesiumMan-quantized.glb", "KHR_mesh_quantization"),
    ] {
        let path = format!("CesiumMan/{file}");
        let (json, _) = glb(&path);
        assert!(
            json["extensionsRequired"]
                .as_array()
                .unwrap()
                .contains(&json!(extension)),
            "{file} requires {extension}"
        );
        let scene = load_path(&data(&path)).unwrap();
        assert!(
            scene.source.format.contains(extension),
            "{file}: {}",
            scene.source.format
        );
        let s = sculpted(&path);
        assert_same_shape(&plain, &s, plain.report.voxel_mm, file);
    }
}

/// `gltf-transform optimize` welds, simplifies (fewer triangles), resamples
/// the animation and compresses with meshopt: it reads, and sculpts as the
/// original does at 80 voxels (at the default voxel the simplification
/// itself, up to 0.9 mm, shows).
#[test]
fn optimized_cesium_man_reads() {
    let path = "CesiumMan/CesiumMan-optimized.glb";
    let scene = load_path(&data(path)).unwrap();
    assert!(
        scene.source.format.contains("EXT_meshopt_compression"),
        "{}",
        scene.source.format
    );
    let original = load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let tris = |s: &Scene| s.meshes[0].triangles.len();
    assert!(tris(&scene) < tris(&original), "simplified");
    let coarse = |p: &str| {
        let settings = Settings {
            detail: Detail::Resolution(80),
            ..walk()
        };
        sculpt(&load_path(&data(p)).unwrap(), &settings, &Progress::new()).unwrap()
    };
    let (a, b) = (coarse("CesiumMan/CesiumMan.glb"), coarse(path));
    assert_same_shape(&a, &b, a.report.voxel_mm, path);
}

/// Every part's posed points of `scene` at `time` of clip `clip`, together.
fn posed(scene: &Scene, clip: usize, time: f32) -> Vec<Vec3> {
    let pose = scene.pose(Some(clip), time);
    (0..scene.parts.len())
        .flat_map(|p| scene.posed_points(p, &pose))
        .collect()
}

/// Morph targets (AnimatedMorphCube) and a second skin (Fox, three clips)
/// inside Draco and meshopt primitives pose to the original's points within
/// 1/1000 of the model's size: a few steps of the 14-bit positions (meshopt's
/// skin weights are 8-bit, its morph deltas 16-bit). A morph delta or a
/// joint on the wrong vertex moves points by a tenth of the model or more.
#[test]
fn morphs_and_skins_pose_as_the_original() {
    let tolerance = 1e-3;
    for model in ["AnimatedMorphCube", "Fox"] {
        let original = load_path(&data(&format!("{model}/{model}.glb"))).unwrap();
        for kind in ["draco", "meshopt"] {
            let what = format!("{model}-{kind}");
            let scene = load_path(&data(&format!("{model}/{what}.glb"))).unwrap();
            assert_eq!(scene.clips.len(), original.clips.len(), "{what}: clips");
            assert_eq!(scene.parts.len(), original.parts.len(), "{what}: parts");
            let targets = |s: &Scene| s.meshes.iter().map(|m| m.targets.len()).sum::<usize>();
            assert_eq!(targets(&scene), targets(&original), "{what}: targets");
            let skinned = |s: &Scene| s.meshes.iter().any(|m| !m.influences.is_empty());
            assert_eq!(skinned(&scene), skinned(&original), "{what}: skinned");
            for (c, clip) in original.clips.iter().enumerate() {
                for k in 0..5 {
                    let t = clip.start + (clip.end - clip.start) * k as f32 / 4.0;
                    let a = posed(&original, c, t);
                    let b = posed(&scene, c, t);
                    let (lo, hi) = a.iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), p| {
                        (lo.min(*p), hi.max(*p))
                    });
                    let d = point_set_hausdorff(&a, &b);
                    let size = (hi - lo).max_element();
                    assert!(
                        d <= tolerance * size,
                        "{what}: clip {c} at {t} s, points {d} apart in a model {size} across"
                    );
                }
            }
        }
    }
}

#[test]
fn quantized_models_sculpt_as_their_float_originals() {
    for (original, quantized) in [
        ("Fox/Fox.glb", "Fox/Fox-quantized.glb"),
        (
            "BoxAnimated/BoxAnimated.glb",
            "BoxAnimated/BoxAnimated-quantized.glb",
        ),
    ] {
        // The file really is quantized: the extension is required and every
        // POSITION is a normalised 16-bit integer.
        let (json, _) = glb(quantized);
        assert_eq!(json["extensionsRequired"][0], "KHR_mesh_quantization");
        for m in json["meshes"].as_array().unwrap() {
            for p in m["primitives"].as_array().unwrap() {
                let acc =
                    &json["accessors"][p["attributes"]["POSITION"].as_u64().unwrap() as usize];
                assert_eq!(acc["componentType"], 5122, "{quantized}: SHORT");
                assert_eq!(acc["normalized"], true, "{quantized}");
            }
        }
        let settings = Settings {
            technique: Technique::Temporal(temporal::Settings {
                steps: temporal::Steps::Count(3),
                ..Default::default()
            }),
            detail: Detail::Resolution(80),
            ..Settings::default()
        };
        let run = |path: &str| {
            let scene = load_path(&data(path)).unwrap();
            let s = sculpt(&scene, &settings, &futurist::progress::Progress::new()).unwrap();
            assert_sculpture(&s, path);
            s
        };
        let (a, b) = (run(original), run(quantized));
        assert_same_shape(&a, &b, a.report.voxel_mm, quantized);
    }
}

/// The refusal of `bytes`: one line, naming what it must.
fn refused(bytes: &[u8], needles: &[&str]) {
    let err = match load_slice(bytes, None) {
        Ok(_) => panic!("read; expected a refusal naming {needles:?}"),
        Err(e) => e.to_string(),
    };
    assert_eq!(err.lines().count(), 1, "{err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in: {err}");
    }
}

/// The first bufferView carrying meshopt's extension with `mode`, and its
/// extension object's byte range in the BIN chunk.
fn meshopt_view(json: &Value, mode: &str) -> (usize, usize, usize) {
    let views = json["bufferViews"].as_array().unwrap();
    let (i, e) = views
        .iter()
        .enumerate()
        .find_map(|(i, v)| {
            let e = &v["extensions"]["EXT_meshopt_compression"];
            (e["mode"] == mode).then_some((i, e))
        })
        .unwrap();
    let at = e["byteOffset"].as_u64().unwrap() as usize;
    (i, at, e["byteLength"].as_u64().unwrap() as usize)
}

#[test]
fn broken_meshopt_streams_are_refused() {
    let (json, bin) = glb("CesiumMan/CesiumMan-meshopt.glb");
    let (v, at, len) = meshopt_view(&json, "ATTRIBUTES");
    let name = format!("bufferView {v} (EXT_meshopt_compression)");
    // The header byte names a codec version there is none of.
    let mut b = bin.clone();
    b[at] ^= 0x50;
    refused(&pack_glb(&json, &b), &[&name, "does not decode"]);
    // Cut short.
    let mut j = json.clone();
    j["bufferViews"][v]["extensions"]["EXT_meshopt_compression"]["byteLength"] = json!(len / 2);
    refused(&pack_glb(&j, &bin), &[&name, "does not decode"]);
    // A count whose decoded size is past the input limit: refused before
    // anything is allocated.
    let mut j = json.clone();
    j["bufferViews"][v]["extensions"]["EXT_meshopt_compression"]["count"] = json!(1u64 << 40);
    refused(&pack_glb(&j, &bin), &[&name, "FUTURIST_MAX_INPUT_MB"]);
    // A stride no decoder takes.
    let mut j = json.clone();
    j["bufferViews"][v]["extensions"]["EXT_meshopt_compression"]["byteStride"] = json!(6);
    j["bufferViews"][v]["byteStride"] = json!(6);
    refused(&pack_glb(&j, &bin), &[&name, "byteStride 6"]);
    // A plain view in the fallback buffer, which holds no bytes.
    let mut j = json.clone();
    j["bufferViews"][v]["extensions"] = json!({});
    refused(&pack_glb(&j, &bin), &[&format!("bufferView {v}")]);
    // Flipped bytes inside index data: refused or read, never a panic; read,
    // every index is in range (the accessor reader checks them).
    let (_, at, len) = meshopt_view(&json, "TRIANGLES");
    for k in 0..8 {
        let mut b = bin.clone();
        let i = at + 1 + (k * 977) % (len - 1);
        b[i] ^= 0xA5;
        let _ = load_slice(&pack_glb(&json, &b), None);
    }
}

/// The Draco stream's bufferView of CesiumMan's one primitive.
fn draco_view(json: &Value) -> usize {
    json["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["bufferView"]
        .as_u64()
        .unwrap() as usize
}

#[test]
fn broken_draco_streams_are_refused() {
    let (json, bin) = glb("CesiumMan/CesiumMan-draco.glb");
    let v = draco_view(&json);
    let name = "mesh 0 primitive 0 (KHR_draco_mesh_compression)";
    let len = json["bufferViews"][v]["byteLength"].as_u64().unwrap() as usize;
    let at = json["bufferViews"][v]["byteOffset"].as_u64().unwrap() as usize;
    // Truncated, at several lengths.
    for keep in [0, 3, len / 4, len / 2, len - 7] {
        let mut j = json.clone();
        j["bufferViews"][v]["byteLength"] = json!(keep);
        refused(&pack_glb(&j, &bin), &[name, &format!("bufferView {v}")]);
    }
    // Not Draco at all.
    let mut b = bin.clone();
    b[at..at + 5].copy_from_slice(b"DRACX");
    refused(&pack_glb(&json, &b), &[name, "does not decode"]);
    // Accessors that count other than the stream holds.
    let position = json["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize;
    let mut j = json.clone();
    for a in json["meshes"][0]["primitives"][0]["attributes"]
        .as_object()
        .unwrap()
        .values()
    {
        j["accessors"][a.as_u64().unwrap() as usize]["count"] = json!(100);
    }
    refused(&pack_glb(&j, &bin), &[name, "points"]);
    // A huge count: refused from the accessors, before Draco runs.
    let mut j = json.clone();
    j["accessors"][position]["count"] = json!(1u64 << 40);
    refused(&pack_glb(&j, &bin), &[name]);
    let mut j = json.clone();
    for a in json["meshes"][0]["primitives"][0]["attributes"]
        .as_object()
        .unwrap()
        .values()
    {
        j["accessors"][a.as_u64().unwrap() as usize]["count"] = json!(1u64 << 40);
    }
    refused(&pack_glb(&j, &bin), &[name, "FUTURIST_MAX_INPUT_MB"]);
    // An attribute id the stream does not have.
    let mut j = json.clone();
    j["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["attributes"]["POSITION"] =
        json!(77);
    refused(&pack_glb(&j, &bin), &[name, "unique id 77"]);
    // Flipped bytes: refused or read, never a crash.
    for k in 0..16 {
        let mut b = bin.clone();
        b[at + 8 + (k * 1201) % (len - 8)] ^= 0x5A;
        if let Err(e) = load_slice(&pack_glb(&json, &b), None) {
            assert_eq!(e.to_string().lines().count(), 1, "{e}");
        }
    }
}
