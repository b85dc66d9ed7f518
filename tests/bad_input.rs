//! Bad input: one clear error line, a non-zero exit, and no output file left.

mod common;

use std::path::Path;

use common::*;
use futurist::synth::glb;

fn ball_glb() -> Vec<u8> {
    glb(&[moving_sphere(
        0.1,
        &[(0.0, [0.0; 3]), (1.0, [1.0, 0.0, 0.0])],
    )])
}

/// Runs `sculpt` on `input` into an empty folder; expects failure with `needle`.
fn fails(dir: &Path, input: &Path, extra: &[&str], needle: &str) {
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let (stl, report) = (out.join("x.stl"), out.join("r.json"));
    let mut args = vec![
        "sculpt",
        input.to_str().unwrap(),
        "-o",
        stl.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = futurist(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{input:?} {extra:?}: stderr {err}"
    );
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "one line expected, got {err}");
    assert!(lines[0].starts_with("futurist: error: "), "{err}");
    assert!(
        err.to_lowercase().contains(&needle.to_lowercase()),
        "expected {needle:?} in {err}"
    );
    let left: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
    assert!(left.is_empty(), "output left behind: {left:?}");
}

fn edit_bin(bytes: &[u8], view: usize, at: usize, value: &[u8]) -> Vec<u8> {
    let (json, mut bin) = split_glb(bytes);
    let off = json["bufferViews"][view]["byteOffset"].as_u64().unwrap() as usize + at;
    bin[off..off + value.len()].copy_from_slice(value);
    pack_glb(&json, &bin)
}

fn edit_json(bytes: &[u8], f: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let (mut json, bin) = split_glb(bytes);
    f(&mut json);
    pack_glb(&json, &bin)
}

#[test]
fn each_broken_file_gets_its_own_error() {
    let dir = tempfile::tempdir().unwrap();
    let good = ball_glb();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    // Views in synth GLB: 0 positions, 1 indices, 2 key times, 3 translations.
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "truncated.glb",
            good[..good.len() / 2].to_vec(),
            "truncated",
        ),
        (
            "index.glb",
            edit_bin(&good, 1, 8, &9999u32.to_le_bytes()),
            "out of range",
        ),
        (
            "nan.glb",
            edit_bin(&good, 0, 4, &f32::NAN.to_le_bytes()),
            "not finite",
        ),
        (
            "inf.glb",
            edit_bin(&good, 3, 0, &f32::INFINITY.to_le_bytes()),
            "not finite",
        ),
        (
            "times.glb",
            edit_bin(&good, 2, 4, &0f32.to_le_bytes()),
            "key times must increase",
        ),
        (
            "cycle.glb",
            edit_json(&good, |j| {
                j["nodes"][0]["children"] = serde_json::json!([0])
            }),
            "node",
        ),
        (
            "overlong.glb",
            edit_json(&good, |j| {
                j["accessors"][0]["count"] = serde_json::json!(100000)
            }),
            "run past",
        ),
        (
            "short-buffer.glb",
            edit_json(&good, |j| {
                j["buffers"][0]["byteLength"] = serde_json::json!(10_000_000)
            }),
            "declares",
        ),
        (
            "instanced.glb",
            edit_json(&good, |j| {
                j["extensionsUsed"] = serde_json::json!(["EXT_mesh_gpu_instancing"]);
                j["extensionsRequired"] = serde_json::json!(["EXT_mesh_gpu_instancing"]);
            }),
            "EXT_mesh_gpu_instancing",
        ),
        (
            "garbage.glb",
            b"this is not a glTF file at all".to_vec(),
            "not a glTF or GLB file",
        ),
    ];
    for (name, bytes, needle) in &cases {
        let p = write(name, bytes);
        fails(dir.path(), &p, &[], needle);
    }
}

#[test]
fn buffers_outside_the_folder_or_missing_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (json, bin) = split_glb(&ball_glb());
    std::fs::write(dir.path().join("data.bin"), &bin).unwrap();
    let mut ok = json.clone();
    ok["buffers"][0]["uri"] = serde_json::json!("data.bin");
    // The external-buffer .gltf works...
    let good = dir.path().join("good.gltf");
    std::fs::write(&good, serde_json::to_vec(&ok).unwrap()).unwrap();
    let out = dir.path().join("good.stl");
    let o = futurist(&[
        "sculpt",
        good.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--count",
        "2",
        "--resolution",
        "100",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_file(&out).unwrap();
    // ...and these do not.
    for (uri, needle) in [
        ("missing.bin", "missing.bin"),
        ("../data.bin", "leaves the input's folder"),
        ("/etc/passwd", "leaves the input's folder"),
        ("file:///etc/passwd", "only relative paths"),
        ("https://example.com/x.bin", "only relative paths"),
    ] {
        let mut j = json.clone();
        j["buffers"][0]["uri"] = serde_json::json!(uri);
        let p = dir.path().join("bad.gltf");
        std::fs::write(&p, serde_json::to_vec(&j).unwrap()).unwrap();
        fails(dir.path(), &p, &[], needle);
    }
}

#[test]
fn bad_requests_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("ball.glb");
    std::fs::write(&input, ball_glb()).unwrap();
    fails(
        dir.path(),
        &input,
        &["--max-voxels", "1000"],
        "--max-voxels",
    );
    // Resin-printer detail past what this machine holds (0.025 mm on
    // 100 mm: 4000 voxels along CesiumMan's walk of 24 copies) is refused
    // by the estimate, naming the flag, before anything is rasterised.
    let started = std::time::Instant::now();
    fails(
        dir.path(),
        &data("CesiumMan/CesiumMan.glb"),
        &["--count", "24", "--resolution", "4000"],
        "more than --max-voxels 500000000; lower --resolution, raise --voxel, or raise --max-voxels",
    );
    assert!(started.elapsed().as_secs() < 20, "refused before any work");
    fails(dir.path(), &input, &["--clip", "dance"], "no clip 'dance'");
    fails(
        dir.path(),
        &input,
        &["--from", "0.8", "--to", "0.2"],
        "reversed",
    );
    fails(dir.path(), &input, &["--count", "0"], "--count");
    fails(dir.path(), &input, &["--size=-5"], "--size");
    fails(
        dir.path(),
        &input,
        &["--every", "0.0000001"],
        "--max-copies",
    );
    fails(dir.path(), &dir.path().join("nope.glb"), &[], "nope.glb");
    // Output naming the input itself (whatever its extension) is refused.
    let disguised = dir.path().join("in.stl");
    std::fs::write(&disguised, ball_glb()).unwrap();
    let o = futurist(&[
        "sculpt",
        disguised.to_str().unwrap(),
        "-o",
        disguised.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("refusing to overwrite the input"));
    assert_eq!(
        std::fs::read(&disguised).unwrap(),
        ball_glb(),
        "input was modified"
    );
    // Unknown output format, and usage errors exit 2.
    let o = futurist(&[
        "sculpt",
        input.to_str().unwrap(),
        "-o",
        dir.path().join("x.docx").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown output format"));
    let o = futurist(&["sculpt", input.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn check_command_reports_faults_and_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("ball.glb");
    std::fs::write(&input, ball_glb()).unwrap();
    let stl = dir.path().join("ball.stl");
    let o = futurist(&[
        "sculpt",
        input.to_str().unwrap(),
        "-o",
        stl.to_str().unwrap(),
        "--count",
        "3",
        "--resolution",
        "120",
        "--pieces",
    ]);
    assert!(o.status.success());
    let o = futurist(&["check", stl.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["mesh"]["bodies"], 3);
    assert_eq!(r["mesh"]["boundary_edges"], 0);
    // Drop one facet: open, and exit 1.
    let mut bytes = std::fs::read(&stl).unwrap();
    let n = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) - 1;
    bytes[80..84].copy_from_slice(&n.to_le_bytes());
    bytes.truncate(84 + 50 * n as usize);
    let open = dir.path().join("open.stl");
    std::fs::write(&open, &bytes).unwrap();
    let o = futurist(&["check", open.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("NOT printable"));
}

/// Edits of the JSON that the gltf crate would index unchecked (a panic,
/// exit 101, without futurist's own checks): each is one line naming the
/// field and its value.
#[test]
fn indices_and_enums_the_gltf_crate_would_follow_are_checked_first() {
    let dir = tempfile::tempdir().unwrap();
    let good = ball_glb();
    let (json, _) = split_glb(&good);
    let accessors = json["accessors"].as_array().unwrap().len();
    let nodes = json["nodes"].as_array().unwrap().len();
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let mut cases: Vec<(String, Edit, String)> = vec![
        (
            "no-accessors".into(),
            Box::new(|j| {
                j.as_object_mut().unwrap().remove("accessors");
            }),
            "but the file has no accessors".into(),
        ),
        (
            "position-n".into(),
            Box::new(move |j| {
                j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] =
                    serde_json::json!(accessors)
            }),
            format!("attributes.POSITION is {accessors}, but there are only {accessors} accessors"),
        ),
        (
            "channel-node".into(),
            Box::new(move |j| {
                j["animations"][0]["channels"][0]["target"]["node"] = serde_json::json!(nodes)
            }),
            format!("animations[0].channels[0].target.node is {nodes}"),
        ),
        (
            "scene-2^32".into(),
            Box::new(|j| j["scene"] = serde_json::json!(1u64 << 32)),
            "scene is 4294967296, beyond the largest glTF index".into(),
        ),
        (
            "children-2^32".into(),
            Box::new(|j| j["nodes"][0]["children"] = serde_json::json!([(1u64 << 32) + 3])),
            "nodes[0].children[0] is 4294967299".into(),
        ),
        (
            "mesh-negative".into(),
            Box::new(|j| j["nodes"][0]["mesh"] = serde_json::json!(-1)),
            "nodes[0].mesh must be an index (a whole number from 0), got -1".into(),
        ),
        (
            "view-string".into(),
            Box::new(|j| j["accessors"][0]["bufferView"] = serde_json::json!("0")),
            "accessors[0].bufferView must be an index".into(),
        ),
        (
            "nodes-object".into(),
            Box::new(|j| j["nodes"] = serde_json::json!({})),
            "nodes must be an array".into(),
        ),
        (
            "sampler".into(),
            Box::new(|j| j["animations"][0]["channels"][0]["sampler"] = serde_json::json!(7)),
            "animations[0].channels[0].sampler is 7".into(),
        ),
        (
            "interpolation".into(),
            Box::new(|j| {
                j["animations"][0]["samplers"][0]["interpolation"] = serde_json::json!("SMOOTH")
            }),
            "interpolation is \"SMOOTH\"".into(),
        ),
    ];
    cases.push((
        "zeros-1e9".into(),
        Box::new(|j| {
            let a = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
                .as_u64()
                .unwrap() as usize;
            let i = j["meshes"][0]["primitives"][0]["indices"].as_u64().unwrap() as usize;
            let indices = serde_json::json!({
                "bufferView": j["accessors"][i]["bufferView"],
                "componentType": j["accessors"][i]["componentType"],
            });
            let acc = j["accessors"][a].as_object_mut().unwrap();
            let view = acc.remove("bufferView").unwrap();
            acc.remove("byteOffset");
            acc.insert("count".into(), serde_json::json!(1_000_000_000u64));
            // A billion zeros, one of them replaced: valid glTF, 12 GB.
            acc.insert(
                "sparse".into(),
                serde_json::json!({"count": 1, "indices": indices, "values": {"bufferView": view}}),
            );
        }),
        "has no bufferView and declares 1000000000 elements".into(),
    ));
    for (t, name) in [(5120, "I8"), (5122, "I16"), (5126, "F32")] {
        cases.push((
            format!("indices-{name}"),
            Box::new(move |j| j["accessors"][1]["componentType"] = serde_json::json!(t)),
            format!("accessor 1: indices must be unsigned integer scalars, not {name} Scalar"),
        ));
    }
    for path in ["position", "", "foo", "pointer"] {
        cases.push((
            format!("path-{path}"),
            Box::new(move |j| {
                j["animations"][0]["channels"][0]["target"]["path"] = serde_json::json!(path)
            }),
            format!("animations[0].channels[0].target.path is \"{path}\""),
        ));
    }
    for (name, edit, needle) in &cases {
        let p = dir.path().join(format!("{name}.glb"));
        std::fs::write(&p, edit_json(&good, edit)).unwrap();
        fails(dir.path(), &p, &[], needle);
        let o = futurist(&["inspect", p.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{name}: {err}");
        assert!(
            err.contains(needle.as_str()),
            "{name}: {needle:?} not in {err}"
        );
        assert_eq!(err.matches("invalid glTF").count(), 1, "{name}: {err}");
    }
}

/// The GLB container's lengths and chunks are checked before anything is parsed.
#[test]
fn glb_containers_that_lie_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let good = ball_glb();
    let with = |at: usize, v: &[u8]| {
        let mut b = good.clone();
        b[at..at + v.len()].copy_from_slice(v);
        b
    };
    let len = good.len() as u32;
    let json_len = u32::from_le_bytes(good[12..16].try_into().unwrap());
    let mut extra = good.clone();
    extra.extend_from_slice(&[0; 8]);
    let cases: Vec<(&str, Vec<u8>, String)> = vec![
        (
            "small",
            with(8, &(len - 4).to_le_bytes()),
            format!(
                "GLB header declares {} bytes but the file has {len}",
                len - 4
            ),
        ),
        (
            "tiny",
            with(8, &4u32.to_le_bytes()),
            "GLB header declares 4 bytes".into(),
        ),
        (
            "large",
            with(8, &(len + 4).to_le_bytes()),
            format!(
                "truncated GLB: header declares {} bytes, file has {len}",
                len + 4
            ),
        ),
        ("trailing", extra, "bytes after the end".into()),
        (
            "version",
            with(4, &1u32.to_le_bytes()),
            "GLB version 1".into(),
        ),
        (
            "first-chunk",
            with(16, b"BIN\0"),
            "first chunk is BIN, it must be JSON".into(),
        ),
        (
            "json-length",
            with(12, &(json_len + 4).to_le_bytes()),
            "GLB chunk 1 (of unknown type".into(),
        ),
        (
            "json-overlong",
            with(12, &(len).to_le_bytes()),
            format!("GLB chunk 0 (JSON) declares {len} bytes"),
        ),
        (
            "header",
            good[..10].to_vec(),
            "the header alone needs 12".into(),
        ),
        (
            "second-chunk",
            with(20 + json_len as usize + 4, b"JSON"),
            "GLB chunk 1 is a second JSON chunk".into(),
        ),
    ];
    for (name, bytes, needle) in &cases {
        let p = dir.path().join(format!("{name}.glb"));
        std::fs::write(&p, bytes).unwrap();
        fails(dir.path(), &p, &[], needle);
    }
}

/// A file that is not glTF says what it looks like, not "JSON error at line 1".
#[test]
fn files_that_are_not_gltf_say_what_they_look_like() {
    let dir = tempfile::tempdir().unwrap();
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&1u32.to_le_bytes());
    stl.extend_from_slice(&[0; 50]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend_from_slice(&[0; 64]);
    let mut magic = ball_glb();
    magic[3] = b'X';
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "png.glb",
            png,
            "not a glTF or GLB file (it starts like a PNG image)",
        ),
        (
            "stl.glb",
            stl,
            "(it looks like a binary STL: use `futurist check`)",
        ),
        (
            "ascii.gltf",
            b"solid x\nfacet normal 0 0 1\nendsolid x\n".to_vec(),
            "it looks like an ASCII STL",
        ),
        (
            "magic.glb",
            magic,
            "a GLB starts with \"glTF\"; this file starts with bytes 67 6c 54 58",
        ),
        (
            "random.glb",
            vec![0xC8, 0x03, 0x99, 0x41, 0x00, 0xFE],
            "starts with bytes c8 03 99 41",
        ),
        ("empty.gltf", Vec::new(), "the file is empty"),
        (
            "obj.gltf",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
            "an OBJ mesh",
        ),
        ("json.gltf", b"{\"asset\": ".to_vec(), "invalid glTF: "),
        ("array.gltf", b"[1, 2]".to_vec(), "not a glTF or GLB file"),
    ];
    for (name, bytes, needle) in &cases {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        fails(dir.path(), &p, &[], needle);
    }
}

/// `futurist check FILE`: one line on stderr, exit 1, nothing on stdout.
fn check_fails(path: &Path, needle: &str) {
    let o = futurist(&["check", path.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{path:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{path:?}: {err}");
    assert!(err.starts_with("futurist: error: "), "{err}");
    assert!(err.contains(needle), "{path:?}: {needle:?} not in {err}");
    assert!(o.stdout.is_empty(), "{path:?}: stdout {:?}", o.stdout);
}

#[test]
fn mesh_readers_refuse_unknown_ply_formats_and_non_finite_vertices() {
    use futurist::mesh::TriMesh;
    use futurist::mesh::formats::MeshFormat;
    let dir = tempfile::tempdir().unwrap();
    let cube = TriMesh::cuboid([0.0; 3], [10.0; 3]);
    let ply = MeshFormat::Ply.bytes(&cube);
    let header_end = ply.windows(11).position(|w| w == b"end_header\n").unwrap();
    let header = String::from_utf8(ply[..header_end].to_vec()).unwrap();
    for (format, needle) in [
        (
            "binary_middle_endian",
            "PLY format binary_middle_endian is not supported",
        ),
        (
            "binary_big_endian",
            "PLY format binary_big_endian is not supported",
        ),
        ("utf16", "PLY format utf16 is not supported"),
    ] {
        let mut bytes = header.replace("binary_little_endian", format).into_bytes();
        bytes.extend_from_slice(&ply[header_end..]);
        let p = dir.path().join(format!("{format}.ply"));
        std::fs::write(&p, bytes).unwrap();
        check_fails(&p, needle);
    }
    let mut bytes = header
        .replace("format binary_little_endian 1.0\n", "")
        .into_bytes();
    bytes.extend_from_slice(&ply[header_end..]);
    let p = dir.path().join("no-format.ply");
    std::fs::write(&p, bytes).unwrap();
    check_fails(&p, "PLY header has no format line");

    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut m = cube.clone();
        m.positions[3][1] = bad;
        for (ext, format, needle) in [
            ("stl", MeshFormat::Stl, "facet "),
            (
                "obj",
                MeshFormat::Obj,
                "vertex 4 (counting from 1, as OBJ faces do)",
            ),
            ("ply", MeshFormat::Ply, "vertex 3 (counting from 0"),
            ("3mf", MeshFormat::ThreeMf, "vertex 3 (counting from 0"),
        ] {
            let p = dir.path().join(format!("bad.{ext}"));
            std::fs::write(&p, format.bytes(&m)).unwrap();
            check_fails(&p, needle);
            check_fails(&p, "is not a finite number");
        }
        let ascii = format!(
            "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 {bad} 0\nendloop\nendfacet\nendsolid x\n"
        );
        let p = dir.path().join("ascii.stl");
        std::fs::write(&p, ascii).unwrap();
        check_fails(
            &p,
            "facet 1 corner 3 has a coordinate that is not a finite number",
        );
    }
}

/// What glTF allows is not refused: `extras` may hold any JSON value
/// (arrays, numbers, strings), on the root and on any object.
#[test]
fn extras_of_any_json_type_are_accepted() {
    let good = ball_glb();
    let odd = edit_json(&good, |j| {
        j["extras"] = serde_json::json!([1, 2]);
        j["nodes"][0]["extras"] = serde_json::json!(3);
        j["meshes"][0]["extras"] = serde_json::json!("a note");
        j["accessors"][0]["extras"] = serde_json::json!([{"k": null}]);
        j["asset"]["extras"] = serde_json::json!(true);
    });
    let scene = futurist::scene::load_slice(&odd, None).unwrap();
    let plain = futurist::scene::load_slice(&good, None).unwrap();
    assert_eq!(scene.parts.len(), plain.parts.len());
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("extras.glb");
    std::fs::write(&p, &odd).unwrap();
    let o = futurist(&["inspect", p.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Names in a file and file names on the command line cannot drive the
/// terminal: control characters come out escaped, in every line futurist
/// prints (summary, warnings, errors), and a long name is cut short.
#[test]
fn control_characters_in_names_are_escaped_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let evil = "\u{1b}[31mred\u{7}\r\nforged line";
    let bytes = edit_json(&ball_glb(), |j| {
        j["nodes"][0]["name"] = evil.into();
        j["animations"][0]["name"] = format!("{evil}{}", "x".repeat(500)).into();
    });
    let input = dir.path().join("names.glb");
    std::fs::write(&input, bytes).unwrap();
    let out = futurist(&["inspect", input.to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!text.contains('\u{1b}') && !text.contains('\u{7}') && !text.contains('\r'));
    assert!(
        text.contains("\\u{1b}[31mred\\u{7}\\r\\nforged line"),
        "{text}"
    );
    assert!(
        text.contains('…') && !text.contains(&"x".repeat(200)),
        "{text}"
    );
    // An error naming such a file: one line, escaped.
    let missing = dir.path().join("\u{1b}]0;title\u{7}.glb");
    let out = futurist(&["inspect", missing.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        !err.contains('\u{1b}') && err.trim().lines().count() == 1,
        "{err:?}"
    );
    assert!(err.contains("\\u{1b}]0;title\\u{7}"), "{err}");
}

// ---- Limits, bounded time and memory (#17) ----

use std::process::{Command, Output};
use std::time::{Duration, Instant};

use futurist::synth::{Object, Shape};
use serde_json::json;

/// Runs futurist with `env` added, under an address-space cap of `mb` MB
/// (an input that made it allocate gigabytes would abort, not exit 1).
fn run_capped(args: &[&str], env: &[(&str, &str)], mb: u64) -> (Output, Duration) {
    use std::os::unix::process::CommandExt;
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_futurist"));
    cmd.args(args).envs(env.iter().copied());
    let bytes = mb << 20;
    // SAFETY: setrlimit is async-signal-safe; nothing else runs in the child.
    unsafe {
        cmd.pre_exec(move || {
            let l = libc::rlimit {
                rlim_cur: bytes,
                rlim_max: bytes,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &l) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let t = Instant::now();
    let o = cmd.output().expect("run futurist");
    (o, t.elapsed())
}

/// Exit 1 and one error line holding every needle.
fn refused(o: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "stderr {err}");
    assert_eq!(err.lines().count(), 1, "one line expected: {err}");
    assert!(err.starts_with("futurist: error: "), "{err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in {err}");
    }
}

/// A GLB with one 10 cm box (no animation), as JSON and BIN to edit.
fn box_parts() -> (serde_json::Value, Vec<u8>) {
    let glb = glb(&[Object {
        name: "box".into(),
        shape: Shape::cuboid([0.05; 3]),
        translation: [0.0; 3],
        track: None,
    }]);
    let (mut json, bin) = split_glb(&glb);
    json.as_object_mut().unwrap().remove("animations");
    (json, bin)
}

/// `n` nodes in one chain from node 0, the box on the last.
fn chain(n: usize) -> Vec<u8> {
    let (mut json, bin) = box_parts();
    let nodes: Vec<_> = (0..n)
        .map(|i| {
            if i + 1 < n {
                json!({ "children": [i + 1] })
            } else {
                json!({ "mesh": 0 })
            }
        })
        .collect();
    json["nodes"] = json!(nodes);
    json["scenes"] = json!([{ "nodes": [0] }]);
    json["scene"] = json!(0);
    pack_glb(&json, &bin)
}

#[test]
fn deep_node_chains_load_in_linear_time_and_depth_is_limited() {
    let dir = tempfile::tempdir().unwrap();
    let deep = dir.path().join("deep.glb");
    std::fs::write(&deep, chain(100_000)).unwrap();
    // A walk to the root from every node would be quadratic; each node's
    // depth is found once, from its nearest known ancestor.
    let (o, took) = run_capped(&["inspect", deep.to_str().unwrap()], &[], 2048);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        took < Duration::from_secs(10),
        "100 000-deep chain took {took:?}"
    );
    let deeper = dir.path().join("deeper.glb");
    std::fs::write(&deeper, chain(100_001)).unwrap();
    let (o, _) = run_capped(&["inspect", deeper.to_str().unwrap()], &[], 2048);
    refused(
        &o,
        &[
            "100001 levels deep",
            "the limit is 100000 levels",
            "FUTURIST_MAX_DEPTH=N",
        ],
    );
    let (o, _) = run_capped(
        &["inspect", deep.to_str().unwrap()],
        &[("FUTURIST_MAX_NODES", "50000")],
        2048,
    );
    refused(
        &o,
        &["100000 nodes; the limit is 50000", "FUTURIST_MAX_NODES=N"],
    );
    // The same limits through the library.
    let limits = futurist::limits::Limits {
        depth: 10,
        ..Default::default()
    };
    assert!(futurist::scene::load_slice_with(&chain(10), None, &limits).is_ok());
    let e = futurist::scene::load_slice_with(&chain(11), None, &limits).unwrap_err();
    assert!(e.to_string().contains("FUTURIST_MAX_DEPTH"), "{e}");
}

#[test]
fn many_parts_are_posed_once_per_time() {
    let (mut json, bin) = box_parts();
    let n = 20_000;
    let nodes: Vec<_> = (0..n)
        .map(|i| json!({ "mesh": 0, "translation": [(i % 150) as f32 * 0.2, 0.0, (i / 150) as f32 * 0.2] }))
        .collect();
    json["nodes"] = json!(nodes);
    json["scenes"] = json!([{ "nodes": (0..n).collect::<Vec<_>>() }]);
    let scene = futurist::scene::load_slice(&pack_glb(&json, &bin), None).unwrap();
    assert_eq!(scene.parts.len(), n);
    let wanted: Vec<(usize, f32)> = (0..24)
        .flat_map(|k| (0..n).map(move |p| (p, k as f32 / 24.0)))
        .collect();
    // One whole-scene pose per stamp would be 480 000 poses of 20 000
    // nodes; posed_many poses each distinct time once.
    let t = Instant::now();
    let posed = scene.posed_many(None, &wanted);
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
    for k in [0, 7, 123_456, wanted.len() - 1] {
        let (part, time) = wanted[k];
        assert_eq!(posed[k], scene.posed_points(part, &scene.pose(None, time)));
    }
}

#[test]
fn limits_are_named_and_raised_by_their_settings() {
    let dir = tempfile::tempdir().unwrap();
    let ball = dir.path().join("ball.glb");
    std::fs::write(&ball, ball_glb()).unwrap();
    let b = ball.to_str().unwrap();
    let cases: [(&str, &str, &[&str]); 4] = [
        (
            "FUTURIST_MAX_TRIANGLES",
            "1000",
            &[
                "triangles in the scene's parts",
                "the limit is 1000",
                "FUTURIST_MAX_TRIANGLES=N",
            ],
        ),
        (
            "FUTURIST_MAX_KEYFRAMES",
            "1",
            &["2 keyframes", "the limit is 1 ", "FUTURIST_MAX_KEYFRAMES=N"],
        ),
        (
            "FUTURIST_MAX_INPUT_MB",
            "0",
            &[
                "ball.glb is 1 MB; the limit is 0 MB per input file",
                "FUTURIST_MAX_INPUT_MB=N",
            ],
        ),
        (
            "FUTURIST_MAX_NODES",
            "lots",
            &["FUTURIST_MAX_NODES must be a whole number, got \"lots\""],
        ),
    ];
    for (var, value, needles) in cases {
        for cmd in ["inspect", "sculpt"] {
            let out = dir.path().join("out.stl");
            let (o, _) = run_capped(
                &[cmd, b, "-o", out.to_str().unwrap()][..if cmd == "inspect" { 2 } else { 4 }],
                &[(var, value)],
                4096,
            );
            refused(&o, needles);
            assert!(!out.exists(), "{var}: output written");
        }
    }
    // Raised, the same file goes through.
    let (o, _) = run_capped(&["inspect", b], &[("FUTURIST_MAX_TRIANGLES", "6000")], 4096);
    assert_eq!(o.status.code(), Some(0));
    // A .gltf and its external buffers count together: two 1 MB buffers
    // (the same file twice) pass a 2 MB limit at the second.
    let (mut json, bin) = box_parts();
    std::fs::write(dir.path().join("box.bin"), &bin).unwrap();
    std::fs::write(dir.path().join("pad.bin"), vec![0u8; 1 << 20]).unwrap();
    json["buffers"] = json!([
        { "uri": "box.bin", "byteLength": bin.len() },
        { "uri": "pad.bin", "byteLength": 1 << 20 },
        { "uri": "pad.bin", "byteLength": 1 << 20 }
    ]);
    let gltf = dir.path().join("split.gltf");
    std::fs::write(&gltf, serde_json::to_vec(&json).unwrap()).unwrap();
    let g = gltf.to_str().unwrap();
    let (o, _) = run_capped(&["inspect", g], &[("FUTURIST_MAX_INPUT_MB", "3")], 4096);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let (o, _) = run_capped(&["inspect", g], &[("FUTURIST_MAX_INPUT_MB", "2")], 4096);
    refused(
        &o,
        &[
            "buffer 2 (",
            "pad.bin) takes the file and its buffers past 2 MB",
            "the limit is 2 MB for a file and its buffers together",
            "FUTURIST_MAX_INPUT_MB=N",
        ],
    );
    // Mesh files too.
    let stl = dir.path().join("ball.stl");
    let mesh = futurist::mesh::TriMesh {
        positions: Shape::icosphere(10.0, 2).positions,
        triangles: Shape::icosphere(10.0, 2)
            .indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
    };
    std::fs::write(&stl, futurist::mesh::formats::MeshFormat::Stl.bytes(&mesh)).unwrap();
    let (o, _) = run_capped(
        &["check", stl.to_str().unwrap()],
        &[("FUTURIST_MAX_TRIANGLES", "100")],
        4096,
    );
    refused(
        &o,
        &[
            "320 triangles; the limit is 100",
            "FUTURIST_MAX_TRIANGLES=N",
        ],
    );
}

#[test]
fn endless_and_unbacked_inputs_are_refused_in_bounded_memory() {
    // /dev/zero has no end: it grew to 10 GB before; now its first bytes are enough.
    let (o, took) = run_capped(&["inspect", "/dev/zero"], &[], 1024);
    refused(
        &o,
        &["not a glTF or GLB file", "starts with bytes 00 00 00 00"],
    );
    assert!(took < Duration::from_secs(10), "{took:?}");
    // A sparse POSITION accessor of a billion zeros no byte of the file
    // backs: 12 GB if it were filled.
    let dir = tempfile::tempdir().unwrap();
    let (mut json, bin) = box_parts();
    json["accessors"][0] = json!({
        "componentType": 5126, "count": 1_000_000_000u64, "type": "VEC3",
        "min": [0, 0, 0], "max": [1, 1, 1],
        "sparse": { "count": 1, "indices": { "bufferView": 1, "componentType": 5125 },
                    "values": { "bufferView": 0 } }
    });
    let p = dir.path().join("sparse.glb");
    std::fs::write(&p, pack_glb(&json, &bin)).unwrap();
    let out = dir.path().join("x.stl");
    let (o, _) = run_capped(
        &["sculpt", p.to_str().unwrap(), "-o", out.to_str().unwrap()],
        &[],
        1024,
    );
    refused(&o, &["declares 1000000000 elements", "at most 16777216"]);
    assert!(!out.exists());
}

/// A ZIP archive of deflated `(name, data, declared size)` entries, the
/// declared uncompressed size written as given (so it can lie), the CRC-32
/// that of the data.
fn zip_with(entries: &[(&str, Vec<u8>, u32)]) -> Vec<u8> {
    let (mut out, mut central) = (Vec::new(), Vec::new());
    let u16s = |v: &mut Vec<u8>, xs: &[u16]| xs.iter().for_each(|x| v.extend(x.to_le_bytes()));
    let u32s = |v: &mut Vec<u8>, xs: &[u32]| xs.iter().for_each(|x| v.extend(x.to_le_bytes()));
    for (name, data, size) in entries {
        let packed = miniz_oxide::deflate::compress_to_vec(data, 1);
        let mut crc = flate2::Crc::new();
        crc.update(data);
        let (at, n) = (out.len() as u32, name.len() as u16);
        u32s(&mut out, &[0x0403_4b50]);
        u16s(&mut out, &[20, 0, 8, 0, 0]);
        u32s(&mut out, &[crc.sum(), packed.len() as u32, *size]);
        u16s(&mut out, &[n, 0]);
        out.extend(name.as_bytes());
        out.extend(&packed);
        u32s(&mut central, &[0x0201_4b50]);
        u16s(&mut central, &[20, 20, 0, 8, 0, 0]);
        u32s(&mut central, &[crc.sum(), packed.len() as u32, *size]);
        u16s(&mut central, &[n, 0, 0, 0, 0]);
        u32s(&mut central, &[0, at]);
        central.extend(name.as_bytes());
    }
    let (cd_at, cd_len, k) = (out.len() as u32, central.len() as u32, entries.len() as u16);
    out.extend(&central);
    u32s(&mut out, &[0x0605_4b50]);
    u16s(&mut out, &[0, 0, k, k]);
    u32s(&mut out, &[cd_len, cd_at]);
    u16s(&mut out, &[0]);
    out
}

/// A 3MF model of a 10 mm cube with `pad` bytes of whitespace inside.
fn cube_model(pad: usize) -> Vec<u8> {
    let cube = Shape::cuboid([5.0; 3]);
    let mut xml = String::from(
        "<?xml version=\"1.0\"?><model unit=\"millimeter\"><resources><object id=\"1\"><mesh><vertices>",
    );
    for p in &cube.positions {
        xml += &format!("<vertex x=\"{}\" y=\"{}\" z=\"{}\"/>", p[0], p[1], p[2]);
    }
    xml += "</vertices><triangles>";
    xml += &" ".repeat(pad);
    for t in cube.indices.chunks_exact(3) {
        xml += &format!(
            "<triangle v1=\"{}\" v2=\"{}\" v3=\"{}\"/>",
            t[0], t[1], t[2]
        );
    }
    xml += "</triangles></mesh></object></resources><build><item objectid=\"1\"/></build></model>";
    xml.into_bytes()
}

#[test]
fn zip_bombs_are_refused_before_inflating() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, entries: &[(&str, Vec<u8>, u32)]| {
        let p = dir.path().join(name);
        std::fs::write(&p, zip_with(entries)).unwrap();
        p
    };
    let good = cube_model(0);
    let n = good.len() as u32;
    let ok = write("ok.3mf", &[("3D/3dmodel.model", good.clone(), n)]);
    let (o, _) = run_capped(&["check", ok.to_str().unwrap()], &[], 1024);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // 64 MB of whitespace in a small archive, over a 16 MB limit: refused
    // from the directory, before inflating.
    let bomb = cube_model(64 << 20);
    let size = bomb.len() as u32;
    let big = write("bomb.3mf", &[("3D/3dmodel.model", bomb, size)]);
    assert!(std::fs::metadata(&big).unwrap().len() < 1 << 20);
    let (o, _) = run_capped(
        &["check", big.to_str().unwrap()],
        &[("FUTURIST_MAX_INFLATED_MB", "16")],
        1024,
    );
    refused(
        &o,
        &[
            "3D/3dmodel.model inflates to 65 MB; the limit is 16 MB per archive",
            "FUTURIST_MAX_INFLATED_MB=N",
        ],
    );
    // A directory that understates the size: inflating stops at it.
    let liar = write("liar.3mf", &[("3D/3dmodel.model", cube_model(64 << 20), n)]);
    let (o, _) = run_capped(&["check", liar.to_str().unwrap()], &[], 1024);
    refused(
        &o,
        &[&format!(
            "inflates past the {n} bytes its ZIP directory declares"
        )],
    );
    // ... or overstates it.
    let short = write("short.3mf", &[("3D/3dmodel.model", good, n + 1)]);
    let (o, _) = run_capped(&["check", short.to_str().unwrap()], &[], 1024);
    refused(
        &o,
        &[&format!(
            "holds {n} bytes, its ZIP directory declares {}",
            n + 1
        )],
    );
}

#[test]
fn duplicate_and_crowded_triangles_are_checked_in_bounded_time() {
    use futurist::mesh::TriMesh;
    use futurist::mesh::intersect::{pair_budget, self_intersections_within};
    // 300 000 copies of one triangle: repeats are tested once, so there is
    // no candidate pair at all (testing them all would be 4.5 * 10^10).
    let dup = TriMesh {
        positions: vec![[0.0; 3], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0]],
        triangles: vec![[0, 1, 2]; 300_000],
    };
    assert_eq!(self_intersections_within(&dup, 1000, 0), Some(0));
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("dup.stl");
    std::fs::write(&stl, futurist::mesh::formats::MeshFormat::Stl.bytes(&dup)).unwrap();
    let (o, took) = run_capped(&["check", stl.to_str().unwrap()], &[], 2048);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("NOT printable"));
    assert!(took < Duration::from_secs(10), "{took:?}");
    // 20 000 distinct slivers crowded into one cell (a far triangle makes
    // the grid coarse): 2 * 10^8 pairs, refused before any is tested.
    let mut crowded = TriMesh {
        positions: vec![[1000.0, 0.0, 0.0], [1001.0, 0.0, 0.0], [1000.0, 1.0, 0.0]],
        triangles: vec![[0, 1, 2]],
    };
    for i in 0..20_000u32 {
        let x = i as f32 * 1e-4;
        crowded
            .positions
            .extend([[x, 0.0, 0.0], [x, 1e-3, 0.0], [x, 0.0, 1e-3]]);
        crowded.triangles.push([3 * i + 3, 3 * i + 4, 3 * i + 5]);
    }
    let t = Instant::now();
    let budget = pair_budget(crowded.triangles.len());
    assert_eq!(self_intersections_within(&crowded, 1000, budget), None);
    assert!(t.elapsed() < Duration::from_secs(10));
    let report = futurist::print::print_check(
        &crowded,
        &futurist::print::PrintSettings {
            min_wall: 0.0,
            bed: None,
            probe_voxel: None,
        },
        &futurist::progress::Progress::default(),
    )
    .unwrap();
    assert!(
        report
            .problems
            .iter()
            .any(|p| p.contains("too crowded to test for crossings")),
        "{:?}",
        report.problems
    );
}

#[test]
fn unaligned_glb_chunks_are_read_with_a_warning() {
    // The specification asks for 4-byte aligned chunks and lets readers
    // refuse others; futurist reads them (it copies every value it reads)
    // and says so.
    let (json, bin) = box_parts();
    let mut text = serde_json::to_vec(&json).unwrap();
    if text.len() % 4 == 0 {
        text.push(b' ');
    }
    let mut body = Vec::new();
    body.extend((text.len() as u32).to_le_bytes());
    body.extend(b"JSON");
    body.extend(&text);
    body.extend((bin.len() as u32).to_le_bytes());
    body.extend(b"BIN\0");
    body.extend(&bin);
    let mut file = b"glTF".to_vec();
    file.extend(2u32.to_le_bytes());
    file.extend((12 + body.len() as u32).to_le_bytes());
    file.extend(body);
    let scene = futurist::scene::load_slice(&file, None).unwrap();
    assert_eq!(scene.parts.len(), 1);
    let note = format!(
        "GLB chunk 0 (JSON) is {} bytes, not a multiple of 4 as the GLB specification requires; read anyway",
        text.len()
    );
    assert_eq!(scene.warnings, vec![note]);
}

#[test]
fn sculptures_of_no_size_are_refused_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    // A node scaled to 0: every posed point at one place.
    let (mut json, bin) = box_parts();
    json["nodes"][0]["scale"] = json!([0.0, 0.0, 0.0]);
    let p = dir.path().join("scale0.glb");
    std::fs::write(&p, pack_glb(&json, &bin)).unwrap();
    fails(dir.path(), &p, &[], "every posed point is at one place");
    // Morph weights of 1e38 on a target that moves every vertex by 1 m.
    let (mut json, mut bin) = box_parts();
    let at = bin.len();
    let deltas: Vec<u8> = (0..8)
        .flat_map(|_| [1f32, 1.0, 1.0])
        .flat_map(f32::to_le_bytes)
        .collect();
    bin.extend(&deltas);
    json["buffers"][0]["byteLength"] = json!(bin.len());
    let views = json["bufferViews"].as_array().unwrap().len();
    json["bufferViews"]
        .as_array_mut()
        .unwrap()
        .push(json!({ "buffer": 0, "byteOffset": at, "byteLength": deltas.len() }));
    let accessors = json["accessors"].as_array().unwrap().len();
    json["accessors"].as_array_mut().unwrap().push(json!({
        "bufferView": views, "componentType": 5126, "count": 8, "type": "VEC3",
        "min": [1, 1, 1], "max": [1, 1, 1]
    }));
    json["meshes"][0]["primitives"][0]["targets"] = json!([{ "POSITION": accessors }]);
    json["meshes"][0]["weights"] = json!([1e38]);
    let p = dir.path().join("morph.glb");
    std::fs::write(&p, pack_glb(&json, &bin)).unwrap();
    fails(dir.path(), &p, &[], "every posed point is at one place");
}
