//! Recipes: every `sculpt` choice in a TOML file whose keys are the long flag
//! names (`input = "walk.glb"`, `technique = "spatial"`, `spacing_rel = 0.5`).
//! A recipe becomes flags in front of the command line's own, so the command
//! line overrides it and every value goes through the same validation.
//! Relative paths in a recipe are relative to the recipe's folder.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{ArgAction, ArgMatches, CommandFactory};

/// Keys whose values are paths.
const PATH_KEYS: [&str; 5] = ["input", "output", "report", "preview", "save_recipe"];

/// The long names `sculpt` accepts, with underscores (TOML style).
pub fn known_keys() -> Vec<String> {
    let cmd = super::Cli::command();
    let sculpt = cmd.find_subcommand("sculpt").expect("sculpt subcommand");
    sculpt
        .get_arguments()
        .filter_map(|a| a.get_long().map(|l| l.replace('-', "_")))
        .filter(|k| k != "help" && k != "recipe")
        .collect()
}

fn line_of(text: &str, key: &str) -> usize {
    text.lines()
        .position(|l| {
            let t = l.trim_start();
            t.strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map_or(0, |i| i + 1)
}

fn scalar(v: &toml::Value) -> Option<String> {
    match v {
        toml::Value::String(s) => Some(s.clone()),
        toml::Value::Integer(i) => Some(i.to_string()),
        toml::Value::Float(f) => Some(f.to_string()),
        _ => None,
    }
}

/// Flags for the keys of `table` (from `file`, whose text is `text`), paths
/// resolved against `dir`. `skip` names keys the command line already sets.
pub fn table_to_flags(
    table: &toml::Table,
    file: &Path,
    text: &str,
    dir: &Path,
    skip: &[String],
) -> Result<Vec<String>> {
    let known = known_keys();
    let mut out = Vec::new();
    for (key, value) in table {
        if !known.contains(key) {
            bail!(
                "{} line {}: unknown key '{key}' (keys are sculpt's long flag names, e.g. count, spacing_rel)",
                file.display(),
                line_of(text, key)
            );
        }
        if skip.contains(key) {
            continue;
        }
        let flag = format!("--{}", key.replace('_', "-"));
        let resolve = |s: String| -> String {
            if PATH_KEYS.contains(&key.as_str()) && Path::new(&s).is_relative() {
                dir.join(s).display().to_string()
            } else {
                s
            }
        };
        match value {
            toml::Value::Boolean(true) => out.push(flag),
            toml::Value::Boolean(false) => {}
            toml::Value::Array(items) => {
                for item in items {
                    let s = scalar(item).with_context(|| {
                        format!(
                            "{} line {}: '{key}' holds a value that is not a string or number",
                            file.display(),
                            line_of(text, key)
                        )
                    })?;
                    out.push(format!("{flag}={}", resolve(s)));
                }
            }
            other => {
                let s = scalar(other).with_context(|| {
                    format!(
                        "{} line {}: '{key}' must be a string, number or boolean",
                        file.display(),
                        line_of(text, key)
                    )
                })?;
                out.push(format!("{flag}={}", resolve(s)));
            }
        }
    }
    Ok(out)
}

/// Reads a recipe file into a TOML table.
pub fn read(path: &Path) -> Result<(toml::Table, String)> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading recipe {}", path.display()))?;
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        anyhow::anyhow!("{}: {}", path.display(), e.to_string().replace('\n', " "))
    })?;
    Ok((table, text))
}

/// Keys the user's own `sculpt` tokens set (so a recipe's value is dropped).
pub fn keys_in_tokens(tokens: &[String]) -> Vec<String> {
    let cmd = super::Cli::command();
    let sculpt = cmd.find_subcommand("sculpt").expect("sculpt subcommand");
    let mut keys = Vec::new();
    for t in tokens {
        if let Some(long) = t.strip_prefix("--") {
            keys.push(long.split('=').next().unwrap_or("").replace('-', "_"));
        } else if let Some(short) = t.strip_prefix('-').and_then(|s| s.chars().next())
            && let Some(a) = sculpt
                .get_arguments()
                .find(|a| a.get_short() == Some(short))
            && let Some(l) = a.get_long()
        {
            keys.push(l.replace('-', "_"));
        }
    }
    // A positional input (a token that is not a flag or a flag's value) sets `input`.
    keys
}

/// Rewrites `futurist sculpt … --recipe FILE …` into plain flags.
pub fn expand(args: Vec<String>) -> Result<Vec<String>> {
    let Some(pos) = args
        .iter()
        .position(|a| a == "--recipe" || a.starts_with("--recipe="))
    else {
        return Ok(args);
    };
    if args.get(1).map(String::as_str) != Some("sculpt") {
        return Ok(args);
    }
    let (file, rest): (PathBuf, Vec<String>) = if let Some(v) = args[pos].strip_prefix("--recipe=")
    {
        (
            PathBuf::from(v),
            args[2..pos]
                .iter()
                .chain(&args[pos + 1..])
                .cloned()
                .collect(),
        )
    } else {
        let v = args.get(pos + 1).context("--recipe needs a file")?;
        (
            PathBuf::from(v),
            args[2..pos]
                .iter()
                .chain(&args[pos + 2..])
                .cloned()
                .collect(),
        )
    };
    let (table, text) = read(&file)?;
    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut skip = keys_in_tokens(&rest);
    if rest
        .iter()
        .any(|t| !t.starts_with('-') && MeshLike::is_input(t))
    {
        skip.push("input".into());
    }
    let mut out = vec![args[0].clone(), "sculpt".into()];
    out.extend(table_to_flags(&table, &file, &text, &dir, &skip)?);
    out.extend(rest);
    Ok(out)
}

struct MeshLike;
impl MeshLike {
    fn is_input(t: &str) -> bool {
        let l = t.to_ascii_lowercase();
        l.ends_with(".glb") || l.ends_with(".gltf")
    }
}

/// `path` (relative to the working directory) as seen from `dir`.
fn relative_to(path: &Path, dir: &Path) -> PathBuf {
    let cwd = std::env::current_dir().unwrap_or_default();
    let abs = |p: &Path| -> Vec<std::path::Component<'static>> {
        let full = if p.is_absolute() {
            p.to_path_buf()
        } else {
            cwd.join(p)
        };
        let mut out: Vec<std::path::Component<'static>> = Vec::new();
        for c in full.components() {
            match c {
                std::path::Component::ParentDir => {
                    out.pop();
                }
                std::path::Component::CurDir => {}
                other => out.push(match other {
                    std::path::Component::Normal(n) => std::path::Component::Normal(Box::leak(
                        n.to_os_string().into_boxed_os_str(),
                    )),
                    std::path::Component::RootDir => std::path::Component::RootDir,
                    _ => continue,
                }),
            }
        }
        out
    };
    let (p, d) = (abs(path), abs(dir));
    let common = p.iter().zip(&d).take_while(|(a, b)| a == b).count();
    let mut rel = PathBuf::new();
    for _ in common..d.len() {
        rel.push("..");
    }
    for c in &p[common..] {
        rel.push(c.as_os_str());
    }
    rel
}

/// The effective values of a parsed `sculpt` as a recipe saved in `dir`
/// (every key, defaults included; paths relative to `dir`).
pub fn from_matches(m: &ArgMatches, dir: &Path) -> toml::Table {
    let cmd = super::Cli::command();
    let sculpt = cmd.find_subcommand("sculpt").expect("sculpt subcommand");
    let mut t = toml::Table::new();
    for a in sculpt.get_arguments() {
        let id = a.get_id().as_str();
        let Some(long) = a.get_long() else {
            // The positional input is saved as `input`.
            if id == "input_pos"
                && let Some(v) = m.get_raw(id).and_then(|mut r| r.next())
            {
                t.insert(
                    "input".into(),
                    toml::Value::String(relative_to(Path::new(v), dir).display().to_string()),
                );
            }
            continue;
        };
        if matches!(long, "help" | "recipe" | "save-recipe") {
            continue;
        }
        let key = long.replace('-', "_");
        if matches!(a.get_action(), ArgAction::SetTrue) {
            if m.get_flag(id) {
                t.insert(key, toml::Value::Boolean(true));
            }
            continue;
        }
        // Options that only go with a flag are saved when given.
        if matches!(
            key.as_str(),
            "base_thickness" | "bands" | "gap" | "keep_whole" | "turntable"
        ) && m.value_source(id) == Some(clap::parser::ValueSource::DefaultValue)
        {
            continue;
        }
        let Some(raw) = m.get_raw(id) else { continue };
        let vals: Vec<toml::Value> = raw
            .map(|v| {
                let s = v.to_string_lossy().into_owned();
                if PATH_KEYS.contains(&key.as_str()) {
                    return toml::Value::String(
                        relative_to(Path::new(&s), dir).display().to_string(),
                    );
                }
                if let Ok(i) = s.parse::<i64>() {
                    toml::Value::Integer(i)
                } else if let Ok(f) = s.parse::<f64>()
                    && f.is_finite()
                {
                    toml::Value::Float(f)
                } else {
                    toml::Value::String(s)
                }
            })
            .collect();
        if matches!(a.get_action(), ArgAction::Append) {
            t.insert(key, toml::Value::Array(vals));
        } else if let Some(v) = vals.into_iter().next() {
            t.insert(key, v);
        }
    }
    t
}
