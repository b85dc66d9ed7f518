//! The example program and `futurist demo` run and write printable sculptures.

mod common;

use std::path::PathBuf;
use std::process::Command;

use common::*;

fn example_binary(name: &str) -> PathBuf {
    // target/<profile>/deps/<this test> -> target/<profile>/examples/<name>
    let exe = std::env::current_exe().unwrap();
    exe.parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("examples")
        .join(name)
}

#[test]
fn library_example_writes_a_printable_sculpture() {
    let bin = example_binary("sculpt_walk");
    if !bin.exists() {
        // `cargo test` builds examples; a filtered run (`--test x`) does not.
        let release = bin.components().any(|c| c.as_os_str() == "release");
        let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
        cmd.args(["build", "--example", "sculpt_walk"])
            .current_dir(env!("CARGO_MANIFEST_DIR"));
        if release {
            cmd.arg("--release");
        }
        assert!(
            cmd.status().unwrap().success(),
            "could not build the example"
        );
    }
    assert!(bin.exists(), "{bin:?} missing");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("walk.stl");
    let o = Command::new(&bin).arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = futurist(&["check", out.to_str().unwrap(), "--json"]);
    assert_eq!(r.status.code(), Some(0));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let height =
        j["mesh"]["bbox_max"][2].as_f64().unwrap() - j["mesh"]["bbox_min"][2].as_f64().unwrap();
    assert!((height - 80.0).abs() < 1.0, "height {height}");
}

#[test]
fn demo_writes_printable_sculptures_and_previews() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = futurist(&["demo", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let mut stls = 0;
    for entry in std::fs::read_dir(&out).unwrap() {
        let p = entry.unwrap().path();
        match p.extension().and_then(|e| e.to_str()) {
            Some("stl" | "3mf") => {
                stls += 1;
                let r = futurist(&["check", p.to_str().unwrap()]);
                assert_eq!(
                    r.status.code(),
                    Some(0),
                    "{p:?}: {}",
                    String::from_utf8_lossy(&r.stdout)
                );
                assert!(p.with_extension("png").exists(), "no preview for {p:?}");
                assert!(stdout.contains(p.file_name().unwrap().to_str().unwrap()));
            }
            Some("png") => {
                // A real picture: PNG signature, and not blank.
                let bytes = std::fs::read(&p).unwrap();
                assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
                let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
                let mut reader = decoder.read_info().unwrap();
                let mut buf = vec![0; reader.output_buffer_size().unwrap()];
                reader.next_frame(&mut buf).unwrap();
                let distinct: std::collections::HashSet<&[u8]> = buf.chunks_exact(3).collect();
                assert!(distinct.len() > 100, "{p:?} looks blank");
            }
            _ => panic!("unexpected file {p:?}"),
        }
    }
    assert!(stls >= 3);
}

#[test]
fn preview_shows_the_object() {
    use futurist::render::{View, render};
    use futurist::sculpt::{Settings, sculpt};
    use futurist::synth::glb;
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(0.1, &[(0.0, [0.0; 3]), (1.0, [0.0; 3])])]),
        None,
    )
    .unwrap();
    let s = sculpt(
        &scene,
        &Settings::default(),
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let img = render(
        &s.mesh,
        &View {
            pixels: 200,
            ..View::default()
        },
    )
    .unwrap();
    // A ball filling a 2.3-radius frame covers pi/2.3^2/... about 15% of the picture.
    let c = img.coverage();
    assert!((0.10..0.25).contains(&c), "coverage {c}");
}
