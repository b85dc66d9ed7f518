//! `futurist batch JOBS.toml`: many sculptures, each with a manifest.
//!
//! A job file holds `[[job]]` tables (recipe keys plus an optional `name`),
//! an optional `[base]` recipe every job starts from, and an optional
//! `[sweep]` table of arrays whose every combination is applied to every job
//! (e.g. `seed = [1, 2, 3]`, `clip = ["Walk", "Run"]`). `{name}`, `{index}` and
//! `{KEY}` in string values are replaced by the job's name, index and values.
//! Jobs run `--jobs N` at a time; one failure never stops the others.
//!
//! Guarantees: the expanded list is the same for the same file (jobs in
//! file order, each with every sweep combination); two jobs that would
//! write the same output or preview are refused before anything runs; the
//! folders a job's outputs, preview and report name are created; a job that
//! succeeds leaves `OUTPUT.manifest.json` (inputs', outputs' and previews'
//! SHA-256, recipe, versions, mesh facts, run time) and removes any
//! `OUTPUT.failed.json`, one that fails leaves that record with its error
//! (best effort: a folder that cannot be written to keeps none). `--shard`
//! picks this process's part (see `shard.rs`), `--collect` reads them all
//! back (see `collect.rs`). Limits: an elastic `--sequence` job is refused
//! (its numbered outputs have no single manifest).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{Context, Result, bail};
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
    distinct_outputs(&out, file)?;
    Ok(out)
}

/// Refuses two jobs that write the same file (they would overwrite each
/// other's output and manifest): usually an output template without
/// `{name}` or a swept key.
fn distinct_outputs(jobs: &[Job], file: &Path) -> Result<()> {
    let dir = file.parent().unwrap_or(Path::new(""));
    let mut seen: std::collections::HashMap<PathBuf, &Job> = std::collections::HashMap::new();
    for job in jobs {
        let mut files = outputs_of(&job.table, dir);
        files.extend(previews_of(&job.table, dir));
        for f in files {
            if let Some(other) = seen.insert(f.clone(), job)
                && other.index != job.index
            {
                bail!(
                    "{}: jobs '{}' (index {}) and '{}' (index {}) both write {}: put {{name}} or the swept keys in the output template",
                    file.display(),
                    other.name,
                    other.index,
                    job.name,
                    job.index,
                    f.display()
                );
            }
        }
    }
    Ok(())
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

/// Hex SHA-256 of a file.
pub(crate) fn sha256_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// A path from a job file: relative ones are taken from the file's folder.
pub(crate) fn resolve(dir: &Path, s: &str) -> PathBuf {
    if Path::new(s).is_relative() {
        dir.join(s)
    } else {
        PathBuf::from(s)
    }
}

/// The paths a job's table names as outputs.
pub(crate) fn outputs_of(table: &toml::Table, dir: &Path) -> Vec<PathBuf> {
    let resolve = |s: &str| resolve(dir, s);
    match table.get("output") {
        Some(toml::Value::String(s)) => vec![resolve(s)],
        Some(toml::Value::Array(a)) => a.iter().filter_map(|v| v.as_str()).map(resolve).collect(),
        _ => Vec::new(),
    }
}

/// The preview pictures a job's table names: `preview`, or with
/// `turntable = N` its N numbered views (`stem_01.png`, …), as `sculpt`
/// writes them.
pub(crate) fn previews_of(table: &toml::Table, dir: &Path) -> Vec<PathBuf> {
    let Some(p) = table.get("preview").and_then(|v| v.as_str()) else {
        return Vec::new();
    };
    let p = resolve(dir, p);
    let views = table.get("turntable").and_then(|v| {
        v.as_integer()
            .or_else(|| v.as_str().and_then(|s| s.trim().parse().ok()))
    });
    match views {
        Some(n) if n > 0 => {
            let stem = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            (1..=n.min(10_000))
                .map(|k| p.with_file_name(format!("{stem}_{k:02}.png")))
                .collect()
        }
        _ => vec![p],
    }
}

/// The folders a job's outputs, preview and report go into.
fn folders_of(table: &toml::Table, dir: &Path) -> Vec<PathBuf> {
    let mut files = outputs_of(table, dir);
    files.extend(previews_of(table, dir));
    for key in ["report", "save_recipe"] {
        if let Some(s) = table.get(key).and_then(|v| v.as_str()) {
            files.push(resolve(dir, s));
        }
    }
    let mut dirs: Vec<PathBuf> = files
        .iter()
        .filter_map(|f| f.parent())
        .filter(|d| !d.as_os_str().is_empty())
        .map(Path::to_path_buf)
        .collect();
    dirs.sort();
    dirs.dedup();
    dirs
}

/// `OUTPUT.manifest.json` beside a job's first output.
pub(crate) fn manifest_path(first_output: &Path) -> PathBuf {
    sidecar(first_output, "manifest.json")
}

/// `OUTPUT.failed.json` beside a job's first output: why its last run failed
/// (removed when it next succeeds).
pub(crate) fn failure_path(first_output: &Path) -> PathBuf {
    sidecar(first_output, "failed.json")
}

fn sidecar(first_output: &Path, suffix: &str) -> PathBuf {
    let name = first_output
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    first_output.with_file_name(format!("{name}.{suffix}"))
}

/// File SHA-256s, computed once per file however many jobs read it (an
/// input many jobs share; an output `--collect` checks and then lists).
/// Only for files that do not change while it lives.
#[derive(Default)]
pub(crate) struct Hashes(std::collections::HashMap<PathBuf, Result<String, String>>);

impl Hashes {
    /// The file's SHA-256.
    pub(crate) fn get(&mut self, path: &Path) -> Result<String> {
        self.0
            .entry(path.to_path_buf())
            .or_insert_with(|| sha256_file(path).map_err(|e| format!("{e:#}")))
            .clone()
            .map_err(anyhow::Error::msg)
    }
}

/// What a manifest records about the job itself (compared by `--resume`
/// and `--collect`; outputs and timings are added after the run).
fn manifest(job: &Job, dir: &Path, inputs: &mut Hashes) -> Result<serde_json::Value> {
    let input = match job.table.get("input") {
        Some(toml::Value::String(s)) => resolve(dir, s),
        _ => bail!("job '{}' has no input", job.name),
    };
    Ok(serde_json::json!({
        "name": job.name,
        "input": input.display().to_string(),
        "input_sha256": inputs.get(&input)?,
        "recipe": serde_json::to_value(&job.table)?,
        "seed": job.table.get("seed").and_then(|v| v.as_integer()).unwrap_or(1),
        "futurist": env!("CARGO_PKG_VERSION"),
        "openvdb": futurist::vdb::openvdb_version(),
    }))
}

/// A job's state on disk, as `--resume` and `--collect` judge it.
pub(crate) enum State {
    /// Manifest matches the job and every output and preview has its recorded hash.
    Done(serde_json::Value),
    /// A manifest exists but no longer matches: why, and the manifest.
    Stale(String, serde_json::Value),
    /// The last run failed: the error.
    Failed(String),
    /// Never run (no manifest, no failure record).
    Missing,
}

/// The state of `job`: compares its manifest (input hash, recipe, versions,
/// the outputs' and previews' hashes) with what it would be now.
pub(crate) fn state(job: &Job, dir: &Path, inputs: &mut Hashes) -> State {
    let outs = outputs_of(&job.table, dir);
    let Some(first) = outs.first() else {
        return State::Failed("the job names no output".into());
    };
    let now = manifest(job, dir, inputs);
    if let Ok(text) = std::fs::read_to_string(failure_path(first))
        && let Ok(rec) = serde_json::from_str::<serde_json::Value>(&text)
    {
        let error = rec["error"].as_str().unwrap_or("failed").to_string();
        return match &now {
            Ok(now) if now["recipe"] != rec["recipe"] => State::Stale(
                format!("failed with other settings and not run since ({error})"),
                rec,
            ),
            _ => State::Failed(error),
        };
    }
    let Ok(text) = std::fs::read_to_string(manifest_path(first)) else {
        return State::Missing;
    };
    let Ok(old) = serde_json::from_str::<serde_json::Value>(&text) else {
        return State::Stale(
            "its manifest is not valid JSON".into(),
            serde_json::Value::Null,
        );
    };
    let now = match now {
        Ok(now) => now,
        Err(e) => return State::Stale(format!("{e:#}"), old),
    };
    let why = [
        ("input_sha256", "the input changed"),
        ("recipe", "the recipe changed"),
        ("futurist", "another futurist version made it"),
        ("openvdb", "another OpenVDB version made it"),
    ]
    .into_iter()
    .find(|(k, _)| old[k] != now[k]);
    if let Some((_, why)) = why {
        return State::Stale(why.into(), old);
    }
    let previews = previews_of(&job.table, dir);
    for (key, files) in [("outputs", &outs), ("previews", &previews)] {
        let recorded = old[key].as_array().map_or(&[][..], Vec::as_slice);
        if key == "outputs" && recorded.len() != files.len() {
            return State::Stale("its outputs changed".into(), old);
        }
        for (k, f) in files.iter().enumerate() {
            let want = recorded.get(k).and_then(|o| o["sha256"].as_str());
            match inputs.get(f) {
                Err(_) => return State::Stale(format!("{} is missing", f.display()), old),
                Ok(h) if Some(h.as_str()) != want => {
                    return State::Stale(format!("{} was changed since", f.display()), old);
                }
                Ok(_) => {}
            }
        }
    }
    State::Done(old)
}

/// The mesh facts a manifest and the index carry.
pub(crate) fn mesh_facts(m: &futurist::mesh::check::MeshReport) -> serde_json::Value {
    let size: Vec<f32> = (0..3).map(|k| m.bbox_max[k] - m.bbox_min[k]).collect();
    serde_json::json!({
        "triangles": m.triangles,
        "bodies": m.bodies,
        "cavities": m.cavities,
        "volume_mm3": m.volume,
        "size_mm": size,
    })
}

fn run_job(
    job: &Job,
    file: &Path,
    text: &str,
    dir: &Path,
    progress: &futurist::progress::Progress,
) -> Result<()> {
    let t = std::time::Instant::now();
    let outs = outputs_of(&job.table, dir);
    let first = outs.first().context("the job names no output")?;
    // The folders the job's templates name are made here (a lone `sculpt`
    // refuses a missing folder instead).
    for d in folders_of(&job.table, dir) {
        std::fs::create_dir_all(&d)
            .with_context(|| format!("creating output folder {}", d.display()))?;
    }
    // A shard killed mid-write (preemption, a lost node) left hidden
    // temporary files beside this job's outputs; this job alone writes them.
    let records = [manifest_path(first), failure_path(first)];
    for f in outs
        .iter()
        .chain(&previews_of(&job.table, dir))
        .chain(&records)
    {
        futurist::mesh::export::remove_stale_temporaries(f);
    }
    let mut inputs = Hashes::default();
    let result = sculpt_job(job, file, text, dir, progress).and_then(|reports| {
        let mut m = manifest(job, dir, &mut inputs)?;
        let hashed = |files: &[PathBuf]| -> Result<serde_json::Value> {
            files
                .iter()
                .map(|o| {
                    Ok(serde_json::json!({"path": o.display().to_string(), "sha256": sha256_file(o)?}))
                })
                .collect::<Result<_>>()
        };
        m["outputs"] = hashed(&outs)?;
        m["previews"] = hashed(&previews_of(&job.table, dir))?;
        m["mesh"] = reports.first().map_or(serde_json::Value::Null, mesh_facts);
        m["seconds"] = serde_json::json!((t.elapsed().as_secs_f64() * 100.0).round() / 100.0);
        futurist::mesh::export::write_atomic(
            &manifest_path(first),
            serde_json::to_string_pretty(&m)?.as_bytes(),
        )?;
        Ok(())
    });
    match &result {
        Ok(()) => {
            let _ = std::fs::remove_file(failure_path(first));
        }
        Err(e) if !matches!(e.downcast_ref(), Some(futurist::Error::Cancelled)) => {
            // Best effort: a folder that cannot be written to loses the
            // record, and `--collect` then calls the job missing.
            let rec = serde_json::json!({
                "name": job.name,
                "recipe": serde_json::to_value(&job.table).unwrap_or_default(),
                "error": format!("{e:#}").replace('\n', " "),
                "futurist": env!("CARGO_PKG_VERSION"),
            });
            if let Ok(bytes) = serde_json::to_vec_pretty(&rec) {
                let _ = futurist::mesh::export::write_atomic(&failure_path(first), &bytes);
            }
        }
        Err(_) => {}
    }
    result
}

/// Parses a job's table as `sculpt`'s flags and runs it: each mesh's check.
fn sculpt_job(
    job: &Job,
    file: &Path,
    text: &str,
    dir: &Path,
    progress: &futurist::progress::Progress,
) -> Result<Vec<futurist::mesh::check::MeshReport>> {
    let args = recipe::from_table(&job.table, file, text, dir)?;
    if args.sequence {
        bail!(
            "a batch job cannot be an elastic --sequence (one manifest per output); run it with sculpt"
        );
    }
    super::sculpt_meshes(&args, true, Some(progress))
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
    inputs: Mutex<Hashes>,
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
        if self.resume
            && let Ok(mut inputs) = self.inputs.lock()
            && matches!(state(job, self.dir, &mut inputs), State::Done(_))
        {
            return ("skipped", "up to date".to_string());
        }
        match run_job(job, self.file, self.text, self.dir, progress) {
            Ok(()) => ("ok", format!("{:.1} s", t.elapsed().as_secs_f64())),
            Err(e) => {
                self.failures.fetch_add(1, Ordering::SeqCst);
                ("failed", super::one_line(&super::message(&e)))
            }
        }
    }
}

/// What `futurist batch` was asked to do.
pub struct Options<'a> {
    /// Jobs at once.
    pub jobs_at_once: usize,
    /// Skip jobs that are up to date.
    pub resume: bool,
    /// `--shard`: `I/N`, `auto` or `auto/N`.
    pub shard: Option<&'a str>,
    /// Only list this shard's jobs.
    pub list: bool,
    /// `--collect`, into this folder (None: the job file's).
    pub collect: Option<Option<&'a Path>>,
    /// JSON on stdout.
    pub json: bool,
    /// Nothing but errors.
    pub quiet: bool,
}

/// Runs a batch (or lists or collects it); returns the exit code.
pub fn run(file: &Path, o: &Options) -> Result<i32> {
    let (doc, text) = recipe::read_toml(file)?;
    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let all = expand(&doc, file)?;
    if let Some(into) = o.collect {
        let into = into.map_or_else(|| dir.clone(), Path::to_path_buf);
        return super::collect::run(file, &doc, &all, &dir, &into, o.json, o.quiet);
    }
    let shard = o
        .shard
        .map(super::shard::from_env)
        .transpose()?
        .unwrap_or_else(super::shard::Shard::all);
    let mine: Vec<&Job> = all.iter().filter(|j| shard.owns(j.index)).collect();
    let shard_json = serde_json::json!({
        "index": shard.index + 1, "count": shard.count, "source": shard.source,
    });
    if o.list {
        if o.json {
            let list: Vec<_> = mine
                .iter()
                .map(|j| serde_json::json!({"index": j.index, "name": j.name}))
                .collect();
            let v = serde_json::json!({"shard": shard_json, "jobs": list, "of": all.len()});
            println!("{}", serde_json::to_string_pretty(&v)?);
        } else {
            for j in &mine {
                println!("{} {}", j.index, j.name);
            }
        }
        return Ok(0);
    }
    let queue = Queue {
        jobs: mine,
        file,
        text: &text,
        dir: &dir,
        resume: o.resume,
        chatty: !o.quiet && !o.json,
        next: AtomicUsize::new(0),
        done: AtomicUsize::new(0),
        failures: AtomicUsize::new(0),
        running: Mutex::new(Vec::new()),
        results: Mutex::new(Vec::new()),
        inputs: Mutex::new(Hashes::default()),
    };
    super::bar::show(
        o.quiet || o.json,
        |t| queue.bar_line(t),
        || {
            std::thread::scope(|s| {
                for _ in 0..o.jobs_at_once.clamp(1, 64) {
                    s.spawn(|| queue.work());
                }
            });
        },
    );
    let mine = queue.jobs.len();
    let mut results = queue.results.into_inner().expect("results");
    results.sort_by_key(|r| r.0);
    let failed = results.iter().filter(|r| r.2 == "failed").count();
    if o.json {
        let list: Vec<_> = results
            .iter()
            .map(|r| serde_json::json!({"index": r.0, "name": r.1, "status": r.2, "detail": r.3}))
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"jobs": list, "failed": failed, "shard": shard_json})
            )?
        );
    } else if !o.quiet {
        print_summary(file, &results, &shard, mine, all.len());
    }
    Ok(if failed == 0 { 0 } else { 1 })
}

/// The closing text: counts by status, then each failure.
fn print_summary(
    file: &Path,
    results: &[Outcome],
    shard: &super::shard::Shard,
    mine: usize,
    all: usize,
) {
    let count = |s: &str| results.iter().filter(|r| r.2 == s).count();
    let part = if shard.count == 1 && shard.source == super::shard::Shard::all().source {
        format!("all {all} jobs")
    } else {
        format!(
            "shard {}/{} from {}: {mine} of {all} jobs",
            shard.index + 1,
            shard.count,
            shard.source
        )
    };
    println!(
        "batch {}: {} ok, {} skipped, {} failed ({part})",
        file.display(),
        count("ok"),
        count("skipped"),
        count("failed"),
    );
    for f in results.iter().filter(|r| r.2 == "failed") {
        println!("  failed: {}: {}", f.1, f.3);
    }
}
