//! `futurist batch JOBS.toml`: many sculptures, each with a manifest.
//!
//! A job file holds `[[job]]` tables (recipe keys plus an optional `name`),
//! an optional `[base]` recipe every job starts from, and an optional
//! `[sweep]` table of arrays whose every combination is applied to every job
//! (e.g. `seed = [1, 2, 3]`, `clip = ["Walk", "Run"]`). `{name}`, `{index}` and
//! `{KEY}` in string values are replaced by the job's name, index and values.
//! Jobs run `--jobs N` at a time; one failure never stops the others.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{Context, Result, bail};
use clap::CommandFactory;
use futurist::progress::Progress;
use sha2::{Digest, Sha256};

use super::recipe;

/// One expanded job.
#[derive(Debug, Clone)]
pub struct Job {
    /// Position in the expanded list (0-based).
    pub index: usize,
    /// Name.
    pub name: String,
    /// Recipe keys and values (with placeholders filled).
    pub table: toml::Table,
}

fn fill(v: &toml::Value, vars: &[(String, String)]) -> toml::Value {
    match v {
        toml::Value::String(s) => {
            let mut s = s.clone();
            for (k, val) in vars {
                s = s.replace(&format!("{{{k}}}"), val);
            }
            toml::Value::String(s)
        }
        toml::Value::Array(a) => toml::Value::Array(a.iter().map(|x| fill(x, vars)).collect()),
        other => other.clone(),
    }
}

fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// A `[sweep]` key and the values it takes.
type Axis = (String, Vec<toml::Value>);

/// Expands a job file into jobs.
pub fn expand(doc: &toml::Table, file: &Path) -> Result<Vec<Job>> {
    for key in doc.keys() {
        if !matches!(key.as_str(), "job" | "base" | "sweep") {
            bail!(
                "{}: unknown table '{key}' (use [base], [sweep] and [[job]])",
                file.display()
            );
        }
    }
    let base = match doc.get("base") {
        Some(toml::Value::Table(t)) => t.clone(),
        Some(_) => bail!("{}: [base] must be a table", file.display()),
        None => toml::Table::new(),
    };
    let jobs = job_tables(doc, file)?;
    let sweep = sweep_axes(doc, file)?;
    let combos: usize = sweep.iter().map(|(_, v)| v.len()).product();
    if jobs.len().saturating_mul(combos) > 1_000_000 {
        bail!("{}: more than a million jobs", file.display());
    }
    let mut out = Vec::new();
    for (j, job) in jobs.iter().enumerate() {
        for c in 0..combos {
            out.push(combine(out.len(), j, job, &base, &sweep, c));
        }
    }
    Ok(out)
}

/// The `[[job]]` tables; one empty job when there are none.
fn job_tables(doc: &toml::Table, file: &Path) -> Result<Vec<toml::Table>> {
    Ok(match doc.get("job") {
        Some(toml::Value::Array(a)) => a
            .iter()
            .map(|j| {
                j.as_table()
                    .cloned()
                    .with_context(|| format!("{}: every [[job]] must be a table", file.display()))
            })
            .collect::<Result<_>>()?,
        Some(_) => bail!("{}: use [[job]] for jobs", file.display()),
        None => vec![toml::Table::new()],
    })
}

/// The `[sweep]` axes, each a non-empty array.
fn sweep_axes(doc: &toml::Table, file: &Path) -> Result<Vec<Axis>> {
    Ok(match doc.get("sweep") {
        Some(toml::Value::Table(t)) => t
            .iter()
            .map(|(k, v)| match v {
                toml::Value::Array(a) if !a.is_empty() => Ok((k.clone(), a.clone())),
                _ => bail!("{}: [sweep] {k} must be a non-empty array", file.display()),
            })
            .collect::<Result<_>>()?,
        Some(_) => bail!("{}: [sweep] must be a table", file.display()),
        None => Vec::new(),
    })
}

/// Job `index`: `[base]`, then sweep combination `c`, then job table `j`,
/// with its name and placeholders filled.
fn combine(
    index: usize,
    j: usize,
    job: &toml::Table,
    base: &toml::Table,
    sweep: &[Axis],
    c: usize,
) -> Job {
    let mut table = base.clone();
    let mut rest = c;
    let mut vars = Vec::new();
    for (k, values) in sweep {
        let v = &values[rest % values.len()];
        rest /= values.len();
        table.insert(k.clone(), v.clone());
        vars.push((k.clone(), show(v)));
    }
    for (k, v) in job {
        table.insert(k.clone(), v.clone());
    }
    let name = match table.remove("name") {
        Some(toml::Value::String(n)) => n,
        Some(other) => show(&other),
        None => {
            let tag: Vec<String> = vars.iter().map(|(k, v)| format!("{k}{v}")).collect();
            if tag.is_empty() {
                format!("job{j}")
            } else {
                format!("job{j}-{}", tag.join("-"))
            }
        }
    };
    vars.push(("index".into(), index.to_string()));
    let name = show(&fill(&toml::Value::String(name), &vars));
    vars.push(("name".into(), name.clone()));
    let table = table
        .iter()
        .map(|(k, v)| (k.clone(), fill(v, &vars)))
        .collect();
    Job { index, name, table }
}

fn sha256_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// A path from a job file: relative ones are taken from the file's folder.
fn resolve(dir: &Path, s: &str) -> PathBuf {
    if Path::new(s).is_relative() {
        dir.join(s)
    } else {
        PathBuf::from(s)
    }
}

/// The paths a job's table names as outputs.
fn outputs_of(table: &toml::Table, dir: &Path) -> Vec<PathBuf> {
    let resolve = |s: &str| resolve(dir, s);
    match table.get("output") {
        Some(toml::Value::String(s)) => vec![resolve(s)],
        Some(toml::Value::Array(a)) => a.iter().filter_map(|v| v.as_str()).map(resolve).collect(),
        _ => Vec::new(),
    }
}

fn manifest_path(first_output: &Path) -> PathBuf {
    let name = first_output
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    first_output.with_file_name(format!("{name}.manifest.json"))
}

fn manifest(job: &Job, dir: &Path) -> Result<serde_json::Value> {
    let input = match job.table.get("input") {
        Some(toml::Value::String(s)) => resolve(dir, s),
        _ => bail!("job '{}' has no input", job.name),
    };
    Ok(serde_json::json!({
        "name": job.name,
        "input": input.display().to_string(),
        "input_sha256": sha256_file(&input)?,
        "recipe": serde_json::to_value(&job.table)?,
        "seed": job.table.get("seed").and_then(|v| v.as_integer()).unwrap_or(1),
        "futurist": env!("CARGO_PKG_VERSION"),
        "openvdb": futurist::vdb::openvdb_version(),
    }))
}

/// True when the job's manifest matches what it would be now and every
/// output is there with the recorded hash.
fn up_to_date(job: &Job, dir: &Path) -> bool {
    let outs = outputs_of(&job.table, dir);
    let Some(first) = outs.first() else {
        return false;
    };
    let Ok(text) = std::fs::read_to_string(manifest_path(first)) else {
        return false;
    };
    let Ok(old) = serde_json::from_str::<serde_json::Value>(&text) else {
        return false;
    };
    let Ok(now) = manifest(job, dir) else {
        return false;
    };
    for k in ["input_sha256", "recipe", "futurist", "openvdb"] {
        if old[k] != now[k] {
            return false;
        }
    }
    old["outputs"].as_array().is_some_and(|a| {
        a.len() == outs.len()
            && a.iter().all(|o| {
                let p = PathBuf::from(o["path"].as_str().unwrap_or(""));
                sha256_file(&p).ok().as_deref() == o["sha256"].as_str()
            })
    })
}

fn run_job(
    job: &Job,
    file: &Path,
    text: &str,
    dir: &Path,
    progress: &futurist::progress::Progress,
) -> Result<()> {
    let mut argv = vec![
        "futurist".to_string(),
        "sculpt".to_string(),
        "--quiet".to_string(),
    ];
    argv.extend(recipe::table_to_flags(&job.table, file, text, dir, &[])?);
    let command = super::Cli::command().mut_subcommand("sculpt", |c| c.args_override_self(true));
    let m = command.try_get_matches_from(&argv).map_err(|e| {
        anyhow::anyhow!(
            e.to_string()
                .lines()
                .next()
                .unwrap_or("bad job")
                .to_string()
        )
    })?;
    let cli = <super::Cli as clap::FromArgMatches>::from_arg_matches(&m)?;
    let super::Command::Sculpt(args) = &cli.command else {
        bail!("not a sculpt job")
    };
    super::sculpt_cmd(args, true, Some(progress))?;
    let outs = outputs_of(&job.table, dir);
    let mut m = manifest(job, dir)?;
    m["outputs"] = serde_json::Value::Array(
        outs.iter()
            .map(|o| {
                Ok(serde_json::json!({"path": o.display().to_string(), "sha256": sha256_file(o)?}))
            })
            .collect::<Result<_>>()?,
    );
    let first = outs.first().context("job has no output")?;
    futurist::mesh::export::write_atomic(
        &manifest_path(first),
        serde_json::to_string_pretty(&m)?.as_bytes(),
    )?;
    Ok(())
}

/// Parses `I/N` (1-based).
fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (i, n) = s.split_once('/').context("--shard takes I/N, e.g. 2/8")?;
    let (i, n): (usize, usize) = (
        i.trim().parse().context("--shard I/N: I is not a number")?,
        n.trim().parse().context("--shard I/N: N is not a number")?,
    );
    if n == 0 || i == 0 || i > n {
        bail!("--shard {s}: need 1 <= I <= N");
    }
    Ok((i, n))
}

/// A job's result: (index, name, status, detail).
type Outcome = (usize, String, &'static str, String);

/// A running batch, shared by its worker threads: the queue, the tallies and
/// the jobs in flight.
struct Queue<'a> {
    jobs: Vec<&'a Job>,
    file: &'a Path,
    text: &'a str,
    dir: &'a Path,
    resume: bool,
    /// Print a line per finished job.
    chatty: bool,
    next: AtomicUsize,
    done: AtomicUsize,
    failures: AtomicUsize,
    /// Jobs running now, for the bar: (name, progress).
    running: Mutex<Vec<(String, Arc<Progress>)>>,
    results: Mutex<Vec<Outcome>>,
}

impl Queue<'_> {
    /// The bar's text: jobs done, failures, and the stage of each running job.
    fn bar_line(&self, t: f64) -> String {
        let n = self.done.load(Ordering::Relaxed);
        let now: Vec<String> = self
            .running
            .lock()
            .map(|r| {
                r.iter()
                    .map(|(name, p)| {
                        let s = p.snapshot();
                        match s.fraction {
                            Some(f) => format!("{name} {} {:.0}%", s.stage, f * 100.0),
                            None => format!("{name} {}", s.stage),
                        }
                    })
                    .collect()
            })
            .unwrap_or_default();
        format!(
            "batch {}/{} {}  {} failed  {t:.1} s  {}",
            n,
            self.jobs.len(),
            super::bar::meter(Some(n as f32 / self.jobs.len().max(1) as f32), t, 20),
            self.failures.load(Ordering::Relaxed),
            now.join(", ")
        )
    }

    /// One worker: takes jobs off the queue until it is empty.
    fn work(&self) {
        loop {
            let k = self.next.fetch_add(1, Ordering::SeqCst);
            let Some(job) = self.jobs.get(k) else { break };
            let progress = Arc::new(Progress::new());
            if let Ok(mut r) = self.running.lock() {
                r.push((job.name.clone(), progress.clone()));
            }
            let (status, detail) = self.attempt(job, &progress);
            if let Ok(mut r) = self.running.lock() {
                r.retain(|(_, p)| !Arc::ptr_eq(p, &progress));
            }
            let n = self.done.fetch_add(1, Ordering::SeqCst) + 1;
            if self.chatty {
                super::bar::above(|| {
                    eprintln!("[{n}/{}] {} {status}: {detail}", self.jobs.len(), job.name);
                });
            }
            self.results.lock().expect("results lock").push((
                job.index,
                job.name.clone(),
                status,
                detail,
            ));
        }
    }

    /// Runs one job, or skips it when resuming and it is up to date: (status, detail).
    fn attempt(&self, job: &Job, progress: &Progress) -> (&'static str, String) {
        let t = std::time::Instant::now();
        if self.resume && up_to_date(job, self.dir) {
            return ("skipped", "up to date".to_string());
        }
        match run_job(job, self.file, self.text, self.dir, progress) {
            Ok(()) => ("ok", format!("{:.1} s", t.elapsed().as_secs_f64())),
            Err(e) => {
                self.failures.fetch_add(1, Ordering::SeqCst);
                ("failed", format!("{e:#}").replace('\n', " "))
            }
        }
    }
}

/// Runs a batch; returns the exit code.
pub fn run(
    file: &Path,
    jobs_at_once: usize,
    resume: bool,
    shard: Option<&str>,
    json: bool,
    quiet: bool,
) -> Result<i32> {
    let (doc, text) = recipe::read(file)?;
    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let all = expand(&doc, file)?;
    let (si, sn) = shard.map(parse_shard).transpose()?.unwrap_or((1, 1));
    let queue = Queue {
        jobs: all.iter().filter(|j| j.index % sn == si - 1).collect(),
        file,
        text: &text,
        dir: &dir,
        resume,
        chatty: !quiet && !json,
        next: AtomicUsize::new(0),
        done: AtomicUsize::new(0),
        failures: AtomicUsize::new(0),
        running: Mutex::new(Vec::new()),
        results: Mutex::new(Vec::new()),
    };
    super::bar::show(
        quiet || json,
        |t| queue.bar_line(t),
        || {
            std::thread::scope(|s| {
                for _ in 0..jobs_at_once.clamp(1, 64) {
                    s.spawn(|| queue.work());
                }
            });
        },
    );
    let mine = queue.jobs.len();
    let mut results = queue.results.into_inner().expect("results");
    results.sort_by_key(|r| r.0);
    let failed = results.iter().filter(|r| r.2 == "failed").count();
    if json {
        let list: Vec<_> = results
            .iter()
            .map(|r| serde_json::json!({"index": r.0, "name": r.1, "status": r.2, "detail": r.3}))
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({"jobs": list, "failed": failed}))?
        );
    } else if !quiet {
        print_summary(file, &results, (si, sn), mine, all.len());
    }
    Ok(if failed == 0 { 0 } else { 1 })
}

/// The closing text: counts by status, then each failure.
fn print_summary(
    file: &Path,
    results: &[Outcome],
    (si, sn): (usize, usize),
    mine: usize,
    all: usize,
) {
    let count = |s: &str| results.iter().filter(|r| r.2 == s).count();
    println!(
        "batch {}: {} ok, {} skipped, {} failed (shard {si}/{sn}, {} of {} jobs)",
        file.display(),
        count("ok"),
        count("skipped"),
        count("failed"),
        mine,
        all
    );
    for f in results.iter().filter(|r| r.2 == "failed") {
        println!("  failed: {}: {}", f.1, f.3);
    }
}
