//! A real Slurm: munge and a one-node cluster on localhost (slurmctld and
//! slurmd from Debian's `slurm-wlm`, a generated `slurm.conf` with this
//! machine's CPUs), `examples/slurm/batch.sbatch` submitted unchanged as a
//! job array, the collect step chained with `--dependency=afterany`, and an
//! array task cancelled mid-run and resubmitted.
//!
//! Needs root to start the daemons: elsewhere it says so in one line and
//! passes. As root without Slurm it fails naming the packages, unless
//! `FUTURIST_SKIP_SLURM_TEST=1`. Every daemon it starts is stopped when it
//! ends, passed or failed (its own munged socket, its own ports).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::*;

/// A running one-node cluster in a temporary folder.
struct Cluster {
    dir: tempfile::TempDir,
    conf: PathBuf,
}

/// A port nobody listens on now.
fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

/// The machine's memory in MB, half of it offered to the node.
fn node_memory_mb() -> u64 {
    let info = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
    let kb: u64 = info
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(4 << 20);
    kb / 2048
}

fn slurm_conf(dir: &Path) -> String {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let d = dir.display();
    format!(
        "ClusterName=futurist-test\nSlurmctldHost=localhost\nSlurmUser=root\nSlurmdUser=root\n\
         AuthType=auth/munge\nAuthInfo=socket={d}/munge.sock\n\
         ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
         SelectType=select/cons_tres\nSelectTypeParameters=CR_Core_Memory\n\
         MpiDefault=none\nReturnToService=2\nKillWait=5\nMinJobAge=600\n\
         StateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\n\
         SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
         SlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\n\
         SlurmctldPort={}\nSlurmdPort={}\n\
         JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n\
         NodeName=localhost CPUs={cpus} RealMemory={} State=UNKNOWN\n\
         PartitionName=main Nodes=localhost Default=YES MaxTime=INFINITE State=UP\n",
        free_port(),
        free_port(),
        node_memory_mb()
    )
}

impl Cluster {
    /// Starts munged, slurmctld and slurmd; `None` (test skipped) when not root.
    fn start() -> Option<Cluster> {
        if unsafe { libc::geteuid() } != 0 {
            eprintln!("slurm test skipped: it needs root to start munged, slurmctld and slurmd");
            return None;
        }
        if Command::new("slurmctld").arg("-V").output().is_err() {
            if std::env::var_os("FUTURIST_SKIP_SLURM_TEST").is_some() {
                eprintln!("slurm test skipped: FUTURIST_SKIP_SLURM_TEST is set");
                return None;
            }
            panic!("no slurmctld: install slurm-wlm and munge (the README's apt line)");
        }
        let dir = tempfile::Builder::new()
            .prefix("futurist-slurm")
            .tempdir()
            .unwrap();
        let d = dir.path();
        for sub in ["state", "spool"] {
            std::fs::create_dir_all(d.join(sub)).unwrap();
        }
        let conf = d.join("slurm.conf");
        std::fs::write(&conf, slurm_conf(d)).unwrap();
        let cluster = Cluster { dir, conf };
        cluster.start_daemons();
        Some(cluster)
    }

    fn start_daemons(&self) {
        let d = self.dir.path();
        let key = d.join("munge.key");
        run_ok(
            Command::new("mungekey")
                .arg("--create")
                .arg(format!("--keyfile={}", key.display())),
        );
        run_ok(
            Command::new("munged").arg("--force").args(
                [
                    ("socket", "munge.sock"),
                    ("pid-file", "munged.pid"),
                    ("log-file", "munged.log"),
                    ("seed-file", "munged.seed"),
                    ("key-file", "munge.key"),
                ]
                .map(|(k, f)| format!("--{k}={}", d.join(f).display())),
            ),
        );
        run_ok(Command::new("slurmctld").arg("-f").arg(&self.conf));
        run_ok(
            Command::new("slurmd")
                .arg("-f")
                .arg(&self.conf)
                .args(["-N", "localhost"]),
        );
        let t = Instant::now();
        while !self.slurm("sinfo", &["-h", "-o", "%T"]).contains("idle") {
            assert!(
                t.elapsed() < Duration::from_secs(60),
                "the node did not come up: {}",
                std::fs::read_to_string(d.join("slurmctld.log")).unwrap_or_default()
            );
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    /// Runs a Slurm client command against this cluster; its stdout.
    fn slurm(&self, prog: &str, args: &[&str]) -> String {
        let out = Command::new(prog)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).trim().to_string()
    }

    /// `sbatch --parsable ARGS` from `dir` with `futurist` as `FUTURIST`; the job id.
    fn sbatch(&self, dir: &Path, args: &[&str], env: &str) -> String {
        let export = format!(
            "--export=ALL,FUTURIST={}{env}",
            env!("CARGO_BIN_EXE_futurist")
        );
        run_ok(
            Command::new("sbatch")
                .arg("--parsable")
                .arg(export)
                .args(args)
                .current_dir(dir)
                .env("SLURM_CONF", &self.conf),
        )
    }

    /// The states of job `id`'s tasks (COMPLETED, CANCELLED, ...).
    fn states(&self, id: &str) -> Vec<String> {
        let text = self.slurm("scontrol", &["-o", "show", "job", id]);
        text.lines()
            .filter_map(|l| {
                l.split_whitespace()
                    .find_map(|w| w.strip_prefix("JobState="))
            })
            .map(str::to_string)
            .collect()
    }

    /// Waits (at most `limit`) until no task of job `id` is pending or running.
    fn wait(&self, id: &str, limit: Duration) {
        let t = Instant::now();
        while !self.slurm("squeue", &["-h", "-j", id]).is_empty() {
            assert!(t.elapsed() < limit, "job {id} still queued after {limit:?}");
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = self.slurm("scontrol", &["shutdown"]);
        let d = self.dir.path();
        for pid_file in ["slurmd.pid", "slurmctld.pid", "munged.pid"] {
            let pid = std::fs::read_to_string(d.join(pid_file)).unwrap_or_default();
            let Ok(pid) = pid.trim().parse::<i32>() else {
                continue;
            };
            let t = Instant::now();
            while unsafe { libc::kill(pid, 0) } == 0 && t.elapsed() < Duration::from_secs(10) {
                if pid_file == "munged.pid" || t.elapsed() > Duration::from_secs(5) {
                    unsafe { libc::kill(pid, libc::SIGTERM) };
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    }
}

fn script() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/slurm/batch.sbatch")
        .display()
        .to_string()
}

/// The number of "ok" job lines in the tasks' Slurm output files.
fn jobs_done(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".out"))
        .map(|e| std::fs::read_to_string(e.path()).unwrap_or_default())
        .map(|t| t.lines().filter(|l| l.contains(" ok: ")).count())
        .sum()
}

const JOBS: usize = 6;

/// `--collect` as a job that waits for `after`; checks index and gallery.
fn collect(cluster: &Cluster, dir: &Path, after: &str) {
    let wrap = format!(
        "{} batch jobs.toml --collect",
        env!("CARGO_BIN_EXE_futurist")
    );
    let id = cluster.sbatch(
        dir,
        &[
            &format!("--dependency=afterany:{after}"),
            "--output=collect.out",
            "--wrap",
            &wrap,
        ],
        "",
    );
    cluster.wait(&id, Duration::from_secs(60));
    assert_eq!(cluster.states(&id), ["COMPLETED"], "collect job");
    let index: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("index.json")).unwrap()).unwrap();
    let jobs = index["jobs"].as_array().expect("index.json has jobs");
    assert_eq!(jobs.len(), JOBS);
    assert!(jobs.iter().all(|j| j["status"] == "ok"), "{index}");
    let gallery = std::fs::read_to_string(dir.join("gallery.html")).unwrap();
    for j in jobs {
        let name = j["name"].as_str().unwrap();
        assert!(gallery.contains(name), "gallery has no card for {name}");
    }
    assert!(dir.join("contact-sheet.png").is_file());
}

#[test]
fn a_job_array_on_slurm_matches_an_unsharded_run_even_after_a_cancel() {
    let Some(cluster) = Cluster::start() else {
        return;
    };
    let work = tempfile::tempdir().unwrap();
    let reference = work.path().join("reference");
    let file = walk_batch(&reference, JOBS, 70);
    let expected = unsharded_hashes(&file, JOBS);

    // Three array tasks of one CPU each: two run side by side on two CPUs.
    let array = work.path().join("array");
    walk_batch(&array, JOBS, 70);
    let submit = [
        "--array=0-2",
        "--cpus-per-task=1",
        "--mem=1G",
        &script(),
        "jobs.toml",
    ];
    let id = cluster.sbatch(&array, &submit, "");
    collect(&cluster, &array, &id);
    assert_eq!(cluster.states(&id), ["COMPLETED"; 3]);
    assert_eq!(output_hashes(&array), expected);
    assert_eq!(jobs_done(&array), JOBS, "every job ran once");

    cancelled_and_resumed(&cluster, &work.path().join("cancelled"), &expected);
}

/// Task 0 of two is cancelled (SIGTERM, then SIGKILL) mid-write; the same
/// array submitted again finishes the batch with nothing done twice.
fn cancelled_and_resumed(
    cluster: &Cluster,
    dir: &Path,
    expected: &std::collections::BTreeMap<String, String>,
) {
    walk_batch(dir, JOBS, 70);
    let submit = [
        "--array=0-1",
        "--cpus-per-task=1",
        "--mem=1G",
        &script(),
        "jobs.toml",
    ];
    // Every write holds its temporary file 1.5 s: the cancel lands mid-write.
    let id = cluster.sbatch(dir, &submit, ",FUTURIST_TEST_SLOW_WRITE_MS=1500");
    let first_of_task_0 = "walk-2.stl.manifest.json";
    let t = Instant::now();
    while !dir.join("out").join(first_of_task_0).exists() {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "task 0 wrote nothing"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    cluster.slurm("scancel", &[&format!("{id}_0")]);
    cluster.wait(&id, Duration::from_secs(120));
    let states = cluster.states(&id);
    assert!(states.contains(&"CANCELLED".to_string()), "{states:?}");
    let log = std::fs::read_to_string(dir.join(format!("futurist-{id}_0.out"))).unwrap();
    assert!(
        log.contains("interrupted; no partial output was left"),
        "task 0 was not stopped by Slurm's SIGTERM mid-run: {log}"
    );
    assert_eq!(temporaries(dir), Vec::<String>::new(), "half-written files");
    for (name, hash) in output_hashes(dir) {
        assert_eq!(Some(&hash), expected.get(&name), "{name} after the cancel");
    }
    let before = manifests(dir);
    assert!(
        !before.is_empty() && before.len() < JOBS,
        "{:?}",
        before.keys()
    );

    let again = cluster.sbatch(dir, &submit, "");
    collect(cluster, dir, &again);
    assert_eq!(&output_hashes(dir), expected);
    let after = manifests(dir);
    for (name, bytes) in &before {
        assert_eq!(Some(bytes), after.get(name), "{name} was done twice");
    }
    assert_eq!(after.len(), JOBS);
}
