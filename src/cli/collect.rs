//! `futurist batch JOBS.toml --collect`: after the shards, one look at the
//! whole batch.
//!
//! Runs nothing. Reads every job's manifest (and failure record), judges it
//! as `--resume` does, and writes into the collect folder (the job file's,
//! or `--collect-dir`):
//!
//! - `index.json`: one entry per job in job-file order: name, status (`ok`,
//!   `failed`, `missing`, `stale`) and why, recipe, seed, its values of the
//!   settings that vary across the batch (and `[base]`'s), outputs and preview frames with their SHA-256,
//!   mesh facts (triangles, bodies, cavities, volume, size), links, and the
//!   job's run time (`seconds`, the only value that differs between two runs
//!   of the same batch; the gallery does not show it);
//! - `gallery.html`: a self-contained page of cards (see `gallery.rs`);
//! - `contact-sheet.png`: every preview in a grid with its name (`sheet.rs`);
//! - `recipes/NNNN-NAME.toml`: each job as a `sculpt` recipe
//!   (`futurist sculpt --recipe recipes/0003-walk.toml` makes it again);
//! - `previews/NNNN-NAME.png`: a 320-pixel picture of the first output for
//!   a job whose recipe names no `preview` (STL, 3MF, OBJ, PLY or VDB; a GLB
//!   output gets none), kept from the previous collect while the job's
//!   outputs and the picture are what its `index.json` recorded.
//!
//! Guarantees: every file is written atomically; for the same job file and
//! the same outputs the files are the same bytes, apart from `seconds` in
//! the index, however the batch was sharded and wherever the collect
//! folder is (paths are relative to it; a failed job's error message may
//! name an absolute path). A partly finished
//! batch is collected too: what is missing, failed or stale is listed and
//! the exit code is 1. Limits: paths are made relative lexically
//! (symbolic links are not followed); files of jobs no longer in the job
//! file are left where they are; every output is read once to check its
//! hash, so collecting costs about as much reading as the outputs weigh.

use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

use anyhow::{Context, Result};
use serde::Serialize;

use super::batch::{self, Hashes, Job, State};
use super::sheet::{self, Cell};

/// A file the index links to, with its hash (None: it is not there).
#[derive(Debug, Clone, Serialize)]
pub struct FileRef {
    /// Relative to the collect folder, with `/`.
    pub path: String,
    /// Hex SHA-256 of the file as it is now.
    pub sha256: Option<String>,
}

/// One job in `index.json` and one card in the gallery.
#[derive(Debug, Clone, Serialize)]
pub struct Entry {
    /// Position in the expanded job list (0-based).
    pub index: usize,
    /// Name.
    pub name: String,
    /// `ok`, `failed`, `missing` or `stale`.
    pub status: &'static str,
    /// Why it failed or is stale.
    pub detail: Option<String>,
    /// The recipe (keys as in the job file, placeholders filled).
    pub recipe: toml::Table,
    /// The seed the job uses.
    pub seed: i64,
    /// The job's values of the settings that vary across the batch (a key
    /// the job leaves at its default is absent).
    pub settings: BTreeMap<String, String>,
    /// The recipe as a runnable `sculpt` recipe file.
    pub recipe_file: String,
    /// Outputs.
    pub outputs: Vec<FileRef>,
    /// Preview frames (one, or a turntable's views).
    pub preview: Vec<FileRef>,
    /// True when `--collect` rendered the preview (the recipe named none).
    pub preview_by_collect: bool,
    /// Triangles, bodies, cavities, volume_mm3, size_mm.
    pub mesh: Option<serde_json::Value>,
    /// The manifest, when there is one.
    pub manifest: Option<String>,
    /// The failure record, when there is one.
    pub failure_record: Option<String>,
    /// The JSON report, when the recipe asks for one.
    pub report: Option<String>,
    /// The job's run time in seconds (from its manifest).
    pub seconds: Option<f64>,
}

/// Counts by status.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Counts {
    /// Jobs in the batch.
    pub jobs: usize,
    /// Done and up to date.
    pub ok: usize,
    /// Failed on their last run.
    pub failed: usize,
    /// Not run yet.
    pub missing: usize,
    /// Run, but their input, recipe, version or files changed since.
    pub stale: usize,
}

/// The index: what `index.json` holds and the gallery shows.
#[derive(Debug, Clone, Serialize)]
pub struct Index {
    /// The job file, relative to the collect folder.
    pub batch: String,
    /// futurist's version.
    pub futurist: &'static str,
    /// Every job ok.
    pub complete: bool,
    /// Counts by status.
    pub counts: Counts,
    /// The setting keys that vary between jobs (the gallery's sort and filter keys).
    pub settings: Vec<String>,
    /// `[base]`'s values of those keys (a card marks the values that differ).
    pub base: BTreeMap<String, String>,
    /// One entry per job, in job-file order.
    pub jobs: Vec<Entry>,
}

/// Keys that name files, not settings.
const FILE_KEYS: [&str; 4] = ["output", "preview", "report", "save_recipe"];

/// `p` made absolute (against the working folder) and normalised
/// lexically (`.` and `..` removed).
fn absolute(p: &Path) -> PathBuf {
    let p = if p.as_os_str().is_empty() {
        Path::new(".")
    } else {
        p
    };
    let a = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut out = PathBuf::new();
    for c in a.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

/// `to` relative to the folder `from`, with `/` separators.
pub fn relative(from: &Path, to: &Path) -> String {
    let (from, to) = (absolute(from), absolute(to));
    let f: Vec<_> = from.components().collect();
    let t: Vec<_> = to.components().collect();
    let common = f.iter().zip(&t).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return to.display().to_string();
    }
    let mut parts: Vec<String> = vec!["..".into(); f.len() - common];
    parts.extend(
        t[common..]
            .iter()
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    if parts.is_empty() {
        ".".into()
    } else {
        parts.join("/")
    }
}

/// A file-name-safe form of a job name (at most 60 characters).
fn slug(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '-'
            }
        })
        .take(60)
        .collect();
    let s = s.trim_matches('.').to_string();
    if s.is_empty() { "job".into() } else { s }
}

fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Setting keys and their values, as shown.
type Settings = BTreeMap<String, String>;

/// The settings that vary: keys other than file names that some job gives
/// another value than the first job (keys every job gives the same value
/// are the effective base). Per job, its value of each such key (a key the
/// job leaves at its default is absent); and `[base]`'s values of them.
fn varying(doc: &toml::Table, jobs: &[Job]) -> (Vec<Settings>, Vec<String>, Settings) {
    let base = doc.get("base").and_then(|b| b.as_table());
    let mut keys: Vec<&String> = jobs.iter().flat_map(|j| j.table.keys()).collect();
    keys.sort();
    keys.dedup();
    let axes: Vec<String> = keys
        .into_iter()
        .filter(|k| !FILE_KEYS.contains(&k.as_str()))
        .filter(|k| {
            let first = jobs.first().and_then(|j| j.table.get(*k));
            jobs.iter().any(|j| j.table.get(*k) != first)
        })
        .cloned()
        .collect();
    let per_job = jobs
        .iter()
        .map(|j| {
            axes.iter()
                .filter_map(|k| Some((k.clone(), show(j.table.get(k)?))))
                .collect()
        })
        .collect();
    let base_values = axes
        .iter()
        .filter_map(|k| Some((k.clone(), show(base?.get(k)?))))
        .collect();
    (per_job, axes, base_values)
}

/// A file's reference, relative to `into`, with its hash.
fn file_ref(into: &Path, p: &Path, hashes: &mut Hashes) -> FileRef {
    FileRef {
        path: relative(into, p),
        sha256: hashes.get(p).ok(),
    }
}

/// The previous collect's entries (from its `index.json`), by index and
/// name: a preview it rendered is kept when the job's outputs and the
/// picture are still what it recorded.
type Previous = std::collections::HashMap<(usize, String), serde_json::Value>;

fn previous(into: &Path) -> Previous {
    let Ok(text) = std::fs::read_to_string(into.join("index.json")) else {
        return Previous::new();
    };
    let Ok(old) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Previous::new();
    };
    old["jobs"]
        .as_array()
        .map(|jobs| {
            jobs.iter()
                .filter_map(|j| {
                    let key = (
                        j["index"].as_u64()? as usize,
                        j["name"].as_str()?.to_string(),
                    );
                    Some((key, j.clone()))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// True when `old` (a previous entry) rendered the preview at `rel`, from
/// the same outputs, and the picture is unchanged.
fn reusable(
    old: Option<&serde_json::Value>,
    outputs: &[FileRef],
    rel: &str,
    sha: Option<&str>,
) -> bool {
    let Some(old) = old else { return false };
    let same_outputs = serde_json::to_value(outputs).ok().as_ref() == Some(&old["outputs"]);
    old["preview_by_collect"] == true
        && same_outputs
        && old["preview"][0]["path"] == rel
        && sha.is_some()
        && old["preview"][0]["sha256"].as_str() == sha
}

/// The job's recipe with file keys made relative to `folder` (where the
/// recipe file goes) instead of the job file's folder `dir`.
fn recipe_for(table: &toml::Table, dir: &Path, folder: &Path) -> toml::Table {
    let path_keys = ["input", "output", "preview", "report", "save_recipe"];
    let moved = |v: &toml::Value| match v {
        toml::Value::String(s) => toml::Value::String(relative(folder, &batch::resolve(dir, s))),
        other => other.clone(),
    };
    table
        .iter()
        .map(|(k, v)| {
            let v = if path_keys.contains(&k.as_str()) {
                match v {
                    toml::Value::Array(a) => toml::Value::Array(a.iter().map(moved).collect()),
                    v => moved(v),
                }
            } else {
                v.clone()
            };
            (k.clone(), v)
        })
        .collect()
}

/// A picture of the job's first output that can be read, for a job without
/// a preview of its own.
fn render_preview(outputs: &[PathBuf], path: &Path) -> Result<bool> {
    for o in outputs {
        let ext = o
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        let mesh = match ext.as_str() {
            "stl" | "3mf" | "obj" | "ply" => futurist::mesh::formats::read_mesh(o)?,
            "vdb" => {
                futurist::mesh::TriMesh::from_level_set(&futurist::vdb::LevelSet::read_vdb(o)?)?
            }
            _ => continue,
        };
        let view = futurist::render::View {
            pixels: 320,
            ..futurist::render::View::default()
        };
        let png = futurist::render::render(&mesh, &view)?.png_bytes()?;
        futurist::mesh::export::write_atomic(path, &png)?;
        return Ok(true);
    }
    Ok(false)
}

/// Builds one job's entry, writing its recipe file and, when needed, its
/// preview.
fn entry(
    job: &Job,
    dir: &Path,
    into: &Path,
    settings: BTreeMap<String, String>,
    hashes: &mut Hashes,
    previous: &Previous,
) -> Result<Entry> {
    let st = batch::state(job, dir, hashes);
    let outputs = batch::outputs_of(&job.table, dir);
    let stem = format!("{:04}-{}", job.index, slug(&job.name));
    let recipe_path = write_recipe(job, dir, into, &stem)?;
    let (status, detail, manifest) = match st {
        State::Done(m) => ("ok", None, Some(m)),
        State::Stale(why, m) => ("stale", Some(why), Some(m).filter(|m| m.is_object())),
        State::Failed(e) => ("failed", Some(e), None),
        State::Missing => ("missing", None, None),
    };
    let has_outputs = manifest.is_some() && outputs.iter().all(|o| o.is_file());
    let output_refs: Vec<FileRef> = outputs.iter().map(|o| file_ref(into, o, hashes)).collect();
    let (preview, by_collect) = match own_preview(job, dir, into, hashes) {
        Some(own) => (own, false),
        None if has_outputs => {
            made_preview(job, into, &stem, (&outputs, &output_refs), hashes, previous)
        }
        None => (Vec::new(), false),
    };
    let mesh = match manifest.as_ref().map(|m| &m["mesh"]) {
        Some(m) if m.is_object() => Some(m.clone()),
        // An older manifest without mesh facts: the first mesh output's check.
        _ if has_outputs => outputs
            .iter()
            .find_map(|o| futurist::mesh::formats::read_mesh(o).ok())
            .map(|m| batch::mesh_facts(&futurist::mesh::check::check(&m))),
        _ => None,
    };
    let side = |p: PathBuf| p.is_file().then(|| relative(into, &p));
    let first = outputs.first();
    Ok(Entry {
        index: job.index,
        name: job.name.clone(),
        status,
        detail,
        recipe: job.table.clone(),
        seed: job
            .table
            .get("seed")
            .and_then(toml::Value::as_integer)
            .unwrap_or(1),
        settings,
        recipe_file: relative(into, &recipe_path),
        outputs: output_refs,
        preview,
        preview_by_collect: by_collect,
        mesh,
        manifest: first.and_then(|f| side(batch::manifest_path(f))),
        failure_record: first.and_then(|f| side(batch::failure_path(f))),
        report: job
            .table
            .get("report")
            .and_then(|v| v.as_str())
            .and_then(|r| side(batch::resolve(dir, r))),
        seconds: manifest
            .as_ref()
            .and_then(|m| m["seconds"].as_f64())
            .filter(|_| status == "ok" || status == "stale"),
    })
}

/// Writes the job's recipe file `recipes/STEM.toml` under `into`; returns
/// its path.
fn write_recipe(job: &Job, dir: &Path, into: &Path, stem: &str) -> Result<PathBuf> {
    let recipe_path = into.join("recipes").join(format!("{stem}.toml"));
    let recipe = recipe_for(&job.table, dir, &into.join("recipes"));
    let header = format!(
        "# futurist batch job '{}' (index {}): `futurist sculpt --recipe {stem}.toml` makes it again.\n# Paths are relative to this file's folder.\n",
        job.name.replace('\n', " "),
        job.index
    );
    futurist::mesh::export::write_atomic(
        &recipe_path,
        format!("{header}{}", toml::to_string(&recipe)?).as_bytes(),
    )?;
    Ok(recipe_path)
}

/// The job's own previews, when it names some and all are there.
fn own_preview(job: &Job, dir: &Path, into: &Path, hashes: &mut Hashes) -> Option<Vec<FileRef>> {
    let own = batch::previews_of(&job.table, dir);
    (!own.is_empty() && own.iter().all(|p| p.is_file()))
        .then(|| own.iter().map(|p| file_ref(into, p, hashes)).collect())
}

/// The preview collect makes for a job whose outputs are all there and
/// that has none of its own, from its first readable output (kept from the
/// `previous` index when its outputs are unchanged), with whether there is
/// one.
fn made_preview(
    job: &Job,
    into: &Path,
    stem: &str,
    (outputs, output_refs): (&[PathBuf], &[FileRef]),
    hashes: &mut Hashes,
    previous: &Previous,
) -> (Vec<FileRef>, bool) {
    let p = into.join("previews").join(format!("{stem}.png"));
    let rel = relative(into, &p);
    let old = previous.get(&(job.index, job.name.clone()));
    let kept = p.is_file() && {
        let sha = batch::sha256_file(&p).ok();
        reusable(old, output_refs, &rel, sha.as_deref())
    };
    // An output that cannot be read (a stale job's damaged file) gets no picture.
    if kept || render_preview(outputs, &p).unwrap_or(false) {
        (vec![file_ref(into, &p, hashes)], true)
    } else {
        (Vec::new(), false)
    }
}

/// Collects a batch; returns the exit code (0 when every job is ok).
pub fn run(
    file: &Path,
    doc: &toml::Table,
    jobs: &[Job],
    dir: &Path,
    into: &Path,
    json: bool,
    quiet: bool,
) -> Result<i32> {
    for d in [
        into.to_path_buf(),
        into.join("recipes"),
        into.join("previews"),
    ] {
        std::fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
    }
    let (settings, axes, base) = varying(doc, jobs);
    let mut hashes = Hashes::default();
    let previous = previous(into);
    let entries = jobs
        .iter()
        .zip(settings)
        .map(|(j, s)| entry(j, dir, into, s, &mut hashes, &previous))
        .collect::<Result<Vec<_>>>()?;
    let count = |s: &str| entries.iter().filter(|e| e.status == s).count();
    let counts = Counts {
        jobs: entries.len(),
        ok: count("ok"),
        failed: count("failed"),
        missing: count("missing"),
        stale: count("stale"),
    };
    let index = Index {
        batch: relative(into, file),
        futurist: env!("CARGO_PKG_VERSION"),
        complete: counts.ok == counts.jobs,
        counts,
        settings: axes,
        base,
        jobs: entries,
    };
    let write = |name: &str, bytes: &[u8]| -> Result<PathBuf> {
        let p = into.join(name);
        futurist::mesh::export::write_atomic(&p, bytes)?;
        Ok(p)
    };
    let index_path = write("index.json", &serde_json::to_vec_pretty(&index)?)?;
    let gallery_path = write("gallery.html", super::gallery::page(&index).as_bytes())?;
    let cells: Vec<(String, Cell)> = index
        .jobs
        .iter()
        .map(|e| {
            let pic = e.preview.first().map(|p| into.join(&p.path));
            let cell = match (e.status, pic) {
                ("failed", _) => Cell::Label("FAILED", [236, 150, 150]),
                ("missing", _) => Cell::Label("MISSING", [215, 215, 215]),
                ("stale", Some(p)) => Cell::Stale(p),
                (_, Some(p)) => Cell::Picture(p),
                (_, None) => Cell::Label("NO PREVIEW", [215, 215, 215]),
            };
            (e.name.clone(), cell)
        })
        .collect();
    let sheet_path = write("contact-sheet.png", &sheet::contact_sheet(&cells)?)?;
    report(
        file,
        &index,
        [&index_path, &gallery_path, &sheet_path],
        json,
        quiet,
    )?;
    Ok(if index.complete { 0 } else { 1 })
}

/// The closing text (or JSON): counts, the files written, and every job
/// that is not ok.
fn report(file: &Path, index: &Index, written: [&Path; 3], json: bool, quiet: bool) -> Result<()> {
    let problems: Vec<&Entry> = index.jobs.iter().filter(|e| e.status != "ok").collect();
    if json {
        let v = serde_json::json!({
            "counts": index.counts,
            "complete": index.complete,
            "index": written[0],
            "gallery": written[1],
            "contact_sheet": written[2],
            "problems": problems.iter().map(|e| serde_json::json!({
                "index": e.index, "name": e.name, "status": e.status, "detail": e.detail,
            })).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    if quiet {
        return Ok(());
    }
    let c = &index.counts;
    println!(
        "collected {}: {} jobs: {} ok, {} failed, {} missing, {} stale",
        file.display(),
        c.jobs,
        c.ok,
        c.failed,
        c.missing,
        c.stale
    );
    for p in written {
        println!("  wrote {}", p.display());
    }
    if !index.complete {
        println!(
            "  the batch is not finished: {} of {} jobs are not ok",
            c.jobs - c.ok,
            c.jobs
        );
    }
    for e in problems.iter().take(50) {
        match &e.detail {
            Some(d) => println!("  {}: {}: {d}", e.status, e.name),
            None => println!("  {}: {}", e.status, e.name),
        }
    }
    if problems.len() > 50 {
        println!("  … and {} more (see index.json)", problems.len() - 50);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths() {
        assert_eq!(
            relative(Path::new("/a/b"), Path::new("/a/b/c/d.stl")),
            "c/d.stl"
        );
        assert_eq!(
            relative(Path::new("/a/b"), Path::new("/a/x.stl")),
            "../x.stl"
        );
        assert_eq!(
            relative(Path::new("/a/b/"), Path::new("/a/b/./c/../d")),
            "d"
        );
        assert_eq!(relative(Path::new(""), Path::new("out/a.stl")), "out/a.stl");
        assert_eq!(slug("walk / run?"), "walk---run-");
        assert_eq!(slug("..."), "job");
    }
}
