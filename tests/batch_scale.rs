//! Batches at scale: `--shard auto` under each scheduler's variables, shards
//! run one after another and collected against one unsharded run, a failed
//! job in the index, gallery and contact sheet, and the gallery in a real
//! browser (headless Chromium).

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::*;
use futurist::synth::glb;

/// Every variable `--shard auto` reads: removed from each child process so
/// a test run inside a real Slurm or Kubernetes job is not confused.
const SCHEDULER_VARS: [&str; 9] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
    "SLURM_ARRAY_TASK_COUNT",
    "JOB_COMPLETION_INDEX",
    "PARALLEL_SEQ",
    "PARALLEL_JOBSLOTS",
    "FUTURIST_SHARD_COUNT",
];

/// `futurist ARGS` in `dir` with exactly the scheduler variables `vars`.
fn run_with(dir: &Path, args: &[&str], vars: &[(&str, String)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_futurist"));
    c.current_dir(dir).args(args);
    for v in SCHEDULER_VARS {
        c.env_remove(v);
    }
    for (k, v) in vars {
        c.env(k, v);
    }
    c.output().expect("run futurist")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ball_glb(dir: &Path, name: &str, dx: f32) {
    let bytes = glb(&[moving_sphere(
        0.1,
        &[(0.0, [0.0; 3]), (1.0, [dx, 0.0, 0.0])],
    )]);
    std::fs::write(dir.join(name), bytes).unwrap();
}

/// The job names `batch --list` gives for a shard.
fn listed(dir: &Path, shard: &str, vars: &[(&str, String)]) -> Vec<String> {
    let o = run_with(
        dir,
        &["batch", "jobs.toml", "--list", "--json", "--shard", shard],
        vars,
    );
    assert!(
        o.status.success(),
        "--shard {shard} {vars:?}: {}",
        stderr(&o)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["name"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn shard_auto_gives_the_explicit_partition_under_every_scheduler() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 2 jobs x 3 x 2 swept values = 12 jobs (nothing runs: --list).
    std::fs::write(
        d.join("jobs.toml"),
        "[base]\ninput = \"ball.glb\"\noutput = \"out/{name}.stl\"\n[sweep]\ncount = [1, 2, 3]\nseed = [4, 5]\n[[job]]\nname = \"a{count}-{seed}\"\n[[job]]\nname = \"b{count}-{seed}\"\n",
    )
    .unwrap();
    let everything = listed(d, "1/1", &[]);
    assert_eq!(everything.len(), 12);
    for n in [1usize, 4, 13] {
        let mut union = Vec::new();
        for i in 1..=n {
            let explicit = listed(d, &format!("{i}/{n}"), &[]);
            let s = |v: usize| v.to_string();
            let auto = || "auto".to_string();
            let schedulers: Vec<(String, Vec<(&str, String)>)> = vec![
                (
                    auto(),
                    vec![
                        ("SLURM_ARRAY_TASK_ID", s(i - 1)),
                        ("SLURM_ARRAY_TASK_MIN", s(0)),
                        ("SLURM_ARRAY_TASK_MAX", s(n - 1)),
                        ("SLURM_ARRAY_TASK_COUNT", s(n)),
                    ],
                ),
                (
                    // --array=1-N: the index is ID - MIN.
                    auto(),
                    vec![
                        ("SLURM_ARRAY_TASK_ID", s(i)),
                        ("SLURM_ARRAY_TASK_MIN", s(1)),
                        ("SLURM_ARRAY_TASK_COUNT", s(n)),
                    ],
                ),
                (
                    // --array=10-(10+2(N-1)):2
                    auto(),
                    vec![
                        ("SLURM_ARRAY_TASK_ID", s(10 + 2 * (i - 1))),
                        ("SLURM_ARRAY_TASK_MIN", s(10)),
                        ("SLURM_ARRAY_TASK_MAX", s(10 + 2 * (n - 1))),
                        ("SLURM_ARRAY_TASK_STEP", s(2)),
                        ("SLURM_ARRAY_TASK_COUNT", s(n)),
                    ],
                ),
                (
                    format!("auto/{n}"),
                    vec![("JOB_COMPLETION_INDEX", s(i - 1))],
                ),
                (
                    auto(),
                    vec![
                        ("JOB_COMPLETION_INDEX", s(i - 1)),
                        ("FUTURIST_SHARD_COUNT", s(n)),
                    ],
                ),
                (
                    auto(),
                    vec![("PARALLEL_SEQ", s(i)), ("PARALLEL_JOBSLOTS", s(n))],
                ),
                (
                    // More inputs than slots: the count comes from auto/N.
                    format!("auto/{n}"),
                    vec![("PARALLEL_SEQ", s(i)), ("PARALLEL_JOBSLOTS", s(2))],
                ),
            ];
            for (spec, vars) in &schedulers {
                assert_eq!(
                    listed(d, spec, vars),
                    explicit,
                    "--shard {spec} with {vars:?} differs from --shard {i}/{n}"
                );
            }
            union.extend(explicit);
        }
        // Every job exactly once, whatever N.
        union.sort();
        let mut all = everything.clone();
        all.sort();
        assert_eq!(union, all, "{n} shards");
    }
    // Refusals: one line, exit 1, naming the variables.
    let refused = |spec: &str, vars: &[(&str, String)], words: &[&str]| {
        let o = run_with(d, &["batch", "jobs.toml", "--list", "--shard", spec], vars);
        assert_eq!(o.status.code(), Some(1), "{spec} {vars:?}");
        let e = stderr(&o);
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(e.starts_with("futurist: error: "), "{e}");
        for w in words {
            assert!(e.contains(w), "{spec} {vars:?}: {e} lacks {w}");
        }
    };
    refused(
        "auto",
        &[],
        &[
            "SLURM_ARRAY_TASK_ID",
            "JOB_COMPLETION_INDEX",
            "PARALLEL_SEQ",
        ],
    );
    refused(
        "auto",
        &[("JOB_COMPLETION_INDEX", "2".into())],
        &["FUTURIST_SHARD_COUNT", "auto/N"],
    );
    refused(
        "auto/3",
        &[("JOB_COMPLETION_INDEX", "3".into())],
        &["not below"],
    );
    refused(
        "auto/4",
        &[
            ("SLURM_ARRAY_TASK_ID", "1".into()),
            ("SLURM_ARRAY_TASK_MIN", "0".into()),
            ("SLURM_ARRAY_TASK_COUNT", "3".into()),
        ],
        &["SLURM_ARRAY_TASK_COUNT=3", "auto/4"],
    );
    refused(
        "auto",
        &[
            ("SLURM_ARRAY_TASK_ID", "3".into()),
            ("SLURM_ARRAY_TASK_MIN", "1".into()),
            ("SLURM_ARRAY_TASK_MAX", "9".into()),
            ("SLURM_ARRAY_TASK_COUNT", "3".into()),
        ],
        &["evenly stepped"],
    );
    refused(
        "auto",
        &[
            ("JOB_COMPLETION_INDEX", "0".into()),
            ("PARALLEL_SEQ", "1".into()),
        ],
        &["JOB_COMPLETION_INDEX", "PARALLEL_SEQ"],
    );
    refused(
        "auto",
        &[
            ("JOB_COMPLETION_INDEX", "1".into()),
            ("FUTURIST_SHARD_COUNT", "x".into()),
        ],
        &["FUTURIST_SHARD_COUNT=x"],
    );
    refused(
        "auto",
        &[
            ("PARALLEL_SEQ", "5".into()),
            ("PARALLEL_JOBSLOTS", "4".into()),
        ],
        &["PARALLEL_SEQ=5", "PARALLEL_JOBSLOTS=4"],
    );
}

/// Writes a batch into `dir`: a ball and a moving ball, swept over count,
/// one job with a two-view turntable and an OBJ beside its STL; output
/// folders that do not exist yet.
fn write_batch(dir: &Path) {
    ball_glb(dir, "ball.glb", 0.0);
    ball_glb(dir, "moving.glb", 0.5);
    std::fs::write(
        dir.join("jobs.toml"),
        "[base]\ninput = \"moving.glb\"\nresolution = 48\nmin_wall = 0\noutput = \"out/{name}/sculpture.stl\"\n\n[sweep]\ncount = [1, 2, 3]\n\n[[job]]\nname = \"still-{count}\"\ninput = \"ball.glb\"\n\n[[job]]\nname = \"move-{count}\"\nbridge = false\n\n[[job]]\nname = \"spin-{count}\"\noutput = [\"views/{name}.stl\", \"views/{name}.obj\"]\npreview = \"views/pictures/{name}.png\"\nturntable = 2\n",
    )
    .unwrap();
}

/// The index with the timings (`seconds`) taken out.
fn index_without_timings(dir: &Path) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.remove("seconds");
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("index.json")).unwrap()).unwrap();
    strip(&mut v);
    v
}

/// Every file under `dir` (relative path -> bytes), manifests and failure
/// records left out (they hold absolute paths and timings).
fn files_under(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut std::collections::BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                if !rel.ends_with(".manifest.json") && rel != "index.json" {
                    out.insert(rel, std::fs::read(&p).unwrap());
                }
            }
        }
    }
    let mut out = std::collections::BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn shards_one_after_another_then_collect_equal_one_unsharded_run() {
    let sharded = tempfile::tempdir().unwrap();
    let whole = tempfile::tempdir().unwrap();
    let (a, b) = (sharded.path(), whole.path());
    write_batch(a);
    write_batch(b);
    // Three Slurm array tasks (--array=1-3), through the repository's sbatch
    // script, one after another; a collect before the last one.
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/slurm/batch.sbatch");
    let task = |id: usize| {
        let mut c = Command::new("bash");
        c.current_dir(a).arg(&script).arg("jobs.toml");
        for v in SCHEDULER_VARS {
            c.env_remove(v);
        }
        let o = c
            .env("FUTURIST", env!("CARGO_BIN_EXE_futurist"))
            .env("SLURM_ARRAY_TASK_ID", id.to_string())
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_MAX", "3")
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .output()
            .unwrap();
        assert!(o.status.success(), "task {id}: {}", stderr(&o));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let t = std::time::Instant::now();
    let first = task(1);
    assert!(
        first.contains("shard 1/3 from SLURM_ARRAY_TASK_ID=1"),
        "{first}"
    );
    task(2);
    // A collect of a partly finished batch works, says so and exits 1.
    let o = run_with(a, &["batch", "jobs.toml", "--collect"], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("9 jobs: 6 ok, 0 failed, 3 missing") && text.contains("not finished"),
        "{text}"
    );
    let partial = index_without_timings(a);
    assert_eq!(partial["complete"], false);
    let missing: Vec<&str> = partial["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|j| j["status"] == "missing")
        .map(|j| j["name"].as_str().unwrap())
        .collect();
    // Task 3 of 3 owns the jobs at positions 2, 5 and 8.
    assert_eq!(missing, ["still-3", "move-3", "spin-3"]);
    assert!(
        std::fs::read_to_string(a.join("gallery.html"))
            .unwrap()
            .contains("This batch is not finished")
    );
    task(3);
    let o = run_with(a, &["batch", "jobs.toml", "--collect"], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let sharded_time = t.elapsed();
    // The same batch in one run, collected.
    let t = std::time::Instant::now();
    let o = run_with(b, &["batch", "jobs.toml", "-q"], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run_with(b, &["batch", "jobs.toml", "--collect", "-q"], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    eprintln!(
        "sharded {:.1} s, unsharded {:.1} s",
        sharded_time.as_secs_f64(),
        t.elapsed().as_secs_f64()
    );
    // Same files, byte for byte (outputs, previews, recipes, gallery, contact
    // sheet); the same index apart from timings.
    let (fa, fb) = (files_under(a), files_under(b));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    for (k, v) in &fa {
        assert!(
            fb[k] == *v,
            "{k} differs between the sharded and the whole run"
        );
    }
    let (ia, ib) = (index_without_timings(a), index_without_timings(b));
    assert_eq!(ia, ib);
    // The index itself: every job ok, every hash that of the file now, the
    // turntable's views and the collect-rendered previews present.
    assert_eq!(ia["complete"], true);
    assert_eq!(ia["counts"]["ok"], 9);
    assert_eq!(
        ia["settings"],
        serde_json::json!(["bridge", "count", "input", "turntable"])
    );
    let jobs = ia["jobs"].as_array().unwrap();
    let names: Vec<&str> = jobs.iter().map(|j| j["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "still-1", "still-2", "still-3", "move-1", "move-2", "move-3", "spin-1", "spin-2",
            "spin-3"
        ]
    );
    for j in jobs {
        for f in j["outputs"]
            .as_array()
            .unwrap()
            .iter()
            .chain(j["preview"].as_array().unwrap())
        {
            let bytes = std::fs::read(a.join(f["path"].as_str().unwrap())).unwrap();
            assert_eq!(f["sha256"].as_str().unwrap(), sha256_hex(&bytes), "{f}");
        }
        let mesh = &j["mesh"];
        assert!(mesh["triangles"].as_u64().unwrap() > 100, "{j}");
        assert_eq!(mesh["size_mm"].as_array().unwrap().len(), 3);
        assert!(mesh["volume_mm3"].as_f64().unwrap() > 0.0);
        assert!(a.join(j["recipe_file"].as_str().unwrap()).is_file());
    }
    // Bodies: the still ball is one body whatever the count; 0.5 m of motion
    // for a 0.2 m ball gives separate copies, kept apart (`bridge = false`).
    let bodies = |name: &str| {
        jobs.iter().find(|j| j["name"] == name).unwrap()["mesh"]["bodies"]
            .as_u64()
            .unwrap()
    };
    assert_eq!(bodies("still-3"), 1);
    assert_eq!(bodies("move-3"), 3);
    let spin = jobs.iter().find(|j| j["name"] == "spin-2").unwrap();
    assert_eq!(spin["outputs"].as_array().unwrap().len(), 2);
    assert_eq!(spin["preview"].as_array().unwrap().len(), 2, "two views");
    assert_eq!(spin["preview_by_collect"], false);
    assert_eq!(
        jobs[0]["preview"][0]["path"], "previews/0000-still-1.png",
        "collect renders a preview for a job without one"
    );
    // A job's recipe file makes the job again, byte for byte.
    let again = a.join("again");
    std::fs::create_dir(&again).unwrap();
    let recipe = a.join(jobs[4]["recipe_file"].as_str().unwrap());
    let out = again.join("x.stl");
    let o = run_with(
        a,
        &[
            "sculpt",
            "--recipe",
            recipe.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "-q",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        sha256_hex(&std::fs::read(&out).unwrap()),
        jobs[4]["outputs"][0]["sha256"].as_str().unwrap()
    );
    // Collecting again changes nothing, and keeps the previews it rendered
    // (the same file, not a new one) while their outputs are unchanged.
    use std::os::unix::fs::MetadataExt;
    let inode = |p: &Path| std::fs::metadata(p).unwrap().ino();
    let kept = a.join("previews/0000-still-1.png");
    let redrawn = a.join("previews/0001-still-2.png");
    let (kept_before, redrawn_before) = (inode(&kept), inode(&redrawn));
    std::fs::write(&redrawn, b"not a picture").unwrap();
    let before = files_under(a);
    let o = run_with(a, &["batch", "jobs.toml", "--collect", "-q"], &[]);
    assert!(o.status.success());
    let after = files_under(a);
    assert_eq!(
        inode(&kept),
        kept_before,
        "an unchanged preview was rendered again"
    );
    assert_ne!(inode(&redrawn), redrawn_before);
    for (k, v) in &after {
        if k != "previews/0001-still-2.png" {
            assert!(before[k] == *v, "a second collect changed {k}");
        }
    }
    assert_eq!(
        after["previews/0001-still-2.png"], fb["previews/0001-still-2.png"],
        "a damaged preview is drawn again"
    );
    // A single sculpt still refuses a missing folder.
    let o = run_with(a, &["sculpt", "ball.glb", "-o", "nowhere/x.stl", "-q"], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
}

/// A batch with one broken input, run and collected in `dir`; then one of
/// its outputs damaged so a job is stale.
fn failed_and_stale_batch(dir: &Path) -> serde_json::Value {
    ball_glb(dir, "ball.glb", 0.4);
    std::fs::write(dir.join("broken.glb"), b"glTF broken").unwrap();
    std::fs::write(
        dir.join("jobs.toml"),
        "[base]\ninput = \"ball.glb\"\nresolution = 48\nmin_wall = 0\noutput = \"out/{name}.stl\"\n\n[[job]]\nname = \"one\"\ncount = 1\n\n[[job]]\nname = \"two\"\ncount = 2\npreview = \"out/two.png\"\nturntable = 3\n\n[[job]]\nname = \"three\"\ncount = 3\n\n[[job]]\nname = \"broken\"\ninput = \"broken.glb\"\n\n[[job]]\nname = \"four\"\ncount = 4\n",
    )
    .unwrap();
    let o = run_with(dir, &["batch", "jobs.toml", "--json"], &[]);
    assert_eq!(o.status.code(), Some(1), "one job fails: {}", stderr(&o));
    // Damage one output: that job is now stale.
    std::fs::write(dir.join("out/three.stl"), b"not the sculpture").unwrap();
    let o = run_with(dir, &["batch", "jobs.toml", "--collect", "--json"], &[]);
    assert_eq!(o.status.code(), Some(1));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["counts"]["failed"], 1);
    assert_eq!(summary["counts"]["stale"], 1);
    assert_eq!(summary["complete"], false);
    serde_json::from_str(&std::fs::read_to_string(dir.join("index.json")).unwrap()).unwrap()
}

#[test]
fn a_failed_job_shows_in_the_index_the_gallery_and_the_contact_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let index = failed_and_stale_batch(d);
    let jobs = index["jobs"].as_array().unwrap();
    let broken = &jobs[3];
    assert_eq!(broken["name"], "broken");
    assert_eq!(broken["status"], "failed");
    assert!(
        broken["detail"].as_str().unwrap().contains("broken.glb"),
        "{broken}"
    );
    assert!(broken["mesh"].is_null() && broken["preview"].as_array().unwrap().is_empty());
    assert_eq!(broken["failure_record"], "out/broken.stl.failed.json");
    let three = &jobs[2];
    assert_eq!(three["status"], "stale");
    assert!(
        three["detail"].as_str().unwrap().contains("changed"),
        "{three}"
    );
    assert_eq!(
        jobs.iter().filter(|j| j["status"] == "ok").count(),
        3,
        "{index}"
    );
    let html = std::fs::read_to_string(d.join("gallery.html")).unwrap();
    assert!(html.contains("<article class=\"card failed\" data-index=\"3\" data-name=\"broken\" data-status=\"failed\""));
    assert!(html.contains("FAILED") && html.contains("truncated GLB"));
    assert!(html.contains("data-status=\"stale\""));
    // Self-contained: nothing fetched from anywhere.
    for bad in ["http://", "https://", "<link", "@import", "src=\"/"] {
        assert!(!html.contains(bad), "gallery.html contains {bad}");
    }
    // The contact sheet: 5 cells of 200 pixels in 3 columns (6-pixel gaps,
    // 22-pixel name strips); the failed job's (the 4th: first column, second
    // row) is red.
    let (w, h, rgb) = decode(&d.join("contact-sheet.png"));
    assert_eq!((w, h), (3 * 206 + 6, 2 * 228 + 6));
    let at = |x: usize, y: usize| &rgb[(y * w as usize + x) * 3..][..3];
    let red = at(6 + 20, 6 + 228 + 20);
    assert!(red[0] > 200 && red[1] < 180, "failed cell: {red:?}");
    let first = at(6 + 20, 6 + 20);
    assert!(first[0] < 200 || first[1] >= 180, "ok cell: {first:?}");
    // A resume reruns the stale and the failed job only.
    let o = run_with(d, &["batch", "jobs.toml", "--resume", "--json"], &[]);
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ran: Vec<&str> = r["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|j| j["status"] != "skipped")
        .map(|j| j["name"].as_str().unwrap())
        .collect();
    assert_eq!(ran, ["three", "broken"]);
    // A failed job whose settings changed since is stale, not failed: it has
    // not been run as it stands.
    let text = std::fs::read_to_string(d.join("jobs.toml")).unwrap();
    std::fs::write(
        d.join("jobs.toml"),
        text.replace(
            "input = \"broken.glb\"",
            "input = \"broken.glb\"\ncount = 2",
        ),
    )
    .unwrap();
    let o = run_with(d, &["batch", "jobs.toml", "--collect", "--json"], &[]);
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = &r["problems"][0];
    assert_eq!(
        (p["name"].as_str(), p["status"].as_str()),
        (Some("broken"), Some("stale"))
    );
    assert!(
        p["detail"].as_str().unwrap().contains("other settings"),
        "{p}"
    );
}

fn decode(p: &Path) -> (u32, u32, Vec<u8>) {
    let bytes = std::fs::read(p).unwrap();
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Runs headless Chromium with `args` (a fresh profile, no network
/// services), killing it after two minutes.
fn browse(browser: &Path, args: &[String]) -> Output {
    let profile = tempfile::tempdir().unwrap();
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start chromium");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("chromium did not finish in two minutes: {args:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn the_gallery_works_in_headless_chromium() {
    let Some(browser) = chromium() else {
        if std::env::var(SKIP_BROWSER).is_ok_and(|v| v == "1") {
            eprintln!("skipped: no chromium and {SKIP_BROWSER}=1");
            return;
        }
        panic!(
            "the gallery test needs headless Chromium: apt-get install chromium (it is on the README's apt line), point FUTURIST_CHROMIUM at a Chromium binary, or set {SKIP_BROWSER}=1 to skip this test"
        );
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    failed_and_stale_batch(d);
    let url = format!("file://{}/gallery.html", d.display());
    // The page checks itself (#selftest) once every image has loaded; the
    // virtual time budget lets it finish before the DOM is dumped.
    let t = std::time::Instant::now();
    let o = browse(
        &browser,
        &[
            "--virtual-time-budget=20000".into(),
            "--dump-dom".into(),
            format!("{url}#selftest"),
        ],
    );
    let dom = String::from_utf8_lossy(&o.stdout);
    let start = dom.find("<pre id=\"selftest\">").unwrap_or_else(|| {
        panic!(
            "no self-test in chromium's DOM (exit {:?}): {}",
            o.status,
            stderr(&o)
        )
    }) + "<pre id=\"selftest\">".len();
    let end = start + dom[start..].find("</pre>").unwrap();
    let text = dom[start..end]
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    let r: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("self-test result is not JSON ({e}): {text:?}"));
    eprintln!(
        "gallery self-test in {:.1} s: {r}",
        t.elapsed().as_secs_f64()
    );
    assert_eq!(r["cards"], 5, "{r}");
    // Four ok or stale cards with pictures: one each, three for the turntable;
    // the stale one's damaged STL gets none.
    assert_eq!(r["images"], 5, "{r}");
    assert_eq!(r["images_loaded"], r["images"], "{r}");
    assert_eq!(r["statuses"]["failed"], 1, "{r}");
    assert_eq!(r["statuses"]["stale"], 1, "{r}");
    // 6 fixed sort keys + count, input and turntable, both directions.
    assert_eq!(r["sort_checks"], 18, "{r}");
    assert!(r["filter_checks"].as_u64().unwrap() >= 8, "{r}");
    assert_eq!(r["sort_failures"], serde_json::json!([]), "{r}");
    assert_eq!(r["filter_failures"], serde_json::json!([]), "{r}");
    assert_eq!(r["pass"], true, "{r}");
    assert!(dom.contains("data-selftest=\"pass\""));
    // A screenshot (kept in the target folder for a look).
    let shot = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gallery.png");
    let _ = std::fs::remove_file(&shot);
    let o = browse(
        &browser,
        &[
            "--window-size=1280,900".into(),
            format!("--screenshot={}", shot.display()),
            url,
        ],
    );
    assert!(shot.is_file(), "no screenshot: {}", stderr(&o));
    let bytes = std::fs::read(&shot).unwrap();
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    assert_eq!(
        (reader.info().width, reader.info().height),
        (1280, 900),
        "screenshot size"
    );
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    let distinct: std::collections::HashSet<&[u8]> = buf[..info.buffer_size()]
        .chunks_exact(px)
        .step_by(97)
        .collect();
    assert!(
        distinct.len() > 200,
        "the screenshot looks blank ({} colours)",
        distinct.len()
    );
    eprintln!("screenshot: {}", shot.display());
}

#[test]
fn the_kubernetes_example_keeps_its_counts_together() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let job = std::fs::read_to_string(root.join("examples/k8s/batch-job.yaml")).unwrap();
    let completions: usize = job
        .lines()
        .find_map(|l| l.trim().strip_prefix("completions:"))
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!(job.contains("completionMode: Indexed"));
    assert!(
        job.contains(&format!("\"--shard\", \"auto/{completions}\"")),
        "the shard count in the command must equal completions ({completions})"
    );
    assert!(job.contains("ReadWriteMany"));
    let collect = std::fs::read_to_string(root.join("examples/k8s/collect-job.yaml")).unwrap();
    assert!(collect.contains("\"--collect\""));
    // The Dockerfile's runtime stage installs the libraries the binary links.
    let docker = std::fs::read_to_string(root.join("Dockerfile")).unwrap();
    assert!(docker.contains("FROM debian:12-slim") && docker.contains("libopenvdb10.0"));
}
