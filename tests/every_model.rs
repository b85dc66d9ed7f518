//! Printable by construction: every bundled model with every technique at
//! default settings is written, printable, free of dust, one piece (the
//! default bridging), and its body and cavity counts equal an independent
//! count of the written file's shells. A job that is several bodies before
//! joining runs again with `--pieces` (`bridge: None`): it writes exactly
//! those bodies, as many as [`PIECES`] says.
//! The model × technique matrix runs at a coarser resolution to keep the suite short; a few
//! jobs run at full default resolution.
//!
//! The matrix is also the golden test: the SHA-256 of every job's STL bytes
//! and of its JSON report less its timings (or, for a refusal, of the
//! error's words), and of the `--pieces` STL where it differs, must equal
//! `tests/golden/every_model.sha256`, one line per job and file, `model
//! technique what sha256`, sorted. It is checked on the
//! supported build only (x86-64 with the `x86-64-v2` features of
//! `.cargo/config.toml`, OpenVDB 10.0.x), and skipped with its reason
//! elsewhere. When output is meant to change, regenerate the file with
//! `FUTURIST_BLESS=1 cargo test --release --test every_model`.

mod common;

use common::*;
use futurist::sculpt::{Detail, Settings, sculpt};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;

const MODELS: [&str; 12] = [
    "AnimatedMorphCube/AnimatedMorphCube.glb",
    "BoxAnimated/BoxAnimated.glb",
    "CesiumMan/CesiumMan.glb",
    "Fox/Fox.glb",
    "InterpolationTest/InterpolationTest.glb",
    "KayKit_Knight/Knight.glb",
    "MorphStressTest/MorphStressTest.gltf",
    "RecursiveSkeletons/RecursiveSkeletons.glb",
    "RiggedFigure/RiggedFigure.glb",
    "RiggedSimple/RiggedSimple.glb",
    "RobotExpressive/RobotExpressive.glb",
    "SimpleSkin/SimpleSkin.gltf",
];

/// The techniques as the issues name them: temporal `--count 8`, spatial
/// `--parts joints`, exploded `--copies 3`, elastic, the sweep; all else
/// default.
fn techniques() -> Vec<(&'static str, Settings)> {
    every_technique(8, &Settings::default())
}

/// The jobs of the matrix that are several bodies with `--pieces`, and how
/// many: every other job that writes is one body with it too.
const PIECES: &[(&str, &str, usize)] = &[
    ("CesiumMan/CesiumMan.glb", "exploded", 47),
    ("Fox/Fox.glb", "exploded", 4),
    ("InterpolationTest/InterpolationTest.glb", "temporal", 10),
    (
        "InterpolationTest/InterpolationTest.glb",
        "spatial by joints",
        10,
    ),
    ("InterpolationTest/InterpolationTest.glb", "exploded", 10),
    ("InterpolationTest/InterpolationTest.glb", "elastic", 10),
    ("InterpolationTest/InterpolationTest.glb", "sweep", 10),
    ("KayKit_Knight/Knight.glb", "exploded", 20),
    ("MorphStressTest/MorphStressTest.gltf", "exploded", 14),
    ("RecursiveSkeletons/RecursiveSkeletons.glb", "temporal", 4),
    ("RecursiveSkeletons/RecursiveSkeletons.glb", "exploded", 63),
    ("RecursiveSkeletons/RecursiveSkeletons.glb", "elastic", 4),
    ("RecursiveSkeletons/RecursiveSkeletons.glb", "sweep", 4),
    ("RiggedFigure/RiggedFigure.glb", "spatial by joints", 3),
    ("RiggedFigure/RiggedFigure.glb", "exploded", 2),
    ("RobotExpressive/RobotExpressive.glb", "exploded", 55),
    ("RobotExpressive/RobotExpressive.glb", "elastic", 2),
];

/// What a job's output hashes to: (what, SHA-256 in hex) for its STL and its
/// report, or for its refusal.
type Hashes = Vec<(&'static str, String)>;

/// What a job made: its hashes, and the bodies of the solid before bridging
/// (those written with `--pieces`; 0 for a refusal).
struct Job {
    hashes: Hashes,
    apart: usize,
}

/// Sculpts, then asserts every invariant of a written sculpture, no dust,
/// and, with bridging on, one body. Returns the hashes of the written STL
/// and of the report less its timings (of the error's words for a fair
/// refusal) and the bodies before bridging.
fn assert_prints(model: &str, name: &str, s: &Settings) -> Job {
    let what = format!("{model} {name}");
    let scene = futurist::scene::load_path(&data(model)).unwrap();
    let started = std::time::Instant::now();
    let sculpture = match sculpt(&scene, s, &futurist::progress::Progress::new()) {
        Ok(x) => x,
        // A fair refusal, made before the work: RecursiveSkeletons' 84
        // meshes split by joint need more copies than the default limit.
        Err(
            e @ futurist::Error::Limit {
                setting: Some("max_copies"),
                ..
            },
        ) => {
            assert!(
                started.elapsed().as_secs_f64() < 1.0,
                "{what}: late refusal"
            );
            return Job {
                hashes: vec![("refusal", sha256(e.to_string().as_bytes()))],
                apart: 0,
            };
        }
        Err(e) => panic!("{what}: {e}"),
    };
    let shells = assert_sculpture(&sculpture, &what);
    assert_no_dust(&shells, &what);
    let apart = match &sculpture.report.bridge {
        Some(b) => {
            assert_eq!(shells.bodies.len(), 1, "{what}: not one piece: {b:?}");
            b.bodies_before
        }
        None => shells.bodies.len(),
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.stl");
    sculpture.write(&out).unwrap();
    assert!(out.is_file(), "{what}: nothing written");
    let stl = std::fs::read(&out).unwrap();
    Job {
        hashes: vec![
            ("stl", sha256(&stl)),
            ("report", sha256(&report_without_timings(&sculpture.report))),
        ],
        apart,
    }
}

/// The report as pretty JSON, less its one field of wall-clock figures
/// (`timings`, the stage timings): everything else is a function of the
/// input and the settings.
fn report_without_timings(report: &futurist::sculpt::Report) -> Vec<u8> {
    let mut v = serde_json::to_value(report).unwrap();
    let fields = v.as_object_mut().expect("a report is a JSON object");
    assert!(
        fields.remove("timings").is_some(),
        "the report has no `timings`"
    );
    serde_json::to_vec_pretty(&v).unwrap()
}

fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The golden file of the matrix's hashes.
const GOLDEN: &str = "tests/golden/every_model.sha256";

/// Why the golden hashes do not apply to this build, if they do not: they
/// were made on x86-64-v2 with OpenVDB 10.0.x, and another instruction set
/// or OpenVDB may round differently.
fn unsupported_build() -> Option<String> {
    if !cfg!(all(
        target_arch = "x86_64",
        target_feature = "sse4.2",
        target_feature = "popcnt"
    )) {
        return Some("not an x86-64-v2 build (see .cargo/config.toml)".into());
    }
    let v = futurist::vdb::openvdb_version();
    if !v.starts_with("10.0.") {
        return Some(format!("OpenVDB {v}, not 10.0.x"));
    }
    None
}

/// Compares the jobs' hashes (`model technique what` -> hash) with the
/// golden file, failing with every job that differs; with `FUTURIST_BLESS`
/// set, writes them as the golden file instead (atomically).
fn check_golden(found: &BTreeMap<String, String>) {
    if let Some(why) = unsupported_build() {
        println!("golden hashes not checked: {why}");
        return;
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(GOLDEN);
    if std::env::var_os("FUTURIST_BLESS").is_some() {
        let text: String = found.iter().map(|(k, h)| format!("{k} {h}\n")).collect();
        let tmp = path.with_extension("sha256.tmp");
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&tmp, text).unwrap();
        std::fs::rename(&tmp, &path).unwrap();
        println!("wrote {} ({} lines)", path.display(), found.len());
        return;
    }
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (FUTURIST_BLESS=1 writes it)", path.display()));
    let expected: BTreeMap<String, String> = text
        .lines()
        .filter_map(|l| l.rsplit_once(' '))
        .map(|(k, h)| (k.to_string(), h.to_string()))
        .collect();
    let mut differ = Vec::new();
    for (k, h) in found {
        match expected.get(k) {
            Some(e) if e == h => {}
            Some(_) => differ.push(format!("{k}: differs")),
            None => differ.push(format!("{k}: not in the golden file")),
        }
    }
    for k in expected.keys().filter(|k| !found.contains_key(*k)) {
        differ.push(format!("{k}: in the golden file, not made"));
    }
    assert!(
        differ.is_empty(),
        "{} of {} outputs differ from {GOLDEN} (model technique file):\n  {}\n\
         if the change is meant, regenerate it with \
         `FUTURIST_BLESS=1 cargo test --release --test every_model`",
        differ.len(),
        found.len(),
        differ.join("\n  ")
    );
}

#[test]
fn every_model_with_every_technique_prints_one_piece_without_dust_and_as_golden() {
    let mut found = BTreeMap::new();
    let mut miscounted = Vec::new();
    for model in MODELS {
        for (name, s) in techniques() {
            let s = Settings {
                detail: Detail::Resolution(120),
                ..s
            };
            let job = assert_prints(model, name, &s);
            let key = |what: &str| format!("{model} {} {what}", name.replace(' ', "-"));
            for (what, hash) in job.hashes {
                found.insert(key(what), hash);
            }
            let want = PIECES
                .iter()
                .find(|(m, t, _)| *m == model && *t == name)
                .map_or(1, |p| p.2);
            // One body before bridging is one body kept apart: thickening
            // only merges bodies.
            let mut pieces = job.apart.min(1);
            if job.apart > 1 {
                let apart = assert_prints(model, name, &Settings { bridge: None, ..s });
                found.insert(key("pieces-stl"), apart.hashes[0].1.clone());
                pieces = apart.apart;
            }
            if job.apart > 0 && pieces != want {
                miscounted.push(format!("(\"{model}\", \"{name}\", {pieces})"));
            }
        }
    }
    assert!(
        miscounted.is_empty(),
        "bodies apart differ from PIECES:\n{}",
        miscounted.join("\n")
    );
    check_golden(&found);
}

#[test]
fn characters_at_full_default_resolution_print_without_dust() {
    let t = techniques();
    for (model, k) in [
        ("CesiumMan/CesiumMan.glb", 0),
        ("KayKit_Knight/Knight.glb", 0),
        ("RobotExpressive/RobotExpressive.glb", 3),
        ("Fox/Fox.glb", 1),
        ("MorphStressTest/MorphStressTest.gltf", 2),
    ] {
        assert_prints(model, t[k].0, &t[k].1);
    }
}

/// Adaptive output on every model with every technique (3 copies) at a
/// coarse resolution, reduction forced by `tolerance` (0.2 voxel): what is written
/// is the verified reduction, printable, one piece, free of crossings and
/// within the tolerance both ways as measured.
#[test]
fn every_model_reduced_keeps_its_guarantees() {
    for model in MODELS {
        for (name, s) in every_technique(3, &Settings::default()) {
            let what = format!("{model} {name} reduced");
            let s = Settings {
                detail: Detail::Resolution(60),
                tolerance: Some(0.2 * 100.0 / 60.0),
                ..s
            };
            let scene = futurist::scene::load_path(&data(model)).unwrap();
            let sculpture = match sculpt(&scene, &s, &futurist::progress::Progress::new()) {
                Ok(x) => x,
                Err(futurist::Error::Limit {
                    setting: Some("max_copies"),
                    ..
                }) => continue,
                Err(e) => panic!("{what}: {e}"),
            };
            let r =
                sculpture.report.reduction.clone().unwrap_or_else(|| {
                    panic!("{what}: not reduced: {:?}", sculpture.report.warnings)
                });
            let tol = r.tolerance_mm;
            assert!(
                r.to_full_mm <= tol && r.from_full_mm <= tol,
                "{what}: {r:?}"
            );
            assert!(r.triangles <= r.full_triangles, "{what}: {r:?}");
            let shells = assert_sculpture(&sculpture, &what);
            assert_eq!(shells.bodies.len(), 1, "{what}: not one piece");
            assert_eq!(sculpture.report.print.self_intersections, 0, "{what}");
        }
    }
}
