//! A batch shard stopped as schedulers stop one: preempted (SIGTERM, then
//! SIGKILL after a grace period) and killed outright (SIGKILL, a node that
//! dies) at ten points spread over a measured run. Each time the batch run
//! again with `--resume` finishes with the unkilled run's bytes, nothing done
//! twice and no file half-written; a file visible after the kill is whole.

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use common::*;

const JOBS: usize = 3;

/// `futurist batch DIR/jobs.toml --resume`, started.
fn start(dir: &Path, slow_write_ms: Option<u64>) -> Child {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_futurist"));
    cmd.args(["-q", "batch"])
        .arg(dir.join("jobs.toml"))
        .arg("--resume")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped());
    if let Some(ms) = slow_write_ms {
        cmd.env("FUTURIST_TEST_SLOW_WRITE_MS", ms.to_string());
    }
    cmd.spawn().unwrap()
}

fn signal(child: &Child, sig: i32) {
    unsafe { libc::kill(child.id() as i32, sig) };
}

/// After a kill: every visible sculpture and preview is whole (has the
/// reference's bytes); the manifests as they are.
fn after_kill(
    dir: &Path,
    expected: &BTreeMap<String, String>,
    what: &str,
) -> BTreeMap<String, Vec<u8>> {
    for (name, hash) in output_hashes(dir) {
        assert_eq!(
            Some(&hash),
            expected.get(&name),
            "{what}: {name} is not whole"
        );
    }
    manifests(dir)
}

/// Runs the batch again to the end: the reference's bytes, the manifests
/// written before the kill untouched, no temporary file left.
fn resume(
    dir: &Path,
    expected: &BTreeMap<String, String>,
    before: &BTreeMap<String, Vec<u8>>,
    what: &str,
) {
    let out = start(dir, None).wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        &output_hashes(dir),
        expected,
        "{what}: outputs after --resume"
    );
    let after = manifests(dir);
    assert_eq!(after.len(), JOBS, "{what}");
    for (name, bytes) in before {
        assert_eq!(
            Some(bytes),
            after.get(name),
            "{what}: {name} was done twice"
        );
    }
    assert_eq!(
        temporaries(dir),
        Vec::<String>::new(),
        "{what}: temporary files left"
    );
}

/// SIGTERM mid-write, SIGKILL 5 s later if it still runs.
fn preempted(root: &Path, expected: &BTreeMap<String, String>) {
    let dir = root.join("preempted");
    walk_batch(&dir, JOBS, 60);
    let mut child = start(&dir, Some(1000));
    let t = Instant::now();
    while manifests(&dir).is_empty() {
        assert!(t.elapsed() < Duration::from_secs(120), "no job finished");
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, libc::SIGTERM);
    let t = Instant::now();
    while child.try_wait().unwrap().is_none() && t.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(20));
    }
    signal(&child, libc::SIGKILL);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "SIGTERM is handled: {out:?}");
    assert_eq!(
        temporaries(&dir),
        Vec::<String>::new(),
        "SIGTERM left temporary files"
    );
    let before = after_kill(&dir, expected, "preempted");
    assert!(before.len() < JOBS, "the batch ended before the SIGTERM");
    resume(&dir, expected, &before, "preempted");
}

#[test]
fn a_killed_or_preempted_shard_loses_nothing_and_does_nothing_twice() {
    let root = tempfile::tempdir().unwrap();
    let reference = root.path().join("reference");
    walk_batch(&reference, JOBS, 60);
    let t = Instant::now();
    let out = start(&reference, None).wait_with_output().unwrap();
    let run = t.elapsed();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let expected = output_hashes(&reference);
    assert_eq!(expected.len(), 2 * JOBS);

    preempted(root.path(), &expected);

    let mut done_at_kill = Vec::new();
    for k in 1..=10u32 {
        let what = format!("SIGKILL at {k}/11 of {run:?}");
        let dir = root.path().join(format!("kill-{k}"));
        walk_batch(&dir, JOBS, 60);
        let mut child = start(&dir, None);
        std::thread::sleep(run * k / 11);
        signal(&child, libc::SIGKILL);
        let _ = child.wait();
        let before = after_kill(&dir, &expected, &what);
        done_at_kill.push(before.len());
        resume(&dir, &expected, &before, &what);
    }
    // The kill points spread over the run: some before any job was done,
    // some between jobs.
    assert!(
        done_at_kill.first() < done_at_kill.last()
            && done_at_kill.iter().any(|&n| n > 0 && n < JOBS),
        "jobs done at the ten kills: {done_at_kill:?}"
    );
}
