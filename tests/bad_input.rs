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
            "draco.glb",
            edit_json(&good, |j| {
                j["extensionsUsed"] = serde_json::json!(["KHR_draco_mesh_compression"]);
                j["extensionsRequired"] = serde_json::json!(["KHR_draco_mesh_compression"]);
            }),
            "KHR_draco_mesh_compression",
        ),
        (
            "garbage.glb",
            b"this is not a glTF file at all".to_vec(),
            "invalid glTF",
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
