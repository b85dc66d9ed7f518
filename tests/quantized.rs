//! `KHR_mesh_quantization`: glTF whose positions are normalised integers
//! (what `gltf-transform quantize` and most web pipelines write) sculpts as
//! the float original does. The quantized files in tests/data were made
//! from the bundled models by `gltf-transform quantize` (see their folders'
//! SOURCE.md).

mod common;

use common::*;
use futurist::sculpt::{Detail, Settings, Technique, sculpt};
use futurist::technique::temporal;

/// The JSON of a GLB file.
fn json_of(path: &str) -> serde_json::Value {
    split_glb(&std::fs::read(data(path)).unwrap()).0
}

/// Three copies at 80 voxels: the printed mesh's volume, bounding box and
/// bodies.
fn sculpted(path: &str) -> (f64, [f32; 3], [f32; 3], usize) {
    let scene = futurist::scene::load_path(&data(path)).unwrap();
    let settings = Settings {
        technique: Technique::Temporal(temporal::Settings {
            steps: temporal::Steps::Count(3),
            ..Default::default()
        }),
        detail: Detail::Resolution(80),
        ..Settings::default()
    };
    let s = sculpt(&scene, &settings, &futurist::progress::Progress::new()).unwrap();
    assert_sculpture(&s, path);
    let m = &s.report.mesh;
    (m.volume, m.bbox_min, m.bbox_max, m.bodies)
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
        let json = json_of(quantized);
        assert_eq!(json["extensionsRequired"][0], "KHR_mesh_quantization");
        for m in json["meshes"].as_array().unwrap() {
            for p in m["primitives"].as_array().unwrap() {
                let acc =
                    &json["accessors"][p["attributes"]["POSITION"].as_u64().unwrap() as usize];
                assert_eq!(acc["componentType"], 5122, "{quantized}: SHORT");
                assert_eq!(acc["normalized"], true, "{quantized}");
            }
        }
        let (v0, lo0, hi0, b0) = sculpted(original);
        let (v1, lo1, hi1, b1) = sculpted(quantized);
        assert!(
            (v1 / v0 - 1.0).abs() < 0.003,
            "{quantized}: volume {v1} vs {v0}"
        );
        assert_eq!(b0, b1, "{quantized}: bodies");
        // 16-bit positions are within 1/65535 of the model's extent: the
        // boxes agree to a fraction of the 1.25 mm voxel.
        for k in 0..3 {
            assert!(
                (lo1[k] - lo0[k]).abs() < 0.2 && (hi1[k] - hi0[k]).abs() < 0.2,
                "{quantized}: box {lo1:?}..{hi1:?} vs {lo0:?}..{hi0:?}"
            );
        }
    }
}

/// Geometry compression futurist does not decode (meshopt, Draco) is still
/// refused by name, quantized or not.
#[test]
fn compressed_geometry_is_still_refused_by_name() {
    let mut json = json_of("BoxAnimated/BoxAnimated-quantized.glb");
    json["extensionsRequired"] = serde_json::json!(["EXT_meshopt_compression"]);
    let bytes = std::fs::read(data("BoxAnimated/BoxAnimated-quantized.glb")).unwrap();
    let glb = pack_glb(&json, &split_glb(&bytes).1);
    let err = futurist::scene::load_slice(&glb, None)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("requires extension EXT_meshopt_compression"),
        "{err}"
    );
}
