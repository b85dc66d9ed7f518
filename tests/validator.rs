//! As strict as the Khronos glTF-Validator, on a generated corpus of broken
//! glTF (tests/validator/mutations.rs: a fixed list of mutations of small
//! bundled models, each with a stable id).
//!
//! The validator's verdict on every mutant is committed in
//! `tests/data/validator/verdicts.tsv` (id, SHA-256 of the mutant's bytes,
//! `valid` or `error`, the error codes and JSON pointers), written by
//! `tests/data/make/validator.sh`, so this test needs no npm. A mutant whose
//! bytes no longer match its verdict fails the test until the script is run
//! again.
//!
//! futurist must refuse, with one line, every file the validator calls an
//! error, unless every error it reports is one of
//! [`futurist::scene::checks::HARMLESS`] (what cannot change the geometry or
//! the motion, such as materials and images futurist never reads); and it
//! must read every file the validator calls valid (warnings are fine), except
//! one that requires an extension futurist does not know, which the glTF
//! specification tells a reader to refuse. No call may panic, and each must
//! finish within [`LIMIT`].
//!
//! To write the corpus out (the script does this):
//!
//! ```sh
//! FUTURIST_VALIDATOR_CORPUS=/tmp/corpus cargo test --release --test validator write_corpus
//! ```

mod common;
#[path = "validator/mutations.rs"]
mod mutations;

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};

use futurist::scene::checks::harmless;
use mutations::{Mutant, corpus};
use sha2::{Digest, Sha256};

/// The longest one file may take to be read or refused.
const LIMIT: Duration = Duration::from_secs(2);

const VERDICTS: &str = "tests/data/validator/verdicts.tsv";
const RERUN: &str = "run tests/data/make/validator.sh (needs npm) to judge the corpus again";

/// The validator's word on one file.
struct Verdict {
    sha: String,
    error: bool,
    /// (code, JSON pointer) of each error.
    errors: Vec<(String, String)>,
    /// The codes of its warnings.
    warnings: Vec<String>,
}

fn verdicts() -> BTreeMap<String, Verdict> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(VERDICTS);
    let text =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{VERDICTS}: {e}; {RERUN}"));
    let mut out = BTreeMap::new();
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
    {
        let f: Vec<&str> = line.split('\t').collect();
        assert!(f.len() >= 3, "{VERDICTS}: bad line {line:?}");
        let errors = f
            .get(3)
            .filter(|s| !s.is_empty())
            .map(|s| {
                s.split(';')
                    .map(|e| {
                        let (c, p) = e.split_once(' ').unwrap_or((e, ""));
                        (c.to_string(), p.to_string())
                    })
                    .collect()
            })
            .unwrap_or_default();
        out.insert(
            f[0].to_string(),
            Verdict {
                sha: f[1].to_string(),
                error: f[2] == "error",
                errors,
                warnings: f
                    .get(4)
                    .filter(|s| !s.is_empty())
                    .map(|s| s.split(';').map(String::from).collect())
                    .unwrap_or_default(),
            },
        );
    }
    out
}

fn sha(b: &[u8]) -> String {
    Sha256::digest(b)
        .iter()
        .map(|x| format!("{x:02x}"))
        .collect()
}

/// The file name a mutant is written under.
fn file_name(m: &Mutant) -> String {
    format!("{}.{}", m.id.replace('/', "__"), m.ext)
}

#[test]
fn write_corpus() {
    let c = corpus();
    assert!(c.len() >= 200, "{} mutants", c.len());
    let mut ids: Vec<&str> = c.iter().map(|m| m.id.as_str()).collect();
    ids.dedup();
    assert_eq!(ids.len(), c.len(), "mutant ids repeat");
    let Some(dir) = std::env::var_os("FUTURIST_VALIDATOR_CORPUS") else {
        return;
    };
    let dir = std::path::PathBuf::from(dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut index = String::new();
    for m in &c {
        std::fs::write(dir.join(file_name(m)), &m.bytes).unwrap();
        index.push_str(&format!("{}\t{}\t{}\n", m.id, sha(&m.bytes), file_name(m)));
    }
    std::fs::write(dir.join("index.tsv"), index).unwrap();
}

#[test]
fn every_mutant_has_a_current_verdict() {
    let v = verdicts();
    let c = corpus();
    let mut stale = Vec::new();
    for m in &c {
        match v.get(&m.id) {
            None => stale.push(format!("{}: no verdict", m.id)),
            Some(x) if x.sha != sha(&m.bytes) => stale.push(format!("{}: bytes changed", m.id)),
            Some(_) => {}
        }
    }
    let ids: std::collections::BTreeSet<&str> = c.iter().map(|m| m.id.as_str()).collect();
    stale.extend(
        v.keys()
            .filter(|k| !ids.contains(k.as_str()))
            .map(|k| format!("{k}: no such mutant")),
    );
    assert!(
        stale.is_empty(),
        "{} stale verdicts ({RERUN}):\n{}",
        stale.len(),
        stale.join("\n")
    );
}

/// What futurist did with one file.
enum Outcome {
    Read,
    Refused(String),
    Panicked,
}

fn read(m: &Mutant) -> (Outcome, Duration) {
    let t = Instant::now();
    let r = catch_unwind(AssertUnwindSafe(|| {
        futurist::scene::load_slice(&m.bytes, None)
    }));
    let o = match r {
        Ok(Ok(_)) => Outcome::Read,
        Ok(Err(e)) => Outcome::Refused(e.to_string()),
        Err(_) => Outcome::Panicked,
    };
    (o, t.elapsed())
}

/// Warnings of the validator on which futurist refuses a file it calls
/// valid, and why.
const REFUSED_WARNINGS: [(&str, &str); 2] = [
    (
        "VALUE_NOT_IN_LIST",
        "a value outside one of glTF's enumerations (interpolation, target path, mode, \
         component type, material and sampler enums): the validator leaves room for an \
         extension to define it, futurist cannot know what it would mean",
    ),
    (
        "GLB_EXTRA_DATA",
        "bytes after the end the GLB header declares: a file cut or joined wrongly \
         (tests/bad_input.rs refuses it)",
    ),
];

/// Whether a valid file may still be refused: it requires an extension
/// futurist does not know (the specification says to refuse those), or the
/// validator warned of one of [`REFUSED_WARNINGS`].
fn may_refuse(m: &Mutant, v: &Verdict) -> bool {
    let text = String::from_utf8_lossy(&m.bytes);
    let unknown = text.contains("\"extensionsRequired\"") && text.contains("EXT_futurist_unknown");
    unknown
        || v.warnings
            .iter()
            .any(|w| REFUSED_WARNINGS.iter().any(|(c, _)| c == w))
}

#[test]
fn futurist_agrees_with_the_validator() {
    let v = verdicts();
    let mut wrong = Vec::new();
    let (mut errors, mut valid, mut refused, mut harmless_read) = (0, 0, 0, 0);
    let mut refused_errors = 0;
    for m in corpus() {
        let Some(verdict) = v.get(&m.id).filter(|x| x.sha == sha(&m.bytes)) else {
            continue; // every_mutant_has_a_current_verdict says so
        };
        let (outcome, took) = read(&m);
        if took > LIMIT {
            wrong.push(format!("{}: took {took:?}", m.id));
        }
        let is_harmless = verdict.errors.iter().all(|(c, p)| harmless(c, p));
        match outcome {
            Outcome::Panicked => wrong.push(format!("{}: panicked", m.id)),
            Outcome::Refused(msg) => {
                refused += 1;
                refused_errors += usize::from(verdict.error);
                if msg.contains('\n') || msg.is_empty() {
                    wrong.push(format!("{}: error is not one line: {msg:?}", m.id));
                }
                if !verdict.error && !may_refuse(&m, verdict) {
                    wrong.push(format!("{}: valid, but refused: {msg}", m.id));
                }
            }
            Outcome::Read if verdict.error && !is_harmless => {
                let codes: Vec<String> = verdict
                    .errors
                    .iter()
                    .map(|(c, p)| format!("{c} {p}"))
                    .collect();
                wrong.push(format!(
                    "{}: validator errors, but read: {}",
                    m.id,
                    codes.join("; ")
                ));
            }
            Outcome::Read => harmless_read += usize::from(verdict.error),
        }
        if verdict.error {
            errors += 1;
        } else {
            valid += 1;
        }
    }
    eprintln!(
        "{} files: validator {errors} error, {valid} valid; futurist refused {refused} ({refused_errors} of the errors), read {harmless_read} with harmless errors only",
        errors + valid
    );
    assert!(
        wrong.is_empty(),
        "{} disagreements:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}

/// The binary on a few refused mutants: exit 1, one line on stderr, nothing
/// on stdout, no output file; and on a valid one: exit 0.
#[test]
fn the_command_line_refuses_with_one_line_and_no_output() {
    let c = corpus();
    let dir = tempfile::tempdir().unwrap();
    let pick = [
        "box/asset-version-3",
        "rig/prim-joints-float",
        "rig/skin-joints-duplicate",
        "box/sparse-count-0",
        "box/sparse-indices-decreasing",
        "box/buffer-no-byte-length",
    ];
    for id in pick {
        let m = c
            .iter()
            .find(|m| m.id == id)
            .unwrap_or_else(|| panic!("{id}"));
        let input = dir.path().join(file_name(m));
        std::fs::write(&input, &m.bytes).unwrap();
        let out = dir.path().join("out.stl");
        for args in [
            vec!["inspect", input.to_str().unwrap()],
            vec![
                "sculpt",
                input.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ],
        ] {
            let o = common::futurist(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{id} {args:?}: {err}");
            assert_eq!(err.lines().count(), 1, "{id} {args:?}: {err}");
            assert!(
                o.stdout.is_empty(),
                "{id} {args:?}: stdout {:?}",
                String::from_utf8_lossy(&o.stdout)
            );
            assert!(!out.exists(), "{id}: output written");
        }
    }
    let m = c.iter().find(|m| m.id == "rig/identity").unwrap();
    let input = dir.path().join(file_name(m));
    std::fs::write(&input, &m.bytes).unwrap();
    let o = common::futurist(&["inspect", input.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
