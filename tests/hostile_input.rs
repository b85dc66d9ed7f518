//! Hostile input: a seeded mutation test of every reader of untrusted files.
//!
//! The bundled models (`tests/data/*/*.glb`, `*.gltf`), a synthetic ball and
//! small meshes this test writes with futurist's own writers (binary and ASCII
//! STL, OBJ, binary and ASCII PLY, 3MF) are mutated deterministically: byte
//! flips, truncations, duplicated, zeroed and deleted ranges, interesting
//! 32-bit values, and for glTF edits of the parsed JSON (indices at 2^32 + k,
//! negative, huge or one past the end, wrong types, removed keys, arrays and
//! elements, duplicated elements, other fields' values, every enumeration's
//! names), or of the GLB's BIN chunk. Each mutant goes to
//! `futurist::scene::load_slice` (and, when it loads, is posed over its first
//! clip and split by joints) or to `futurist::mesh::formats::read_mesh`,
//! under `catch_unwind`: no call may panic, every error must be one line,
//! and each call must finish within [`LIMIT`]. A few mutants that fail are
//! also run through the binary (`futurist inspect`, `futurist check`): exit 1,
//! one line on stderr, nothing on stdout, nothing written.
//!
//! The default is [`DEFAULT_CASES`] cases.
//! A longer run, and another seed:
//!
//! ```sh
//! FUTURIST_FUZZ_CASES=100000 FUTURIST_FUZZ_SEED=7 cargo test --release --test hostile_input
//! ```
//!
//! A failure names the case; the mutant is saved in the temporary folder
//! (`futurist-fuzz-CASE.EXT`) to reproduce it.

mod common;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use futurist::mesh::TriMesh;
use futurist::mesh::formats::{MeshFormat, glb_container};
use serde_json::{Value, json};

/// Cases in a default run.
const DEFAULT_CASES: usize = 6000;
/// The longest any one case may take.
const LIMIT: Duration = Duration::from_secs(2);

/// The library's splitmix64, one stream per case.
struct Rng(futurist::technique::exploded::Rng);

impl Rng {
    fn new(seed: u64, case: u64) -> Self {
        let mut r = Rng(futurist::technique::exploded::Rng::new(
            seed ^ case.wrapping_mul(0x9E37_79B9_7F4A_7C15),
        ));
        r.next();
        r
    }
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, percent: u64) -> bool {
        self.next() % 100 < percent
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Glb,
    Gltf,
    /// A mesh file with this extension; `true` when it is text.
    Mesh(&'static str, bool),
}

struct Seed {
    name: String,
    bytes: Vec<u8>,
    kind: Kind,
    /// Relative share of the cases.
    weight: usize,
}

fn ascii_stl(m: &TriMesh) -> Vec<u8> {
    let mut s = String::from("solid cube\n");
    for t in &m.triangles {
        s.push_str("facet normal 0 0 0\nouter loop\n");
        for &i in t {
            let p = m.positions[i as usize];
            s.push_str(&format!("vertex {} {} {}\n", p[0], p[1], p[2]));
        }
        s.push_str("endloop\nendfacet\n");
    }
    s.push_str("endsolid cube\n");
    s.into_bytes()
}

fn ascii_ply(m: &TriMesh) -> Vec<u8> {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.positions.len(),
        m.triangles.len()
    );
    for p in &m.positions {
        s.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
    }
    for t in &m.triangles {
        s.push_str(&format!("3 {} {} {}\n", t[0], t[1], t[2]));
    }
    s.into_bytes()
}

fn seeds() -> Vec<Seed> {
    let mut out = Vec::new();
    let data = common::data("");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&data)
        .unwrap()
        .flat_map(|d| std::fs::read_dir(d.unwrap().path()).into_iter().flatten())
        .map(|f| f.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "glb" || e == "gltf"))
        .collect();
    files.sort();
    for f in files {
        let bytes = std::fs::read(&f).unwrap();
        let weight = match bytes.len() {
            0..100_000 => 6,
            100_000..1_000_000 => 2,
            _ => 1,
        };
        out.push(Seed {
            name: f.file_name().unwrap().to_string_lossy().into_owned(),
            kind: if f.extension().unwrap() == "glb" {
                Kind::Glb
            } else {
                Kind::Gltf
            },
            bytes,
            weight,
        });
    }
    let ball = futurist::synth::glb(&[common::moving_sphere(
        0.1,
        &[(0.0, [0.0; 3]), (1.0, [1.0, 0.0, 0.0])],
    )]);
    out.push(Seed {
        name: "ball.glb".into(),
        bytes: ball,
        kind: Kind::Glb,
        weight: 10,
    });
    let cube = TriMesh::cuboid([0.0; 3], [10.0, 20.0, 5.0]);
    let meshes: [(&str, Vec<u8>, Kind); 6] = [
        (
            "cube.stl",
            MeshFormat::Stl.bytes(&cube),
            Kind::Mesh("stl", false),
        ),
        ("cube-ascii.stl", ascii_stl(&cube), Kind::Mesh("stl", true)),
        (
            "cube.obj",
            MeshFormat::Obj.bytes(&cube),
            Kind::Mesh("obj", true),
        ),
        (
            "cube.ply",
            MeshFormat::Ply.bytes(&cube),
            Kind::Mesh("ply", false),
        ),
        ("cube-ascii.ply", ascii_ply(&cube), Kind::Mesh("ply", true)),
        (
            "cube.3mf",
            MeshFormat::ThreeMf.bytes(&cube),
            Kind::Mesh("3mf", false),
        ),
    ];
    for (name, bytes, kind) in meshes {
        out.push(Seed {
            name: name.into(),
            bytes,
            kind,
            weight: 5,
        });
    }
    out
}

/// 32-bit values that tend to break length and index arithmetic.
const INTERESTING: [u32; 10] = [
    0,
    1,
    2,
    3,
    4,
    0x7F,
    0xFFFF,
    0x7FFF_FFFF,
    0x8000_0000,
    0xFFFF_FFFF,
];

/// One raw byte-level mutation.
fn mutate_bytes(b: &mut Vec<u8>, rng: &mut Rng) {
    if b.is_empty() {
        b.push(rng.next() as u8);
        return;
    }
    let at = rng.below(b.len());
    let most = if rng.chance(80) { 16 } else { b.len() };
    let span = 1 + rng.below(most);
    let end = (at + span).min(b.len());
    match rng.below(8) {
        0 => {
            for _ in 0..1 + rng.below(4) {
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8);
            }
        }
        1 => b.truncate(at),
        2 => {
            let copy = b[at..end].to_vec();
            let to = rng.below(b.len());
            b.splice(to..to, copy);
        }
        3 => b[at..end].fill(0),
        4 => b[at..end].fill(0xFF),
        5 => {
            b.drain(at..end);
        }
        6 => {
            let v = if rng.chance(70) {
                INTERESTING[rng.below(INTERESTING.len())]
            } else {
                (b.len() as u32)
                    .wrapping_add(rng.below(9) as u32)
                    .wrapping_sub(4)
            };
            let at = at & !3;
            let n = (b.len() - at).min(4);
            b[at..at + n].copy_from_slice(&v.to_le_bytes()[..n]);
        }
        _ => {
            let v = [f32::NAN, f32::INFINITY, -1e38, 1e-45][rng.below(4)];
            let at = at & !3;
            let n = (b.len() - at).min(4);
            b[at..at + n].copy_from_slice(&v.to_le_bytes()[..n]);
        }
    }
}

/// Words that are numbers, replaced by what a reader should refuse or survive.
fn mutate_tokens(b: &mut Vec<u8>, rng: &mut Rng) {
    let Ok(text) = std::str::from_utf8(b) else {
        return mutate_bytes(b, rng);
    };
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return mutate_bytes(b, rng);
    }
    let l = rng.below(lines.len());
    match rng.below(4) {
        0 => {
            lines.remove(l);
        }
        1 => {
            let copy = lines[l].clone();
            lines.insert(rng.below(lines.len()), copy);
        }
        _ => {
            let mut words: Vec<String> = lines[l].split(' ').map(str::to_string).collect();
            let w = rng.below(words.len());
            let pool = [
                "nan",
                "inf",
                "-inf",
                "NaN",
                "1e39",
                "-1",
                "0",
                "4294967296",
                "4294967295",
                "18446744073709551616",
                "99999999999999999999",
                "",
                "x",
                "3",
                "255",
                "binary_big_endian",
                "binary_middle_endian",
                "0.5",
            ];
            words[w] = pool[rng.below(pool.len())].to_string();
            lines[l] = words.join(" ");
        }
    }
    let mut s = lines.join("\n");
    s.push('\n');
    *b = s.into_bytes();
}

/// Keys whose values are indices, counts, offsets or enumerations.
const KEYS: [&str; 33] = [
    "scene",
    "scenes",
    "nodes",
    "children",
    "mesh",
    "skin",
    "camera",
    "POSITION",
    "NORMAL",
    "JOINTS_0",
    "WEIGHTS_0",
    "indices",
    "targets",
    "material",
    "mode",
    "accessors",
    "bufferView",
    "buffer",
    "byteOffset",
    "byteLength",
    "byteStride",
    "count",
    "componentType",
    "type",
    "sparse",
    "sampler",
    "input",
    "output",
    "path",
    "interpolation",
    "joints",
    "inverseBindMatrices",
    "weights",
];

#[derive(Clone)]
enum Step {
    Key(String),
    At(usize),
}

/// Every path in `v`, up to `limit` of them.
fn paths(v: &Value, here: &mut Vec<Step>, out: &mut Vec<Vec<Step>>, limit: usize) {
    if out.len() >= limit {
        return;
    }
    out.push(here.clone());
    match v {
        Value::Object(m) => {
            for (k, e) in m {
                here.push(Step::Key(k.clone()));
                paths(e, here, out, limit);
                here.pop();
            }
        }
        Value::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                here.push(Step::At(i));
                paths(e, here, out, limit);
                here.pop();
            }
        }
        _ => {}
    }
}

fn get_mut<'v>(v: &'v mut Value, path: &[Step]) -> Option<&'v mut Value> {
    path.iter().try_fold(v, |v, s| match s {
        Step::Key(k) => v.get_mut(k.as_str()),
        Step::At(i) => v.get_mut(*i),
    })
}

/// A value a glTF reader might not expect where `old` was.
fn hostile_value(old: &Value, rng: &mut Rng) -> Value {
    let n = old.as_u64().unwrap_or(0);
    let pool = [
        json!((1u64 << 32) + n),
        json!((1u64 << 32) - 1),
        json!(1u64 << 31),
        json!(u64::MAX),
        json!(i64::MIN),
        json!(-1),
        json!(n + 1),
        json!(n.saturating_sub(1)),
        json!(n.saturating_mul(1000) + 7),
        json!(0),
        json!(1),
        json!(3),
        json!(1e300),
        json!(0.5),
        json!(-0.0),
        json!("0"),
        json!(null),
        json!(true),
        json!([]),
        json!({}),
        json!([n, n]),
        json!("position"),
        json!("pointer"),
        json!(""),
        json!("weights"),
        json!("CUBICSPLINE"),
        json!("STEP"),
        json!("MAT2"),
        json!("MAT4"),
        json!("VEC4"),
        json!("SCALAR"),
        json!(5120 + rng.below(7) as u64),
        json!(rng.below(8)),
        json!(1_000_000_000u64),
    ];
    pool[rng.below(pool.len())].clone()
}

/// One edit of a glTF's JSON.
fn mutate_json(j: &mut Value, rng: &mut Rng) {
    let mut all = Vec::new();
    paths(j, &mut Vec::new(), &mut all, 200_000);
    let keyed: Vec<&Vec<Step>> = all
        .iter()
        .filter(|p| {
            p.iter().rev().find_map(|s| match s {
                Step::Key(k) => Some(KEYS.contains(&k.as_str())),
                Step::At(_) => None,
            }) == Some(true)
        })
        .collect();
    let path = if !keyed.is_empty() && rng.chance(75) {
        keyed[rng.below(keyed.len())].clone()
    } else {
        all[rng.below(all.len())].clone()
    };
    if rng.chance(8) {
        // Remove or shorten a whole top-level array.
        let tops = [
            "accessors",
            "bufferViews",
            "buffers",
            "nodes",
            "meshes",
            "skins",
            "animations",
            "scenes",
        ];
        let top = tops[rng.below(tops.len())];
        if let Some(obj) = j.as_object_mut() {
            if rng.chance(50) {
                obj.remove(top);
            } else if let Some(Value::Array(a)) = obj.get_mut(top) {
                let keep = rng.below(a.len());
                a.truncate(keep);
            }
        }
        return;
    }
    let Some((last, parent)) = path.split_last() else {
        return;
    };
    let other = all[rng.below(all.len())].clone();
    let other_value = get_mut(j, &other).cloned();
    let Some(container) = get_mut(j, parent) else {
        return;
    };
    match (rng.below(10), last, container) {
        (0, Step::Key(k), Value::Object(m)) => {
            m.remove(k);
        }
        (0, Step::At(i), Value::Array(a)) => {
            a.remove(*i);
        }
        (1, Step::At(i), Value::Array(a)) => {
            let copy = a[*i].clone();
            a.push(copy);
        }
        (2, _, c) => {
            if let (Some(v), Some(slot)) = (other_value, get_mut(c, std::slice::from_ref(last))) {
                *slot = v;
            }
        }
        (_, _, c) => {
            if let Some(slot) = get_mut(c, std::slice::from_ref(last)) {
                *slot = hostile_value(slot, rng);
            }
        }
    }
}

fn split(b: &[u8]) -> (Value, Vec<u8>) {
    let jl = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&b[20..20 + jl]).unwrap();
    let bin = b.get(20 + jl + 8..).unwrap_or_default().to_vec();
    (json, bin)
}

fn mutate(seed: &Seed, rng: &mut Rng) -> Vec<u8> {
    let mut b = seed.bytes.clone();
    let edits = 1 + rng.below(3);
    match seed.kind {
        Kind::Glb | Kind::Gltf if rng.chance(65) => {
            let (mut j, mut bin) = match seed.kind {
                Kind::Glb => split(&b),
                _ => (serde_json::from_slice(&b).unwrap(), Vec::new()),
            };
            let bin_edit = seed.kind == Kind::Glb && !bin.is_empty() && rng.chance(20);
            for _ in 0..edits {
                if bin_edit {
                    let len = bin.len();
                    mutate_bytes(&mut bin, rng);
                    bin.resize(len, 0);
                } else {
                    mutate_json(&mut j, rng);
                }
            }
            match seed.kind {
                Kind::Glb => glb_container(&j, &bin),
                _ => serde_json::to_vec(&j).unwrap(),
            }
        }
        Kind::Mesh(_, true) if rng.chance(60) => {
            for _ in 0..edits {
                mutate_tokens(&mut b, rng);
            }
            b
        }
        _ => {
            for _ in 0..edits {
                mutate_bytes(&mut b, rng);
            }
            b
        }
    }
}

/// Loads (and poses) a glTF mutant, or reads a mesh mutant from `file`.
fn run(kind: Kind, bytes: &[u8], file: &Path) -> Result<(), String> {
    match kind {
        Kind::Glb | Kind::Gltf => {
            let scene = futurist::scene::load_slice(bytes, None).map_err(|e| e.to_string())?;
            let clip = (!scene.clips.is_empty()).then_some(0);
            let (a, b) = clip.map_or((0.0, 0.0), |c| (scene.clips[c].start, scene.clips[c].end));
            for t in [a, (a + b) / 2.0, b] {
                let pose = scene.pose(clip, t);
                for p in 0..scene.parts.len() {
                    std::hint::black_box(scene.posed_points(p, &pose));
                }
            }
            let split = scene.split_by_joints();
            let pose = split.pose(clip, b);
            for p in 0..split.parts.len() {
                std::hint::black_box(split.posed_points(p, &pose));
            }
            Ok(())
        }
        Kind::Mesh(..) => {
            std::fs::write(file, bytes).unwrap();
            futurist::mesh::formats::read_mesh(file)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }
    }
}

/// A mutant that was refused, kept for the command-line check.
struct Refused {
    case: usize,
    kind: Kind,
    bytes: Vec<u8>,
}

fn ext(kind: Kind) -> &'static str {
    match kind {
        Kind::Glb => "glb",
        Kind::Gltf => "gltf",
        Kind::Mesh(e, _) => e,
    }
}

/// Runs cases `first, first + step, …` below `cases`; failures as messages.
fn worker(
    seeds: &[Seed],
    seed: u64,
    cases: usize,
    first: usize,
    step: usize,
) -> (Vec<String>, Vec<Refused>, usize) {
    let total: usize = seeds.iter().map(|s| s.weight).sum();
    let dir = tempfile::tempdir().unwrap();
    let (mut failures, mut refused, mut loaded) = (Vec::new(), Vec::new(), 0);
    for case in (first..cases).step_by(step) {
        let mut rng = Rng::new(seed, case as u64);
        let mut pick = rng.below(total);
        let s = seeds
            .iter()
            .find(|s| {
                let hit = pick < s.weight;
                pick = pick.saturating_sub(s.weight);
                hit
            })
            .unwrap();
        let bytes = mutate(s, &mut rng);
        let file = dir.path().join(format!("case.{}", ext(s.kind)));
        let start = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| run(s.kind, &bytes, &file)));
        let took = start.elapsed();
        let fail = match &outcome {
            Err(_) => Some("panicked".to_string()),
            Ok(Err(m)) if m.is_empty() || m.contains('\n') => {
                Some(format!("error is not one line: {m:?}"))
            }
            Ok(Err(m)) if m.matches("invalid glTF").count() > 1 => {
                Some(format!("doubled prefix: {m}"))
            }
            _ if took > LIMIT => Some(format!("took {took:?}")),
            _ => None,
        };
        if let Some(why) = fail {
            let keep = std::env::temp_dir().join(format!("futurist-fuzz-{case}.{}", ext(s.kind)));
            std::fs::write(&keep, &bytes).unwrap();
            failures.push(format!(
                "case {case} (from {}): {why}; saved as {}",
                s.name,
                keep.display()
            ));
        }
        match outcome {
            Ok(Ok(())) => loaded += 1,
            Ok(Err(_))
                if refused.len() < 8 && refused.iter().all(|r: &Refused| r.kind != s.kind) =>
            {
                refused.push(Refused {
                    case,
                    kind: s.kind,
                    bytes,
                })
            }
            _ => {}
        }
    }
    (failures, refused, loaded)
}

#[test]
fn mutated_files_never_panic_hang_or_give_a_multi_line_error() {
    let cases = std::env::var("FUTURIST_FUZZ_CASES")
        .ok()
        .map_or(DEFAULT_CASES, |v| v.parse().expect("FUTURIST_FUZZ_CASES"));
    let seed = std::env::var("FUTURIST_FUZZ_SEED")
        .ok()
        .map_or(17, |v| v.parse().expect("FUTURIST_FUZZ_SEED"));
    let seeds = seeds();
    // The unmutated seeds load (so mutants start from working files).
    let dir = tempfile::tempdir().unwrap();
    for s in &seeds {
        let file = dir.path().join(format!("seed.{}", ext(s.kind)));
        run(s.kind, &s.bytes, &file).unwrap_or_else(|e| panic!("{}: {e}", s.name));
    }
    let start = Instant::now();
    let results: Vec<_> = std::thread::scope(|sc| {
        let handles: Vec<_> = (0..2)
            .map(|k| {
                let seeds = &seeds;
                sc.spawn(move || worker(seeds, seed, cases, k, 2))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let failures: Vec<&String> = results.iter().flat_map(|r| &r.0).collect();
    let loaded: usize = results.iter().map(|r| r.2).sum();
    eprintln!(
        "{cases} cases in {:.1?}: {loaded} loaded, {} refused, {} failures",
        start.elapsed(),
        cases - loaded - failures.len(),
        failures.len()
    );
    assert!(
        failures.is_empty(),
        "{} of {cases} cases failed:\n{}",
        failures.len(),
        failures
            .iter()
            .take(20)
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join("\n")
    );

    // A few refused mutants through the binary.
    let mut refused: Vec<&Refused> = results.iter().flat_map(|r| &r.1).collect();
    refused.sort_by_key(|r| r.case);
    let mut seen = std::collections::HashSet::new();
    refused.retain(|r| seen.insert(ext(r.kind)));
    assert!(
        refused.len() >= 4,
        "too few refused mutants to try the binary"
    );
    for r in refused {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join(format!("mutant.{}", ext(r.kind)));
        std::fs::write(&file, &r.bytes).unwrap();
        let command = if matches!(r.kind, Kind::Mesh(..)) {
            "check"
        } else {
            "inspect"
        };
        let o = common::futurist(&[command, file.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        let what = format!("futurist {command} on case {}", r.case);
        assert_eq!(o.status.code(), Some(1), "{what}: {err}");
        assert_eq!(err.lines().count(), 1, "{what}: {err}");
        assert!(err.starts_with("futurist: error: "), "{what}: {err}");
        assert!(o.stdout.is_empty(), "{what} wrote to stdout");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "{what} wrote files: {left:?}");
    }
}
