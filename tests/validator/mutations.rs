//! The validator corpus: a fixed list of mutations of small bundled glTF
//! files, each under a stable id `seed/name`. Every mutation is a function of
//! its seed's bytes alone, so the same id always gives the same bytes; the
//! committed verdicts (tests/data/validator/verdicts.tsv) carry each file's
//! SHA-256 to notice when one changes.
//!
//! Seeds: `box` (BoxAnimated, two meshes, translation and rotation clips),
//! `skin` (SimpleSkin, data: URIs), `rig` (RiggedSimple, a skinned GLB with
//! matrices), `morph` (AnimatedMorphCube, morph targets and a weights clip),
//! `interp` (InterpolationTest: STEP, LINEAR and CUBICSPLINE, a texture) and
//! `quant` (BoxAnimated quantized with KHR_mesh_quantization).

use serde_json::{Value, json};

/// One mutated file.
pub struct Mutant {
    pub id: String,
    pub bytes: Vec<u8>,
    /// `glb` or `gltf`.
    pub ext: &'static str,
}

/// A parsed seed: its JSON and (GLB) BIN chunk.
#[derive(Clone)]
pub struct Doc {
    pub json: Value,
    pub bin: Vec<u8>,
    glb: bool,
}

const SEEDS: [(&str, &str); 6] = [
    ("box", "BoxAnimated/BoxAnimated.glb"),
    ("skin", "SimpleSkin/SimpleSkin.gltf"),
    ("rig", "RiggedSimple/RiggedSimple.glb"),
    ("morph", "AnimatedMorphCube/AnimatedMorphCube.glb"),
    ("interp", "InterpolationTest/InterpolationTest.glb"),
    ("quant", "BoxAnimated/BoxAnimated-quantized.glb"),
];

fn read_seed(rel: &str) -> Vec<u8> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn parse(bytes: &[u8]) -> Doc {
    if bytes.starts_with(b"glTF") {
        let jl = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        let json = serde_json::from_slice(&bytes[20..20 + jl]).unwrap();
        let bin = bytes.get(20 + jl + 8..).unwrap_or_default().to_vec();
        Doc {
            json,
            bin,
            glb: true,
        }
    } else {
        Doc {
            json: serde_json::from_slice(bytes).unwrap(),
            bin: Vec::new(),
            glb: false,
        }
    }
}

impl Doc {
    fn encode(&self) -> Vec<u8> {
        if self.glb {
            futurist::mesh::formats::glb_container(&self.json, &self.bin)
        } else {
            serde_json::to_vec(&self.json).unwrap()
        }
    }

    fn u(&self, ptr: &str) -> Option<usize> {
        self.json.pointer(ptr)?.as_u64().map(|v| v as usize)
    }

    /// Where component `c` of element `e` of accessor `a` sits in the BIN
    /// chunk, its component type and its element's component count.
    fn at(&self, a: usize, e: usize, c: usize) -> Option<(usize, u64)> {
        if !self.glb {
            return None;
        }
        let acc = &self.json["accessors"][a];
        let view = acc["bufferView"].as_u64()? as usize;
        let ct = acc["componentType"].as_u64()?;
        let csize = match ct {
            5120 | 5121 => 1,
            5122 | 5123 => 2,
            _ => 4,
        };
        let n = comps(acc["type"].as_str()?);
        let v = &self.json["bufferViews"][view];
        let stride = v["byteStride"].as_u64().map_or(csize * n, |s| s as usize);
        let base = v["byteOffset"].as_u64().unwrap_or(0) + acc["byteOffset"].as_u64().unwrap_or(0);
        let at = base as usize + e * stride + c * csize;
        (at + csize <= self.bin.len()).then_some((at, ct))
    }

    /// Reads component `c` of element `e` of accessor `a` (raw, not normalised).
    pub fn get(&self, a: usize, e: usize, c: usize) -> Option<f64> {
        let (at, ct) = self.at(a, e, c)?;
        let b = &self.bin[at..];
        Some(match ct {
            5120 => f64::from(b[0] as i8),
            5121 => f64::from(b[0]),
            5122 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            5123 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            5125 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            _ => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        })
    }

    /// Writes component `c` of element `e` of accessor `a`.
    pub fn put(&mut self, a: usize, e: usize, c: usize, v: f64) -> Option<()> {
        let (at, ct) = self.at(a, e, c)?;
        let bytes: Vec<u8> = match ct {
            5120 => vec![v as i8 as u8],
            5121 => vec![v as u8],
            5122 => (v as i16).to_le_bytes().to_vec(),
            5123 => (v as u16).to_le_bytes().to_vec(),
            5125 => (v as u32).to_le_bytes().to_vec(),
            _ => (v as f32).to_le_bytes().to_vec(),
        };
        self.bin[at..at + bytes.len()].copy_from_slice(&bytes);
        Some(())
    }

    /// Appends a bufferView of `bytes` to the BIN chunk; its index.
    fn add_view(&mut self, bytes: &[u8]) -> Option<usize> {
        if !self.glb {
            return None;
        }
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.json["buffers"][0]["byteLength"] = json!(self.bin.len());
        let views = self.json["bufferViews"].as_array_mut()?;
        views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
        Some(views.len() - 1)
    }

    fn push(&mut self, array: &str, v: Value) -> usize {
        let a = self.json[array].as_array_mut().expect("an array");
        a.push(v);
        a.len() - 1
    }

    /// Accessor of attribute `name` of mesh 0's first primitive.
    fn attr(&self, name: &str) -> Option<usize> {
        self.u(&format!("/meshes/0/primitives/0/attributes/{name}"))
    }

    /// (animation, channel, sampler) of the first channel animating `path`.
    fn channel(&self, path: &str) -> Option<(usize, usize, usize)> {
        for (a, anim) in self.json["animations"].as_array()?.iter().enumerate() {
            for (c, ch) in anim["channels"].as_array()?.iter().enumerate() {
                if ch["target"]["path"] == path {
                    return Some((a, c, ch["sampler"].as_u64()? as usize));
                }
            }
        }
        None
    }

    /// Accessor of animation `a` sampler `s`'s `input` or `output`.
    fn sampler_acc(&self, (a, _, s): (usize, usize, usize), which: &str) -> Option<usize> {
        self.u(&format!("/animations/{a}/samplers/{s}/{which}"))
    }
}

fn comps(t: &str) -> usize {
    match t {
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" | "MAT2" => 4,
        "MAT3" => 9,
        "MAT4" => 16,
        _ => 1,
    }
}

/// Sets the value at a JSON pointer whose parent exists (adding an object key).
fn set(v: &mut Value, ptr: &str, new: Value) -> Option<()> {
    let (parent, key) = ptr.rsplit_once('/')?;
    match v.pointer_mut(parent)? {
        Value::Object(o) => {
            o.insert(key.to_string(), new);
        }
        Value::Array(a) => *a.get_mut(key.parse::<usize>().ok()?)? = new,
        _ => return None,
    }
    Some(())
}

/// Removes the value at a JSON pointer, which must exist.
fn del(v: &mut Value, ptr: &str) -> Option<()> {
    let (parent, key) = ptr.rsplit_once('/')?;
    match v.pointer_mut(parent)? {
        Value::Object(o) => o.remove(key).map(|_| ()),
        Value::Array(a) => {
            let i = key.parse::<usize>().ok()?;
            (i < a.len()).then(|| {
                a.remove(i);
            })
        }
        _ => None,
    }
}

/// Replaces an existing value.
fn swap(v: &mut Value, ptr: &str, new: Value) -> Option<()> {
    v.pointer(ptr)?;
    set(v, ptr, new)
}

type Edit = fn(&mut Doc) -> Option<()>;

/// One rule: its name, the seeds it applies to and its edit.
fn r(
    name: &'static str,
    seeds: &'static [&'static str],
    edit: Edit,
) -> (&'static str, &'static [&'static str], Edit) {
    (name, seeds, edit)
}

/// Appends a sparse substitution to accessor `a`: `indices` (u16) and
/// values copied from its own elements `from`.
fn sparse(d: &mut Doc, a: usize, indices: &[u16], from: &[usize], count: usize) -> Option<()> {
    let n = comps(d.json["accessors"][a]["type"].as_str()?);
    let mut vals = Vec::new();
    for &e in from {
        for c in 0..n {
            vals.extend((d.get(a, e, c)? as f32).to_le_bytes());
        }
    }
    if d.json["accessors"][a]["componentType"] != 5126 {
        return None;
    }
    let ib: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    let iv = d.add_view(&ib)?;
    let vv = d.add_view(&vals)?;
    d.json["accessors"][a]["sparse"] = json!({
        "count": count,
        "indices": {"bufferView": iv, "componentType": 5123},
        "values": {"bufferView": vv},
    });
    Some(())
}

/// The JSON and data edits: name, seeds ("*" for all), edit.
#[allow(clippy::type_complexity)]
fn edits() -> Vec<(&'static str, &'static [&'static str], Edit)> {
    const ALL: &[&str] = &["*"];
    const SOME: &[&str] = &["box", "skin", "rig"];
    const GLB2: &[&str] = &["box", "rig"];
    let mut e: Vec<(&'static str, &'static [&'static str], Edit)> = vec![
        r("identity", ALL, |_| Some(())),
        // asset
        r("asset-version-3", ALL, |d| {
            swap(&mut d.json, "/asset/version", json!("3.0"))
        }),
        r("asset-version-2.1", SOME, |d| {
            swap(&mut d.json, "/asset/version", json!("2.1"))
        }),
        r("asset-version-number", SOME, |d| {
            swap(&mut d.json, "/asset/version", json!(2))
        }),
        r("asset-version-word", &["box"], |d| {
            swap(&mut d.json, "/asset/version", json!("two"))
        }),
        r("asset-missing", SOME, |d| del(&mut d.json, "/asset")),
        r("asset-version-missing", &["box"], |d| {
            del(&mut d.json, "/asset/version")
        }),
        r("asset-min-version-above", SOME, |d| {
            set(&mut d.json, "/asset/minVersion", json!("2.1"))
        }),
        r("asset-generator-number", &["box"], |d| {
            swap(&mut d.json, "/asset/generator", json!(7))
        }),
        // extensions
        r("ext-used-unknown", SOME, |d| {
            set(
                &mut d.json,
                "/extensionsUsed",
                json!(["EXT_futurist_unknown"]),
            )
        }),
        r("ext-used-bad-name", &["box"], |d| {
            set(&mut d.json, "/extensionsUsed", json!(["futurist"]))
        }),
        r("ext-used-duplicate", SOME, |d| {
            set(
                &mut d.json,
                "/extensionsUsed",
                json!(["EXT_futurist_a", "EXT_futurist_a"]),
            )
        }),
        r("ext-required-not-used", SOME, |d| {
            set(
                &mut d.json,
                "/extensionsRequired",
                json!(["EXT_futurist_unknown"]),
            )
        }),
        r("ext-required-unknown", &["box"], |d| {
            set(
                &mut d.json,
                "/extensionsUsed",
                json!(["EXT_futurist_unknown"]),
            )?;
            set(
                &mut d.json,
                "/extensionsRequired",
                json!(["EXT_futurist_unknown"]),
            )
        }),
        r("ext-required-string", &["box"], |d| {
            set(&mut d.json, "/extensionsRequired", json!("KHR_x"))
        }),
        r("ext-undeclared-node", SOME, |d| {
            set(
                &mut d.json,
                "/nodes/0/extensions",
                json!({"EXT_futurist_x": {}}),
            )
        }),
        r("ext-declared-node", SOME, |d| {
            set(&mut d.json, "/extensionsUsed", json!(["EXT_futurist_x"]))?;
            set(
                &mut d.json,
                "/nodes/0/extensions",
                json!({"EXT_futurist_x": {"a": 1}}),
            )
        }),
        r("ext-not-object", &["box"], |d| {
            set(&mut d.json, "/nodes/0/extensions", json!(5))
        }),
        r("ext-texture-transform", &["interp"], |d| {
            set(
                &mut d.json,
                "/extensionsUsed",
                json!(["KHR_texture_transform"]),
            )?;
            set(
                &mut d.json,
                "/materials/1/pbrMetallicRoughness/baseColorTexture/extensions",
                json!({"KHR_texture_transform": {"scale": [2, 2]}}),
            )
        }),
        r("quant-required-removed", &["quant"], |d| {
            del(&mut d.json, "/extensionsRequired")?;
            del(&mut d.json, "/extensionsUsed")
        }),
        r("extras-number", SOME, |d| {
            set(&mut d.json, "/nodes/0/extras", json!(5))
        }),
        r("extras-object", &["box"], |d| {
            set(&mut d.json, "/extras", json!({"a": [1, 2]}))
        }),
        // scenes and nodes
        r("scene-oob", SOME, |d| set(&mut d.json, "/scene", json!(5))),
        r("scene-negative", &["box"], |d| {
            set(&mut d.json, "/scene", json!(-1))
        }),
        r("scene-node-oob", SOME, |d| {
            swap(&mut d.json, "/scenes/0/nodes/0", json!(99))
        }),
        r("scene-nodes-duplicate", SOME, |d| {
            let first = d.json["scenes"][0]["nodes"][0].clone();
            d.json["scenes"][0]["nodes"].as_array_mut()?.push(first);
            Some(())
        }),
        r("scene-nodes-empty", &["box"], |d| {
            swap(&mut d.json, "/scenes/0/nodes", json!([]))
        }),
        r("scene-non-root", SOME, |d| {
            let child = d.u("/nodes/1/children/0").or(d.u("/nodes/0/children/0"))?;
            d.json["scenes"][0]["nodes"]
                .as_array_mut()?
                .push(json!(child));
            Some(())
        }),
        r("scene-missing-scene", &["box", "morph"], |d| {
            del(&mut d.json, "/scene")?;
            del(&mut d.json, "/scenes")
        }),
        r("node-cycle", SOME, |d| {
            let last = d.json["nodes"].as_array()?.len() - 1;
            let root = d.u("/scenes/0/nodes/0")?;
            set(
                &mut d.json,
                &format!("/nodes/{last}/children"),
                json!([root]),
            )
        }),
        r("node-self-child", ALL, |d| {
            set(&mut d.json, "/nodes/0/children", json!([0]))
        }),
        r("node-two-parents", SOME, |d| {
            let c = d.u("/nodes/1/children/0").or(d.u("/nodes/0/children/0"))?;
            let n = d.push("nodes", json!({"children": [c]}));
            d.json["scenes"][0]["nodes"].as_array_mut()?.push(json!(n));
            Some(())
        }),
        r("node-children-duplicate", SOME, |d| {
            let (p, c) = [0, 1]
                .into_iter()
                .find_map(|p| Some((p, d.u(&format!("/nodes/{p}/children/0"))?)))?;
            set(&mut d.json, &format!("/nodes/{p}/children"), json!([c, c]))
        }),
        r("node-children-oob", SOME, |d| {
            set(&mut d.json, "/nodes/0/children", json!([1000]))
        }),
        r("node-children-float", &["box"], |d| {
            set(&mut d.json, "/nodes/0/children", json!([1.5]))
        }),
        r("node-children-empty", &["box"], |d| {
            set(&mut d.json, "/nodes/0/children", json!([]))
        }),
        r("node-matrix-and-trs", SOME, |d| {
            let i = d.json["nodes"].as_array()?.len() - 1;
            set(
                &mut d.json,
                &format!("/nodes/{i}/matrix"),
                json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]),
            )?;
            set(
                &mut d.json,
                &format!("/nodes/{i}/translation"),
                json!([1, 0, 0]),
            )
        }),
        r("node-matrix-shear", ALL, |d| {
            set(
                &mut d.json,
                "/nodes/0/matrix",
                json!([1, 0, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]),
            )?;
            for k in ["translation", "rotation", "scale"] {
                d.json["nodes"][0].as_object_mut()?.remove(k);
            }
            Some(())
        }),
        r("node-matrix-projective", SOME, |d| {
            set(
                &mut d.json,
                "/nodes/0/matrix",
                json!([1, 0, 0, 0.5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]),
            )?;
            for k in ["translation", "rotation", "scale"] {
                d.json["nodes"][0].as_object_mut()?.remove(k);
            }
            Some(())
        }),
        r("node-matrix-15", SOME, |d| {
            set(
                &mut d.json,
                "/nodes/0/matrix",
                json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0]),
            )
        }),
        r("node-matrix-identity", &["box"], |d| {
            d.json["nodes"][1].as_object_mut()?.remove("rotation");
            set(
                &mut d.json,
                "/nodes/1/matrix",
                json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]),
            )
        }),
        r("node-rotation-non-unit", ALL, |d| {
            set(&mut d.json, "/nodes/0/rotation", json!([0, 0, 0, 2]))
        }),
        r("node-rotation-slightly-off", SOME, |d| {
            set(&mut d.json, "/nodes/0/rotation", json!([0, 0, 0, 0.999]))
        }),
        r("node-rotation-zero", &["box"], |d| {
            set(&mut d.json, "/nodes/0/rotation", json!([0, 0, 0, 0]))
        }),
        r("node-rotation-3", SOME, |d| {
            set(&mut d.json, "/nodes/0/rotation", json!([0, 0, 1]))
        }),
        r("node-scale-string", SOME, |d| {
            set(&mut d.json, "/nodes/0/scale", json!("big"))
        }),
        r("node-scale-zero", &["box"], |d| {
            set(&mut d.json, "/nodes/0/scale", json!([0, 0, 0]))
        }),
        r("node-translation-huge", &["box"], |d| {
            set(&mut d.json, "/nodes/0/translation", json!([1e30, 0, 0]))
        }),
        r("node-mesh-oob", SOME, |d| {
            set(&mut d.json, "/nodes/0/mesh", json!(40))
        }),
        r("node-skin-oob", SOME, |d| {
            set(&mut d.json, "/nodes/0/skin", json!(40))
        }),
        r("node-camera-oob", &["box"], |d| {
            set(&mut d.json, "/nodes/0/camera", json!(0))
        }),
        r("node-skin-without-mesh", &["skin", "rig"], |d| {
            let n = d.push("nodes", json!({"skin": 0}));
            d.json["scenes"][0]["nodes"].as_array_mut()?.push(json!(n));
            Some(())
        }),
        r("node-skin-non-skinned-mesh", &["skin", "rig"], |d| {
            let attrs = d
                .json
                .pointer_mut("/meshes/0/primitives/0/attributes")?
                .as_object_mut()?;
            attrs.remove("JOINTS_0")?;
            attrs.remove("WEIGHTS_0").map(|_| ())
        }),
        r("node-skinned-mesh-without-skin", &["skin", "rig"], |d| {
            let i = d.json["nodes"]
                .as_array()?
                .iter()
                .position(|n| n.get("skin").is_some())?;
            del(&mut d.json, &format!("/nodes/{i}/skin"))
        }),
        r("node-weights-no-morph", &["box"], |d| {
            set(&mut d.json, "/nodes/2/weights", json!([0.5]))
        }),
        r("node-weights-count", &["morph"], |d| {
            set(&mut d.json, "/nodes/0/weights", json!([0.5]))
        }),
        r("node-weights-ok", &["morph"], |d| {
            set(&mut d.json, "/nodes/0/weights", json!([0.5, 0.25]))
        }),
        r("node-empty-added", SOME, |d| {
            let n = d.push("nodes", json!({}));
            d.json["scenes"][0]["nodes"].as_array_mut()?.push(json!(n));
            Some(())
        }),
        r("node-unused-added", SOME, |d| {
            d.push("nodes", json!({"name": "unused"}));
            Some(())
        }),
        r("node-instanced-twice", &["box", "morph"], |d| {
            let m = d.u("/nodes/0/mesh").or(d.u("/nodes/2/mesh"))?;
            let n = d.push("nodes", json!({"mesh": m, "translation": [3, 0, 0]}));
            d.json["scenes"][0]["nodes"].as_array_mut()?.push(json!(n));
            Some(())
        }),
        r("nodes-object", &["box"], |d| {
            swap(&mut d.json, "/nodes", json!({}))
        }),
        // meshes and primitives
        r("prim-no-position", ALL, |d| {
            del(&mut d.json, "/meshes/0/primitives/0/attributes/POSITION")
        }),
        r("prim-mode-7", SOME, |d| {
            set(&mut d.json, "/meshes/0/primitives/0/mode", json!(7))
        }),
        r("prim-mode-points", SOME, |d| {
            set(&mut d.json, "/meshes/0/primitives/0/mode", json!(0))
        }),
        r("prim-mode-lines", &["box"], |d| {
            set(&mut d.json, "/meshes/0/primitives/0/mode", json!(1))
        }),
        r("prim-mode-strip", &["box"], |d| {
            set(&mut d.json, "/meshes/0/primitives/0/mode", json!(5))
        }),
        r("prim-mode-string", &["box"], |d| {
            set(
                &mut d.json,
                "/meshes/0/primitives/0/mode",
                json!("TRIANGLES"),
            )
        }),
        r("prim-indices-oob", SOME, |d| {
            set(&mut d.json, "/meshes/0/primitives/0/indices", json!(99))
        }),
        r("prim-indices-float", SOME, |d| {
            let p = d.attr("POSITION")?;
            set(&mut d.json, "/meshes/0/primitives/0/indices", json!(p))
        }),
        r("prim-indices-removed", &["box", "rig"], |d| {
            del(&mut d.json, "/meshes/0/primitives/0/indices")
        }),
        r(
            "prim-index-value-oob",
            &["box", "rig", "morph", "interp"],
            |d| {
                let i = d.u("/meshes/0/primitives/0/indices")?;
                d.put(i, 1, 0, 200.0)
            },
        ),
        r("prim-index-restart", &["box", "rig", "morph"], |d| {
            let i = d.u("/meshes/0/primitives/0/indices")?;
            d.put(i, 2, 0, 65535.0)
        }),
        r("prim-attr-lowercase", SOME, |d| {
            let p = d.attr("POSITION")?;
            set(
                &mut d.json,
                "/meshes/0/primitives/0/attributes/position",
                json!(p),
            )
        }),
        r("prim-attr-custom", SOME, |d| {
            let p = d.attr("POSITION")?;
            set(
                &mut d.json,
                "/meshes/0/primitives/0/attributes/_TEMPERATURE",
                json!(p),
            )
        }),
        r("prim-attr-oob", SOME, |d| {
            set(
                &mut d.json,
                "/meshes/0/primitives/0/attributes/POSITION",
                json!(500),
            )
        }),
        r("prim-attr-string", &["box"], |d| {
            set(
                &mut d.json,
                "/meshes/0/primitives/0/attributes/POSITION",
                json!("2"),
            )
        }),
        r("prim-attributes-empty", &["box"], |d| {
            swap(&mut d.json, "/meshes/0/primitives/0/attributes", json!({}))
        }),
        r("prim-normal-count-short", &["box", "rig", "interp"], |d| {
            let n = d.attr("NORMAL")?;
            let c = d.u(&format!("/accessors/{n}/count"))?;
            swap(&mut d.json, &format!("/accessors/{n}/count"), json!(c - 1))
        }),
        r(
            "prim-position-count-short",
            &["box", "rig", "interp"],
            |d| {
                let n = d.attr("POSITION")?;
                let c = d.u(&format!("/accessors/{n}/count"))?;
                swap(&mut d.json, &format!("/accessors/{n}/count"), json!(c - 1))
            },
        ),
        r("prim-position-is-normal", &["box", "rig"], |d| {
            let n = d.attr("NORMAL")?;
            set(
                &mut d.json,
                "/meshes/0/primitives/0/attributes/POSITION",
                json!(n),
            )
        }),
        r("prim-position-vec4", &["rig"], |d| {
            let w = d.attr("WEIGHTS_0")?;
            set(
                &mut d.json,
                "/meshes/0/primitives/0/attributes/POSITION",
                json!(w),
            )
        }),
        r("prim-position-u16", &["box", "rig"], |d| {
            // POSITION read as unsigned shorts: the quantization extension is not used.
            let p = d.attr("POSITION")?;
            let a = &mut d.json["accessors"][p];
            a["componentType"] = json!(5123);
            a["count"] = json!(a["count"].as_u64()? * 2);
            a.as_object_mut()?.remove("min");
            a.as_object_mut()?.remove("max");
            Some(())
        }),
        r("prim-position-no-bounds", ALL, |d| {
            let p = d.attr("POSITION")?;
            del(&mut d.json, &format!("/accessors/{p}/min"))?;
            del(&mut d.json, &format!("/accessors/{p}/max"))
        }),
        r("prim-position-min-wrong", ALL, |d| {
            let p = d.attr("POSITION")?;
            swap(&mut d.json, &format!("/accessors/{p}/min/0"), json!(-100.0))
        }),
        r("prim-position-max-wrong", ALL, |d| {
            let p = d.attr("POSITION")?;
            swap(&mut d.json, &format!("/accessors/{p}/max/1"), json!(0.0))
        }),
        r("prim-position-max-short", SOME, |d| {
            let p = d.attr("POSITION")?;
            swap(&mut d.json, &format!("/accessors/{p}/max"), json!([1, 1]))
        }),
        r("prim-position-min-only", SOME, |d| {
            let p = d.attr("POSITION")?;
            del(&mut d.json, &format!("/accessors/{p}/max"))
        }),
        r(
            "prim-position-value-out-of-bounds",
            &["box", "rig", "morph"],
            |d| {
                let p = d.attr("POSITION")?;
                d.put(p, 0, 0, 50.0)
            },
        ),
        r(
            "prim-position-nan",
            &["box", "rig", "morph", "interp"],
            |d| {
                let p = d.attr("POSITION")?;
                d.put(p, 3, 1, f64::NAN)
            },
        ),
        r("prim-normal-nan", &["box", "rig", "interp"], |d| {
            let p = d.attr("NORMAL")?;
            d.put(p, 3, 1, f64::NAN)
        }),
        r("prim-normal-not-unit", &["box", "rig", "interp"], |d| {
            let p = d.attr("NORMAL")?;
            d.put(p, 0, 0, 3.0)
        }),
        r("prim-normal-u8", &["box"], |d| {
            let p = d.attr("NORMAL")?;
            swap(
                &mut d.json,
                &format!("/accessors/{p}/componentType"),
                json!(5121),
            )
        }),
        r("prim-tangent-vec3", &["morph"], |d| {
            let n = d.attr("NORMAL")?;
            set(
                &mut d.json,
                "/meshes/0/primitives/0/attributes/TANGENT",
                json!(n),
            )
        }),
        r("prim-tangent-bad-sign", &["morph"], |d| {
            let t = d.attr("TANGENT")?;
            d.put(t, 0, 3, 0.5)
        }),
        r("prim-texcoord-vec3", &["interp"], |d| {
            let n = d
                .json
                .pointer("/meshes/1/primitives/0/attributes/NORMAL")?
                .clone();
            set(
                &mut d.json,
                "/meshes/1/primitives/0/attributes/TEXCOORD_0",
                n,
            )
        }),
        r("prim-texcoord-missing", &["interp"], |d| {
            del(&mut d.json, "/meshes/1/primitives/0/attributes/TEXCOORD_0")
        }),
        r("prim-texcoord-set-1", &["interp"], |d| {
            set(
                &mut d.json,
                "/materials/1/pbrMetallicRoughness/baseColorTexture/texCoord",
                json!(1),
            )
        }),
        r("prim-joints-float", &["skin", "rig"], |d| {
            let w = d.attr("WEIGHTS_0")?;
            set(
                &mut d.json,
                "/meshes/0/primitives/0/attributes/JOINTS_0",
                json!(w),
            )
        }),
        r("prim-joints-vec3", &["rig"], |d| {
            let n = d.attr("NORMAL")?;
            set(
                &mut d.json,
                "/meshes/0/primitives/0/attributes/JOINTS_0",
                json!(n),
            )
        }),
        r("prim-weights-u16", &["skin", "rig"], |d| {
            let j = d.attr("JOINTS_0")?;
            set(
                &mut d.json,
                "/meshes/0/primitives/0/attributes/WEIGHTS_0",
                json!(j),
            )
        }),
        r("prim-joints-without-weights", &["skin", "rig"], |d| {
            del(&mut d.json, "/meshes/0/primitives/0/attributes/WEIGHTS_0")
        }),
        r("prim-weights-without-joints", &["skin", "rig"], |d| {
            del(&mut d.json, "/meshes/0/primitives/0/attributes/JOINTS_0")
        }),
        r("prim-joints-set-1-only", &["skin", "rig"], |d| {
            let attrs = d
                .json
                .pointer_mut("/meshes/0/primitives/0/attributes")?
                .as_object_mut()?;
            let j = attrs.remove("JOINTS_0")?;
            let w = attrs.remove("WEIGHTS_0")?;
            attrs.insert("JOINTS_1".into(), j);
            attrs.insert("WEIGHTS_1".into(), w);
            Some(())
        }),
        r("prim-weights-not-normalized", &["rig"], |d| {
            let w = d.attr("WEIGHTS_0")?;
            d.put(w, 5, 0, 0.25)?;
            d.put(w, 5, 1, 0.25)?;
            d.put(w, 5, 2, 0.0)?;
            d.put(w, 5, 3, 0.0)
        }),
        r("prim-weights-negative", &["rig"], |d| {
            let w = d.attr("WEIGHTS_0")?;
            d.put(w, 7, 0, 1.5)?;
            d.put(w, 7, 1, -0.5)?;
            d.put(w, 7, 2, 0.0)?;
            d.put(w, 7, 3, 0.0)
        }),
        r("prim-joints-duplicate", &["rig"], |d| {
            let (j, w) = (d.attr("JOINTS_0")?, d.attr("WEIGHTS_0")?);
            for c in 0..4 {
                d.put(j, 9, c, if c < 2 { 1.0 } else { 0.0 })?;
                d.put(w, 9, c, if c < 2 { 0.5 } else { 0.0 })?;
            }
            Some(())
        }),
        r("prim-joints-oob", &["rig"], |d| {
            let j = d.attr("JOINTS_0")?;
            d.put(j, 4, 0, 7.0)
        }),
        r("prim-joints-oob-zero-weight", &["rig"], |d| {
            let (j, w) = (d.attr("JOINTS_0")?, d.attr("WEIGHTS_0")?);
            d.put(w, 4, 3, 0.0)?;
            d.put(j, 4, 3, 7.0)
        }),
        r("mesh-primitives-empty", SOME, |d| {
            swap(&mut d.json, "/meshes/0/primitives", json!([]))
        }),
        r("mesh-primitives-missing", &["box"], |d| {
            del(&mut d.json, "/meshes/0/primitives")
        }),
        r("mesh-weights-count", &["morph"], |d| {
            swap(&mut d.json, "/meshes/0/weights", json!([0.5]))
        }),
        r("mesh-weights-without-targets", &["box", "rig"], |d| {
            set(&mut d.json, "/meshes/0/weights", json!([1.0]))
        }),
        r("mesh-primitive-material-oob", SOME, |d| {
            set(&mut d.json, "/meshes/0/primitives/0/material", json!(9))
        }),
        r("morph-targets-unequal", &["morph"], |d| {
            let mut p = d.json["meshes"][0]["primitives"][0].clone();
            p.as_object_mut()?.remove("targets");
            d.json["meshes"][0]["primitives"].as_array_mut()?.push(p);
            Some(())
        }),
        r("morph-target-count", &["morph"], |d| {
            let n = d.attr("NORMAL")?;
            let c = d.u("/meshes/0/primitives/0/targets/0/POSITION")?;
            d.json["accessors"][c]["count"] = json!(23);
            let _ = n;
            Some(())
        }),
        r("morph-target-no-base", &["morph"], |d| {
            let p = d.u("/meshes/0/primitives/0/targets/0/POSITION")?;
            set(
                &mut d.json,
                "/meshes/0/primitives/0/targets/0/TEXCOORD_0",
                json!(p),
            )
        }),
        r("morph-target-joints", &["morph"], |d| {
            let p = d.u("/meshes/0/primitives/0/targets/0/POSITION")?;
            set(
                &mut d.json,
                "/meshes/0/primitives/0/targets/0/JOINTS_0",
                json!(p),
            )
        }),
        r("morph-target-empty", &["morph"], |d| {
            swap(&mut d.json, "/meshes/0/primitives/0/targets/0", json!({}))
        }),
        r("morph-target-position-vec4", &["morph"], |d| {
            let t = d.attr("TANGENT")?;
            swap(
                &mut d.json,
                "/meshes/0/primitives/0/targets/0/POSITION",
                json!(t),
            )
        }),
        r("morph-targets-not-array", &["morph"], |d| {
            swap(&mut d.json, "/meshes/0/primitives/0/targets", json!({}))
        }),
        // accessors
        r("acc-count-0", ALL, |d| {
            swap(&mut d.json, "/accessors/0/count", json!(0))
        }),
        r("acc-count-negative", SOME, |d| {
            swap(&mut d.json, "/accessors/0/count", json!(-1))
        }),
        r("acc-count-huge", SOME, |d| {
            swap(&mut d.json, "/accessors/0/count", json!(1_000_000_000u64))
        }),
        r("acc-count-plus-one", ALL, |d| {
            let c = d.u("/accessors/0/count")?;
            swap(&mut d.json, "/accessors/0/count", json!(c + 1))
        }),
        r("acc-count-missing", &["box"], |d| {
            del(&mut d.json, "/accessors/0/count")
        }),
        r("acc-component-double", SOME, |d| {
            swap(&mut d.json, "/accessors/1/componentType", json!(5130))
        }),
        r("acc-component-missing", &["box"], |d| {
            del(&mut d.json, "/accessors/1/componentType")
        }),
        r("acc-type-vec5", SOME, |d| {
            swap(&mut d.json, "/accessors/1/type", json!("VEC5"))
        }),
        r("acc-type-missing", &["box"], |d| {
            del(&mut d.json, "/accessors/1/type")
        }),
        r("acc-type-lowercase", &["box"], |d| {
            swap(&mut d.json, "/accessors/1/type", json!("vec3"))
        }),
        r("acc-offset-unaligned", GLB2, |d| {
            set(&mut d.json, "/accessors/1/byteOffset", json!(2))
        }),
        r("acc-offset-negative", GLB2, |d| {
            set(&mut d.json, "/accessors/1/byteOffset", json!(-4))
        }),
        r("acc-offset-past-view", GLB2, |d| {
            set(&mut d.json, "/accessors/1/byteOffset", json!(1 << 20))
        }),
        r("acc-offset-without-view", &["box", "morph"], |d| {
            let a = d.json["accessors"].as_array()?.len() - 1;
            del(&mut d.json, &format!("/accessors/{a}/bufferView"))?;
            set(&mut d.json, &format!("/accessors/{a}/byteOffset"), json!(4))
        }),
        r("acc-no-view-zeros", &["box"], |d| {
            // The translation output without data: all zeros, no bounds.
            let a = d.sampler_acc(d.channel("translation")?, "output")?;
            for k in ["bufferView", "byteOffset", "min", "max"] {
                d.json["accessors"][a].as_object_mut()?.remove(k);
            }
            Some(())
        }),
        r("acc-normalized-float", SOME, |d| {
            set(&mut d.json, "/accessors/1/normalized", json!(true))
        }),
        r("acc-normalized-string", &["box"], |d| {
            set(&mut d.json, "/accessors/1/normalized", json!("yes"))
        }),
        r("acc-view-oob", SOME, |d| {
            swap(&mut d.json, "/accessors/1/bufferView", json!(77))
        }),
        r("acc-name-number", &["box"], |d| {
            set(&mut d.json, "/accessors/1/name", json!(3))
        }),
        r("acc-unused-added", SOME, |d| {
            let a = d.json["accessors"][1].clone();
            d.push("accessors", a);
            Some(())
        }),
        r("accessors-object", &["box"], |d| {
            swap(&mut d.json, "/accessors", json!({"a": 1}))
        }),
        // sparse accessors
        r("sparse-ok", &["box", "rig"], |d| {
            let p = d.attr("POSITION")?;
            sparse(d, p, &[0, 1], &[0, 1], 2)
        }),
        r("sparse-on-zeros", &["box"], |d| {
            let a = d.sampler_acc(d.channel("translation")?, "output")?;
            sparse(d, a, &[1, 2], &[1, 2], 2)?;
            for k in ["bufferView", "byteOffset", "min", "max"] {
                d.json["accessors"][a].as_object_mut()?.remove(k);
            }
            Some(())
        }),
        r("sparse-count-0", &["box", "rig"], |d| {
            let p = d.attr("POSITION")?;
            sparse(d, p, &[0, 1], &[0, 1], 0)
        }),
        r("sparse-count-above", &["box", "rig"], |d| {
            let p = d.attr("POSITION")?;
            let c = d.u(&format!("/accessors/{p}/count"))?;
            sparse(d, p, &[0, 1], &[0, 1], c + 1)
        }),
        r("sparse-indices-decreasing", &["box", "rig"], |d| {
            let p = d.attr("POSITION")?;
            sparse(d, p, &[1, 0], &[1, 0], 2)
        }),
        r("sparse-indices-duplicate", &["box", "rig"], |d| {
            let p = d.attr("POSITION")?;
            sparse(d, p, &[1, 1], &[1, 1], 2)
        }),
        r("sparse-index-oob", &["box", "rig"], |d| {
            let p = d.attr("POSITION")?;
            sparse(d, p, &[0, 9000], &[0, 1], 2)
        }),
        r("sparse-index-float-type", &["box"], |d| {
            let p = d.attr("POSITION")?;
            sparse(d, p, &[0, 1], &[0, 1], 2)?;
            set(
                &mut d.json,
                &format!("/accessors/{p}/sparse/indices/componentType"),
                json!(5126),
            )
        }),
        r("sparse-values-view-oob", &["box"], |d| {
            let p = d.attr("POSITION")?;
            sparse(d, p, &[0, 1], &[0, 1], 2)?;
            set(
                &mut d.json,
                &format!("/accessors/{p}/sparse/values/bufferView"),
                json!(99),
            )
        }),
        r("sparse-indices-missing", &["box"], |d| {
            let p = d.attr("POSITION")?;
            sparse(d, p, &[0, 1], &[0, 1], 2)?;
            del(&mut d.json, &format!("/accessors/{p}/sparse/indices"))
        }),
        r("sparse-values-short", &["box"], |d| {
            let p = d.attr("POSITION")?;
            sparse(d, p, &[0, 1], &[0, 1], 2)?;
            let v = d.u(&format!("/accessors/{p}/sparse/values/bufferView"))?;
            swap(
                &mut d.json,
                &format!("/bufferViews/{v}/byteLength"),
                json!(12),
            )
        }),
        r("sparse-changes-bounds", &["box"], |d| {
            let p = d.attr("POSITION")?;
            sparse(d, p, &[0, 1], &[0, 1], 2)?;
            let v = d.u(&format!("/accessors/{p}/sparse/values/bufferView"))?;
            let at = d.u(&format!("/bufferViews/{v}/byteOffset"))?;
            d.bin[at..at + 4].copy_from_slice(&9.0f32.to_le_bytes());
            Some(())
        }),
        r("sparse-indices-with-stride", &["box"], |d| {
            let p = d.attr("POSITION")?;
            sparse(d, p, &[0, 1], &[0, 1], 2)?;
            let v = d.u(&format!("/accessors/{p}/sparse/indices/bufferView"))?;
            set(
                &mut d.json,
                &format!("/bufferViews/{v}/byteStride"),
                json!(4),
            )
        }),
        // buffer views
        r("view-stride-2", GLB2, |d| {
            set(&mut d.json, "/bufferViews/1/byteStride", json!(2))
        }),
        r("view-stride-13", GLB2, |d| {
            set(&mut d.json, "/bufferViews/1/byteStride", json!(13))
        }),
        r("view-stride-256", GLB2, |d| {
            set(&mut d.json, "/bufferViews/1/byteStride", json!(256))
        }),
        r("view-stride-removed", &["box", "interp"], |d| {
            del(&mut d.json, "/bufferViews/1/byteStride")
        }),
        r("view-stride-on-indices", &["box", "rig", "morph"], |d| {
            let i = d.u("/meshes/0/primitives/0/indices")?;
            let v = d.u(&format!("/accessors/{i}/bufferView"))?;
            set(
                &mut d.json,
                &format!("/bufferViews/{v}/byteStride"),
                json!(4),
            )
        }),
        r("view-stride-on-keys", &["box", "rig", "morph"], |d| {
            let a = d.sampler_acc((0, 0, 0), "input")?;
            let v = d.u(&format!("/accessors/{a}/bufferView"))?;
            set(
                &mut d.json,
                &format!("/bufferViews/{v}/byteStride"),
                json!(8),
            )
        }),
        r("view-stride-on-ibm", &["rig"], |d| {
            let a = d.u("/skins/0/inverseBindMatrices")?;
            let v = d.u(&format!("/accessors/{a}/bufferView"))?;
            set(
                &mut d.json,
                &format!("/bufferViews/{v}/byteStride"),
                json!(64),
            )
        }),
        r("view-length-0", SOME, |d| {
            swap(&mut d.json, "/bufferViews/0/byteLength", json!(0))
        }),
        r("view-length-missing", SOME, |d| {
            del(&mut d.json, "/bufferViews/0/byteLength")
        }),
        r("view-length-short", GLB2, |d| {
            let l = d.u("/bufferViews/1/byteLength")?;
            swap(&mut d.json, "/bufferViews/1/byteLength", json!(l - 12))
        }),
        r("view-past-buffer", GLB2, |d| {
            set(&mut d.json, "/bufferViews/0/byteOffset", json!(1 << 24))
        }),
        r("view-offset-unaligned", &["box"], |d| {
            let o = d.u("/bufferViews/1/byteOffset")?;
            swap(&mut d.json, "/bufferViews/1/byteOffset", json!(o + 2))
        }),
        r("view-buffer-oob", SOME, |d| {
            swap(&mut d.json, "/bufferViews/0/buffer", json!(9))
        }),
        r("view-target-bad", SOME, |d| {
            set(&mut d.json, "/bufferViews/0/target", json!(1234))
        }),
        r("view-target-swapped", &["box", "rig"], |d| {
            swap(&mut d.json, "/bufferViews/0/target", json!(34962))
        }),
        r("view-target-on-keys", &["box"], |d| {
            set(&mut d.json, "/bufferViews/2/target", json!(34962))
        }),
        // buffers
        r("buffer-no-byte-length", ALL, |d| {
            del(&mut d.json, "/buffers/0/byteLength")
        }),
        r("buffer-byte-length-0", SOME, |d| {
            swap(&mut d.json, "/buffers/0/byteLength", json!(0))
        }),
        r("buffer-byte-length-above", ALL, |d| {
            let l = d.u("/buffers/0/byteLength")?;
            swap(&mut d.json, "/buffers/0/byteLength", json!(l + 8))
        }),
        r("buffer-byte-length-below", GLB2, |d| {
            let l = d.u("/buffers/0/byteLength")?;
            swap(&mut d.json, "/buffers/0/byteLength", json!(l - 8))
        }),
        r("buffer-byte-length-float", &["box"], |d| {
            let l = d.u("/buffers/0/byteLength")?;
            swap(&mut d.json, "/buffers/0/byteLength", json!(l as f64 + 0.5))
        }),
        r("buffer-byte-length-string", &["box"], |d| {
            swap(&mut d.json, "/buffers/0/byteLength", json!("9308"))
        }),
        r("buffer-uri-external", GLB2, |d| {
            set(&mut d.json, "/buffers/0/uri", json!("missing.bin"))
        }),
        r("buffer-second-glb", GLB2, |d| {
            d.push("buffers", json!({"byteLength": 4}));
            Some(())
        }),
        r("buffer-data-uri-in-glb", &["box"], |d| {
            d.push(
                "buffers",
                json!({"byteLength": 3, "uri": "data:application/octet-stream;base64,AAAA"}),
            );
            Some(())
        }),
        r("buffer-data-mime", &["skin"], |d| {
            let u = d.json["buffers"][0]["uri"].as_str()?.replacen(
                "application/gltf-buffer",
                "text/plain",
                1,
            );
            swap(&mut d.json, "/buffers/0/uri", json!(u))
        }),
        r("buffer-data-not-base64", &["skin"], |d| {
            let u = d.json["buffers"][0]["uri"]
                .as_str()?
                .replacen(";base64", "", 1);
            swap(&mut d.json, "/buffers/0/uri", json!(u))
        }),
        r("buffer-data-bad-base64", &["skin"], |d| {
            let u = d.json["buffers"][1]["uri"]
                .as_str()?
                .replacen("AAAA", "A*A!", 1);
            swap(&mut d.json, "/buffers/1/uri", json!(u))
        }),
        r("buffer-data-short", &["skin"], |d| {
            let l = d.u("/buffers/2/byteLength")?;
            swap(&mut d.json, "/buffers/2/byteLength", json!(l + 3))
        }),
        r("buffer-uri-leaves-folder", &["skin"], |d| {
            swap(&mut d.json, "/buffers/0/uri", json!("../secret.bin"))
        }),
        r("buffers-empty", SOME, |d| {
            swap(&mut d.json, "/buffers", json!([]))
        }),
        // skins
        r("skin-joints-duplicate", &["skin", "rig"], |d| {
            let j = d.json["skins"][0]["joints"][0].clone();
            d.json["skins"][0]["joints"].as_array_mut()?.push(j);
            Some(())
        }),
        r("skin-joints-duplicate-same-count", &["skin", "rig"], |d| {
            let j = d.json["skins"][0]["joints"][0].clone();
            swap(&mut d.json, "/skins/0/joints/1", j)
        }),
        r("skin-joints-empty", &["skin", "rig"], |d| {
            swap(&mut d.json, "/skins/0/joints", json!([]))
        }),
        r("skin-joints-missing", &["skin"], |d| {
            del(&mut d.json, "/skins/0/joints")
        }),
        r("skin-joint-oob", &["skin", "rig"], |d| {
            swap(&mut d.json, "/skins/0/joints/1", json!(99))
        }),
        r("skin-joint-is-mesh-node", &["skin", "rig"], |d| {
            let m = d.json["nodes"]
                .as_array()?
                .iter()
                .position(|n| n.get("skin").is_some())?;
            swap(&mut d.json, "/skins/0/joints/0", json!(m))
        }),
        r("skin-ibm-oob", &["skin", "rig"], |d| {
            swap(&mut d.json, "/skins/0/inverseBindMatrices", json!(99))
        }),
        r("skin-ibm-count", &["skin", "rig"], |d| {
            let a = d.u("/skins/0/inverseBindMatrices")?;
            swap(&mut d.json, &format!("/accessors/{a}/count"), json!(1))
        }),
        r("skin-ibm-vec4", &["skin", "rig"], |d| {
            let w = d.attr("WEIGHTS_0")?;
            swap(&mut d.json, "/skins/0/inverseBindMatrices", json!(w))
        }),
        r("skin-ibm-removed", &["skin", "rig"], |d| {
            del(&mut d.json, "/skins/0/inverseBindMatrices")
        }),
        r("skin-ibm-not-affine", &["rig"], |d| {
            let a = d.u("/skins/0/inverseBindMatrices")?;
            d.put(a, 0, 3, 0.5)
        }),
        r("skin-ibm-nan", &["rig"], |d| {
            let a = d.u("/skins/0/inverseBindMatrices")?;
            d.put(a, 1, 12, f64::NAN)
        }),
        r("skin-skeleton-not-ancestor", &["rig"], |d| {
            swap(&mut d.json, "/skins/0/skeleton", json!(2))
        }),
        r("skin-skeleton-oob", &["rig"], |d| {
            swap(&mut d.json, "/skins/0/skeleton", json!(20))
        }),
        r("skin-skeleton-root", &["rig"], |d| {
            swap(&mut d.json, "/skins/0/skeleton", json!(0))
        }),
        r("skin-no-common-root", &["skin", "rig"], |d| {
            let n = d.push("nodes", json!({"name": "stray"}));
            d.json["scenes"][0]["nodes"].as_array_mut()?.push(json!(n));
            d.json["skins"][0]["joints"].as_array_mut()?.push(json!(n));
            Some(())
        }),
        r("skin-unused-added", &["skin", "rig"], |d| {
            let j = d.json["skins"][0]["joints"].clone();
            d.push("skins", json!({"joints": j}));
            Some(())
        }),
        // animations
        r("anim-sampler-oob", ALL, |d| {
            swap(&mut d.json, "/animations/0/channels/0/sampler", json!(9))
        }),
        r("anim-node-oob", ALL, |d| {
            swap(
                &mut d.json,
                "/animations/0/channels/0/target/node",
                json!(90),
            )
        }),
        r("anim-node-removed", SOME, |d| {
            del(&mut d.json, "/animations/0/channels/0/target/node")
        }),
        r("anim-path-color", SOME, |d| {
            swap(
                &mut d.json,
                "/animations/0/channels/0/target/path",
                json!("color"),
            )
        }),
        r("anim-path-missing", &["box"], |d| {
            del(&mut d.json, "/animations/0/channels/0/target/path")
        }),
        r("anim-target-missing", &["box"], |d| {
            del(&mut d.json, "/animations/0/channels/0/target")
        }),
        r("anim-interp-cubic-typo", SOME, |d| {
            swap(
                &mut d.json,
                "/animations/0/samplers/0/interpolation",
                json!("CUBIC"),
            )
        }),
        r("anim-interp-step", SOME, |d| {
            swap(
                &mut d.json,
                "/animations/0/samplers/0/interpolation",
                json!("STEP"),
            )
        }),
        r("anim-interp-cubic-counts", &["box", "rig", "skin"], |d| {
            swap(
                &mut d.json,
                "/animations/0/samplers/0/interpolation",
                json!("CUBICSPLINE"),
            )
        }),
        r("anim-interp-linear-on-cubic", &["interp"], |d| {
            swap(
                &mut d.json,
                "/animations/2/samplers/0/interpolation",
                json!("LINEAR"),
            )
        }),
        r("anim-cubic-one-key", &["interp"], |d| {
            let i = d.u("/animations/2/samplers/0/input")?;
            let o = d.u("/animations/2/samplers/0/output")?;
            d.json["accessors"][i]["count"] = json!(1);
            d.json["accessors"][i]["max"] = json!([0]);
            d.json["accessors"][o]["count"] = json!(3);
            Some(())
        }),
        r(
            "anim-input-decreasing",
            &["box", "rig", "morph", "interp"],
            |d| {
                let a = d.sampler_acc((0, 0, 0), "input")?;
                let t = d.get(a, 0, 0)?;
                d.put(a, 1, 0, t)
            },
        ),
        r(
            "anim-input-negative",
            &["box", "rig", "morph", "interp"],
            |d| {
                let a = d.sampler_acc((0, 0, 0), "input")?;
                d.put(a, 0, 0, -0.5)?;
                swap(&mut d.json, &format!("/accessors/{a}/min"), json!([-0.5]))
            },
        ),
        r("anim-input-nan", &["box", "rig"], |d| {
            let a = d.sampler_acc((0, 0, 0), "input")?;
            d.put(a, 1, 0, f64::NAN)
        }),
        r("anim-input-u16", &["box", "rig", "skin"], |d| {
            let a = d.sampler_acc((0, 0, 0), "input")?;
            swap(
                &mut d.json,
                &format!("/accessors/{a}/componentType"),
                json!(5123),
            )
        }),
        r("anim-input-no-bounds", ALL, |d| {
            let a = d.sampler_acc((0, 0, 0), "input")?;
            del(&mut d.json, &format!("/accessors/{a}/min"))?;
            del(&mut d.json, &format!("/accessors/{a}/max"))
        }),
        r("anim-input-max-wrong", ALL, |d| {
            let a = d.sampler_acc((0, 0, 0), "input")?;
            swap(&mut d.json, &format!("/accessors/{a}/max/0"), json!(100.0))
        }),
        r("anim-input-vec3", &["box", "rig"], |d| {
            let o = d.sampler_acc(d.channel("translation")?, "output")?;
            swap(&mut d.json, "/animations/0/samplers/0/input", json!(o))
        }),
        r("anim-output-count", ALL, |d| {
            let a = d.sampler_acc((0, 0, 0), "output")?;
            let c = d.u(&format!("/accessors/{a}/count"))?;
            swap(&mut d.json, &format!("/accessors/{a}/count"), json!(c - 1))
        }),
        r(
            "anim-rotation-vec3",
            &["box", "rig", "skin", "interp"],
            |d| {
                let (a, _, s) = d.channel("rotation")?;
                let t = d.channel("translation").or(d.channel("scale"));
                let o = d.sampler_acc(t?, "output")?;
                let ptr = format!("/animations/{a}/samplers/{s}/output");
                swap(&mut d.json, &ptr, json!(o))
            },
        ),
        r("anim-translation-vec4", &["box", "rig"], |d| {
            let (a, _, s) = d.channel("translation")?;
            let o = d.sampler_acc(d.channel("rotation")?, "output")?;
            swap(
                &mut d.json,
                &format!("/animations/{a}/samplers/{s}/output"),
                json!(o),
            )
        }),
        r("anim-quaternion-not-unit", &["box", "rig", "interp"], |d| {
            let o = d.sampler_acc(d.channel("rotation")?, "output")?;
            for c in 0..4 {
                d.put(o, 0, c, 0.9)?;
            }
            Some(())
        }),
        r("anim-translation-nan", &["box", "rig", "interp"], |d| {
            let o = d.sampler_acc(d.channel("translation")?, "output")?;
            d.put(o, 1, 0, f64::INFINITY)
        }),
        r("anim-weights-no-morph", &["box", "rig"], |d| {
            swap(
                &mut d.json,
                "/animations/0/channels/0/target/path",
                json!("weights"),
            )
        }),
        r("anim-weights-output-count", &["morph"], |d| {
            let o = d.sampler_acc((0, 0, 0), "output")?;
            swap(&mut d.json, &format!("/accessors/{o}/count"), json!(127))
        }),
        r("anim-duplicate-target", SOME, |d| {
            let ch = d.json["animations"][0]["channels"][0].clone();
            d.json["animations"][0]["channels"].as_array_mut()?.push(ch);
            Some(())
        }),
        r("anim-duplicate-target-two-clips", &["box"], |d| {
            let a = d.json["animations"][0].clone();
            d.push("animations", a);
            Some(())
        }),
        r("anim-target-matrix-node", &["rig"], |d| {
            swap(
                &mut d.json,
                "/animations/0/channels/0/target/node",
                json!(3),
            )
        }),
        r("anim-target-skinned-node", &["skin"], |d| {
            let o = d.u("/animations/0/samplers/0/output")?;
            let _ = o;
            swap(
                &mut d.json,
                "/animations/0/channels/0/target/node",
                json!(0),
            )
        }),
        r("anim-channels-empty", SOME, |d| {
            swap(&mut d.json, "/animations/0/channels", json!([]))
        }),
        r("anim-samplers-empty", SOME, |d| {
            swap(&mut d.json, "/animations/0/samplers", json!([]))
        }),
        r("anim-sampler-unused", SOME, |d| {
            let s = d.json["animations"][0]["samplers"][0].clone();
            d.json["animations"][0]["samplers"].as_array_mut()?.push(s);
            Some(())
        }),
        r("anim-sampler-input-oob", SOME, |d| {
            swap(&mut d.json, "/animations/0/samplers/0/input", json!(200))
        }),
        r("anim-sampler-output-missing", &["box"], |d| {
            del(&mut d.json, "/animations/0/samplers/0/output")
        }),
        r("anim-input-is-output", &["box", "morph"], |d| {
            let i = d.u("/animations/0/samplers/0/input")?;
            swap(&mut d.json, "/animations/0/samplers/0/output", json!(i))
        }),
        r("anim-output-is-position", &["box", "rig"], |d| {
            let p = d.attr("POSITION")?;
            let (a, _, s) = d.channel("translation")?;
            swap(
                &mut d.json,
                &format!("/animations/{a}/samplers/{s}/output"),
                json!(p),
            )
        }),
        r("animations-object", &["box"], |d| {
            swap(&mut d.json, "/animations", json!({}))
        }),
        // what futurist never reads: materials, textures, images, samplers, cameras
        r("material-metallic-2", SOME, |d| {
            set(
                &mut d.json,
                "/materials/0/pbrMetallicRoughness/metallicFactor",
                json!(2.0),
            )
        }),
        r("material-base-colour-3", &["box", "rig"], |d| {
            set(
                &mut d.json,
                "/materials/0/pbrMetallicRoughness/baseColorFactor",
                json!([1, 1, 1]),
            )
        }),
        r("material-alpha-mode", &["box", "rig"], |d| {
            set(&mut d.json, "/materials/0/alphaMode", json!("FOG"))
        }),
        r("material-alpha-cutoff-negative", &["box"], |d| {
            set(&mut d.json, "/materials/0/alphaMode", json!("MASK"))?;
            set(&mut d.json, "/materials/0/alphaCutoff", json!(-1))
        }),
        r("material-emissive-2", &["box", "rig"], |d| {
            set(&mut d.json, "/materials/0/emissiveFactor", json!([2, 0, 0]))
        }),
        r("material-texture-oob", &["interp"], |d| {
            swap(
                &mut d.json,
                "/materials/1/pbrMetallicRoughness/baseColorTexture/index",
                json!(5),
            )
        }),
        r("texture-source-oob", &["interp"], |d| {
            swap(&mut d.json, "/textures/0/source", json!(4))
        }),
        r("texture-sampler-oob", &["interp"], |d| {
            swap(&mut d.json, "/textures/0/sampler", json!(4))
        }),
        r("sampler-wrap-bad", &["interp"], |d| {
            swap(&mut d.json, "/samplers/0/wrapS", json!(1))
        }),
        r("sampler-filter-bad", &["interp"], |d| {
            set(&mut d.json, "/samplers/0/magFilter", json!(9729 + 1))
        }),
        r("image-mime-gif", &["interp"], |d| {
            swap(&mut d.json, "/images/0/mimeType", json!("image/gif"))
        }),
        r("image-mime-png", &["interp"], |d| {
            swap(&mut d.json, "/images/0/mimeType", json!("image/png"))
        }),
        r("image-view-and-uri", &["interp"], |d| {
            set(&mut d.json, "/images/0/uri", json!("l.jpg"))
        }),
        r("image-no-mime", &["interp"], |d| {
            del(&mut d.json, "/images/0/mimeType")
        }),
        r("image-data-corrupt", &["interp"], |d| {
            let v = d.u("/images/0/bufferView")?;
            let at = d.u(&format!("/bufferViews/{v}/byteOffset"))?;
            d.bin[at..at + 64].fill(0x5A);
            Some(())
        }),
        r("image-data-truncated", &["interp"], |d| {
            let v = d.u("/images/0/bufferView")?;
            swap(
                &mut d.json,
                &format!("/bufferViews/{v}/byteLength"),
                json!(100),
            )
        }),
        r("image-view-with-stride", &["interp"], |d| {
            let v = d.u("/images/0/bufferView")?;
            set(
                &mut d.json,
                &format!("/bufferViews/{v}/byteStride"),
                json!(4),
            )
        }),
        r("camera-znear-0", &["box", "rig"], |d| {
            set(
                &mut d.json,
                "/cameras",
                json!([{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0}}]),
            )?;
            set(&mut d.json, "/nodes/0/camera", json!(0))
        }),
        r("camera-zfar-below-znear", &["box"], |d| {
            set(
                &mut d.json,
                "/cameras",
                json!([{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 2, "zfar": 1}}]),
            )?;
            set(&mut d.json, "/nodes/0/camera", json!(0))
        }),
        r("camera-type-bad", &["box"], |d| {
            set(&mut d.json, "/cameras", json!([{"type": "fisheye"}]))?;
            set(&mut d.json, "/nodes/0/camera", json!(0))
        }),
        r("camera-ortho-zero", &["box"], |d| {
            set(
                &mut d.json,
                "/cameras",
                json!([{"type": "orthographic", "orthographic": {"xmag": 0, "ymag": 1, "znear": 0, "zfar": 1}}]),
            )?;
            set(&mut d.json, "/nodes/0/camera", json!(0))
        }),
        r("camera-ok", &["box"], |d| {
            set(
                &mut d.json,
                "/cameras",
                json!([{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}]),
            )?;
            set(&mut d.json, "/nodes/0/camera", json!(0))
        }),
        r("name-control-chars", SOME, |d| {
            set(&mut d.json, "/nodes/0/name", json!("a\u{1b}[31mb"))
        }),
    ];
    e.sort_by_key(|r| r.0);
    e
}

/// Byte-level mutations of a seed's file: name and bytes (None: not applicable).
fn byte_edits(seed: &[u8]) -> Vec<(String, Option<Vec<u8>>)> {
    let mut out = Vec::new();
    let len = seed.len();
    let glb = seed.starts_with(b"glTF");
    let u32_at = |at: usize| u32::from_le_bytes(seed[at..at + 4].try_into().unwrap()) as usize;
    let put = |at: usize, v: &[u8]| {
        let mut b = seed.to_vec();
        b[at..at + v.len()].copy_from_slice(v);
        Some(b)
    };
    if !glb {
        for frac in [0usize, 1, 2, 3] {
            let n = len * frac / 4;
            out.push((format!("text-truncated-{frac}q"), Some(seed[..n].to_vec())));
        }
        let mut bom = b"\xEF\xBB\xBF".to_vec();
        bom.extend_from_slice(seed);
        out.push(("text-bom".into(), Some(bom)));
        let mut dup = b"{\"asset\":{\"version\":\"3.0\"},".to_vec();
        dup.extend_from_slice(&seed[seed.iter().position(|&b| b == b'{').unwrap() + 1..]);
        out.push(("text-duplicate-key".into(), Some(dup)));
        out.push(("text-array".into(), Some(b"[]".to_vec())));
        out.push((
            "text-trailing-garbage".into(),
            Some([seed, b" }x"].concat()),
        ));
        return out;
    }
    let jl = u32_at(12);
    let bin_at = 20 + jl;
    for (name, n) in [
        ("glb-truncated-0", 0),
        ("glb-truncated-4", 4),
        ("glb-truncated-11", 11),
        ("glb-truncated-12", 12),
        ("glb-truncated-19", 19),
        ("glb-truncated-mid-json", 20 + jl / 2),
        ("glb-truncated-end-json", bin_at),
        ("glb-truncated-bin-header", bin_at + 4),
        ("glb-truncated-bin-start", bin_at + 8),
        ("glb-truncated-mid-bin", bin_at + 8 + (len - bin_at - 8) / 2),
        ("glb-truncated-last-4", len - 4),
    ] {
        let mut b = seed[..n].to_vec();
        if n >= 12 {
            b[8..12].copy_from_slice(&(n as u32).to_le_bytes());
        }
        out.push((name.into(), Some(b)));
        out.push((format!("{name}-raw"), Some(seed[..n].to_vec())));
    }
    out.push(("glb-magic".into(), put(0, b"gltf")));
    out.push(("glb-version-1".into(), put(4, &1u32.to_le_bytes())));
    out.push(("glb-version-3".into(), put(4, &3u32.to_le_bytes())));
    out.push((
        "glb-length-above".into(),
        put(8, &(len as u32 + 4).to_le_bytes()),
    ));
    out.push((
        "glb-length-below".into(),
        put(8, &(len as u32 - 4).to_le_bytes()),
    ));
    out.push(("glb-json-type".into(), put(16, b"JSOX")));
    out.push((
        "glb-json-length-above".into(),
        put(12, &(jl as u32 + 4).to_le_bytes()),
    ));
    out.push((
        "glb-json-length-below".into(),
        put(12, &(jl as u32 - 4).to_le_bytes()),
    ));
    out.push((
        "glb-json-length-huge".into(),
        put(12, &u32::MAX.to_le_bytes()),
    ));
    out.push(("glb-bin-type".into(), put(bin_at + 4, b"BIX\0")));
    out.push((
        "glb-bin-length-above".into(),
        put(bin_at, &(u32_at(bin_at) as u32 + 4).to_le_bytes()),
    ));
    out.push(("glb-bin-length-below".into(), {
        let mut b = seed.to_vec();
        let n = u32_at(bin_at) - 4;
        b[bin_at..bin_at + 4].copy_from_slice(&(n as u32).to_le_bytes());
        b.truncate(bin_at + 8 + n);
        let total = b.len() as u32;
        b[8..12].copy_from_slice(&total.to_le_bytes());
        Some(b)
    }));
    let with_tail = |tail: &[u8]| {
        let mut b = seed.to_vec();
        b.extend_from_slice(tail);
        let n = b.len() as u32;
        b[8..12].copy_from_slice(&n.to_le_bytes());
        Some(b)
    };
    out.push((
        "glb-unknown-chunk".into(),
        with_tail(b"\x04\x00\x00\x00XTRA\x01\x02\x03\x04"),
    ));
    out.push((
        "glb-second-bin".into(),
        with_tail(b"\x04\x00\x00\x00BIN\x00\x01\x02\x03\x04"),
    ));
    out.push((
        "glb-second-json".into(),
        with_tail(b"\x04\x00\x00\x00JSON{}  "),
    ));
    out.push(("glb-empty-chunk".into(), with_tail(b"\x00\x00\x00\x00XTRA")));
    out.push(("glb-chunk-header-cut".into(), with_tail(b"\x04\x00\x00")));
    out.push(("glb-extra-data".into(), Some([seed, b"\0\0\0\0"].concat())));
    out.push(("glb-json-unaligned".into(), {
        // The JSON chunk without its padding spaces (when it has any).
        let pad = seed[20..bin_at]
            .iter()
            .rev()
            .take_while(|&&b| b == b' ')
            .count();
        (pad > 0).then(|| {
            let mut b = seed[..bin_at - pad].to_vec();
            b[12..16].copy_from_slice(&((jl - pad) as u32).to_le_bytes());
            b.extend_from_slice(&seed[bin_at..]);
            let n = b.len() as u32;
            b[8..12].copy_from_slice(&n.to_le_bytes());
            b
        })
    }));
    out.push(("glb-bin-first".into(), {
        let mut b = seed[..12].to_vec();
        b.extend_from_slice(&seed[bin_at..]);
        b.extend_from_slice(&seed[12..bin_at]);
        Some(b)
    }));
    out.push(("glb-json-garbage".into(), put(20, b"\x00\x01")));
    out.push(("glb-bin-zeroed".into(), {
        let mut b = seed.to_vec();
        b[bin_at + 8..].fill(0);
        Some(b)
    }));
    out
}

/// Every mutant, in id order.
pub fn corpus() -> Vec<Mutant> {
    let mut out = Vec::new();
    let edits = edits();
    for (seed, rel) in SEEDS {
        let bytes = read_seed(rel);
        let doc = parse(&bytes);
        let ext = if doc.glb { "glb" } else { "gltf" };
        for &(name, seeds, edit) in &edits {
            if !(seeds.contains(&"*") || seeds.contains(&seed)) {
                continue;
            }
            let mut d = doc.clone();
            if edit(&mut d).is_some() {
                out.push(Mutant {
                    id: format!("{seed}/{name}"),
                    bytes: d.encode(),
                    ext,
                });
            }
        }
        if ["box", "skin", "rig", "morph"].contains(&seed) {
            for (name, b) in byte_edits(&bytes) {
                if let Some(bytes) = b {
                    out.push(Mutant {
                        id: format!("{seed}/{name}"),
                        bytes,
                        ext,
                    });
                }
            }
        }
    }
    out.sort_by(|a, b| a.id.cmp(&b.id));
    out
}
