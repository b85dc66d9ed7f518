//! The command line on a terminal: progress bars (drawn only when stderr is
//! a terminal, under a pseudo-terminal from util-linux's `script`), and
//! Ctrl-C (SIGINT), which must leave no partial output behind.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

/// Runs `args` under a pseudo-terminal; returns (exit code, everything the
/// terminal showed).
fn on_a_terminal(args: &[&str]) -> (Option<i32>, String) {
    let quote = |a: &str| format!("'{}'", a.replace('\'', r"'\''"));
    let line: Vec<String> = std::iter::once(env!("CARGO_BIN_EXE_futurist"))
        .chain(args.iter().copied())
        .map(quote)
        .collect();
    let o = Command::new("script")
        .args(["-qfec", &line.join(" "), "/dev/null"])
        .stdin(Stdio::null())
        .output()
        .expect("util-linux `script` (Debian's bsdutils, an essential package)");
    let mut text = String::from_utf8_lossy(&o.stdout).into_owned();
    text.push_str(&String::from_utf8_lossy(&o.stderr));
    (o.status.code(), text)
}

fn walk() -> String {
    data("CesiumMan/CesiumMan.glb").display().to_string()
}

#[test]
fn sculpt_shows_stage_bars_on_a_terminal_only() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("walk.stl");
    let args = [
        "sculpt",
        &walk(),
        "--count",
        "6",
        "--resolution",
        "150",
        "-o",
        out.to_str().unwrap(),
    ];
    let (code, shown) = on_a_terminal(&args);
    assert_eq!(code, Some(0), "{shown}");
    // The stages are named as they begin, with a bar and a percentage
    // where known (rasterising is over within a redraw interval here).
    for stage in ["rasterise [", "check     ["] {
        assert!(shown.contains(stage), "no {stage:?} in {shown:?}");
    }
    assert!(shown.contains("%"), "{shown:?}");
    // The bar is cleared before a message, so each message starts a line clean.
    assert!(shown.contains("wrote "), "{shown:?}");
    for (at, _) in shown
        .match_indices("wrote ")
        .chain(shown.match_indices("futurist: warning"))
    {
        let before = &shown[..at];
        assert!(
            before.ends_with("\x1b[2K") || before.ends_with('\n'),
            "message mixed with the bar: {:?}",
            &before[before.len().saturating_sub(60)..]
        );
    }
    // Not a terminal (a pipe): no bar, no escape codes.
    std::fs::remove_file(&out).unwrap();
    let o = futurist(&args);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !err.contains("rasterise") && !err.contains('\x1b'),
        "{err:?}"
    );
    // --quiet on a terminal: nothing but what was asked.
    std::fs::remove_file(&out).unwrap();
    let mut quiet = args.to_vec();
    quiet.push("--quiet");
    let (code, shown) = on_a_terminal(&quiet);
    assert_eq!(code, Some(0));
    assert!(
        !shown.contains("rasterise") && !shown.contains('\x1b'),
        "{shown:?}"
    );
}

#[test]
fn batch_shows_a_job_bar_on_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let jobs = dir.path().join("jobs.toml");
    std::fs::write(
        &jobs,
        format!(
            "[base]\ninput = {:?}\nresolution = 80\nmin_wall = 0\n\n[[job]]\nname = \"a\"\ncount = 2\noutput = \"a.stl\"\n\n[[job]]\nname = \"b\"\ncount = 3\noutput = \"b.stl\"\n",
            walk()
        ),
    )
    .unwrap();
    let (code, shown) = on_a_terminal(&["batch", jobs.to_str().unwrap(), "--jobs", "1"]);
    assert_eq!(code, Some(0), "{shown}");
    assert!(shown.contains("batch 0/2 ["), "{shown:?}");
    assert!(
        shown.contains("[1/2] a ok") && shown.contains("[2/2] b ok"),
        "{shown:?}"
    );
    assert!(dir.path().join("a.stl").exists() && dir.path().join("b.stl").exists());
}

/// Sends SIGINT, as Ctrl-C on a terminal does.
fn interrupt(child: &std::process::Child) {
    let pid = i32::try_from(child.id()).unwrap();
    // SAFETY: kill(2) on our own child's pid, with a valid signal number.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
}

fn entries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn ctrl_c_while_writing_leaves_no_partial_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("walk.stl");
    let mut child = Command::new(env!("CARGO_BIN_EXE_futurist"))
        .args(["sculpt", &walk(), "--count", "2", "--resolution", "80"])
        .args(["--min-wall", "0", "-o", out.to_str().unwrap()])
        // Holds the written temporary file 20 s before the rename.
        .env("FUTURIST_TEST_SLOW_WRITE_MS", "20000")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let temp = loop {
        let names = entries(dir.path());
        if let Some(t) = names.iter().find(|n| n.starts_with(".walk.stl.")) {
            break t.clone();
        }
        assert!(
            start.elapsed() < Duration::from_secs(60) && child.try_wait().unwrap().is_none(),
            "the temporary output never appeared: {names:?}"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(temp.ends_with(".tmp.stl"), "{temp}");
    interrupt(&child);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("interrupted"), "{err}");
    assert_eq!(entries(dir.path()), Vec::<String>::new(), "left behind");
    assert!(
        start.elapsed() < Duration::from_secs(15),
        "did not stop promptly"
    );
}

/// Starts `futurist ARGS`, sends Ctrl-C 700 ms in (mid-computation: the
/// job takes several seconds), and asserts it exits 130 within 2 s.
fn interrupted_run(args: &[&str]) {
    let child = Command::new(env!("CARGO_BIN_EXE_futurist"))
        .args(args)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    let start = Instant::now();
    interrupt(&child);
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        start.elapsed() < Duration::from_secs(2),
        "took {:?}",
        start.elapsed()
    );
}

#[test]
fn ctrl_c_while_computing_stops_at_once_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("walk.3mf");
    let w = walk();
    interrupted_run(&[
        "sculpt",
        &w,
        "--count",
        "24",
        "--resolution",
        "400",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(entries(dir.path()), Vec::<String>::new());
}

#[test]
fn ctrl_c_during_a_composition_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("crowd.toml");
    std::fs::write(
        &recipe,
        format!(
            "input = {:?}\noutput = \"crowd.stl\"\ncount = 24\nresolution = 400\n\n[[place]]\n\n[[place]]\noffset = [60, 0, 0]\n",
            walk()
        ),
    )
    .unwrap();
    interrupted_run(&["sculpt", "--recipe", recipe.to_str().unwrap()]);
    assert_eq!(entries(dir.path()), vec!["crowd.toml".to_string()]);
}

#[test]
fn a_cancelled_library_job_stops_with_cancelled() {
    let scene = futurist::scene::load_path(Path::new(&walk())).unwrap();
    let settings = futurist::sculpt::Settings {
        technique: futurist::sculpt::Technique::Temporal(futurist::technique::temporal::Settings {
            steps: futurist::technique::temporal::Steps::Count(24),
            ..Default::default()
        }),
        detail: futurist::sculpt::Detail::Resolution(400),
        ..Default::default()
    };
    let progress = futurist::progress::Progress::new();
    let start = Instant::now();
    std::thread::scope(|sc| {
        sc.spawn(|| {
            std::thread::sleep(Duration::from_millis(500));
            progress.cancel();
        });
        let r = futurist::sculpt::sculpt(&scene, &settings, &progress);
        assert!(
            matches!(r, Err(futurist::Error::Cancelled)),
            "{:?}",
            r.err()
        );
    });
    // The whole job takes several seconds; it stops within one of the cancel.
    assert!(
        start.elapsed() < Duration::from_secs(3),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn output_into_a_closed_pipe_ends_quietly_without_a_panic() {
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_futurist"))
        .args([
            "inspect",
            common::data("RecursiveSkeletons/RecursiveSkeletons.glb")
                .to_str()
                .unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The reader goes away before anything is read (`futurist inspect | head`).
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_ne!(out.status.code(), Some(101), "{err}");
}
