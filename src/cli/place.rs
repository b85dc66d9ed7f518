//! Compositions: a recipe with `[[place]]` tables puts several sculptures
//! (the same or other inputs, each with its own clip, time range and
//! technique) into one output — the thesis's crowd of walkers. Each
//! placement is sculpted on its own, moved by `offset = [x, y, z]` mm,
//! turned by `rotate_z` degrees and scaled by `scale_by`, and the placed
//! solids are rasterised together into one checked mesh.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::CommandFactory;
use futurist::print::PrintSettings;
use futurist::sculpt::Sculpture;
use futurist::sculpt::place::{Placement, compose_placed};

use super::recipe;

fn floats(v: Option<&toml::Value>, n: usize, what: &str) -> Result<Option<Vec<f32>>> {
    let Some(v) = v else { return Ok(None) };
    let list: Vec<f32> = match v {
        toml::Value::Array(a) => a
            .iter()
            .map(|x| {
                x.as_float()
                    .or_else(|| x.as_integer().map(|i| i as f64))
                    .map(|f| f as f32)
            })
            .collect::<Option<_>>(),
        toml::Value::Float(f) => Some(vec![*f as f32]),
        toml::Value::Integer(i) => Some(vec![*i as f32]),
        _ => None,
    }
    .with_context(|| format!("{what} must be numbers"))?;
    if list.len() != n {
        bail!("{what} needs {n} number(s), got {}", list.len());
    }
    Ok(Some(list))
}

/// The recipe's `[[place]]` tables, each merged over the recipe's other
/// keys.
fn placements(file: &Path, table: &toml::Table) -> Result<Vec<toml::Table>> {
    let Some(toml::Value::Array(places)) = table.get("place") else {
        bail!("{}: 'place' must be [[place]] tables", file.display())
    };
    let base: toml::Table = table
        .iter()
        .filter(|(k, _)| k.as_str() != "place")
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    places
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let p = p
                .as_table()
                .with_context(|| format!("{}: place {} is not a table", file.display(), i + 1))?;
            let mut merged = base.clone();
            merged.extend(p.iter().map(|(k, v)| (k.clone(), v.clone())));
            Ok(merged)
        })
        .collect()
}

/// The composition's outputs (relative to the recipe's folder).
fn outputs(file: &Path, table: &toml::Table, dir: &Path) -> Result<Vec<PathBuf>> {
    Ok(match table.get("output") {
        Some(toml::Value::String(s)) => vec![dir.join(s)],
        Some(toml::Value::Array(a)) => a
            .iter()
            .filter_map(|v| v.as_str())
            .map(|s| dir.join(s))
            .collect(),
        _ => bail!("{}: a composition needs an output", file.display()),
    })
}

/// Sculpts one placement: its keys as `sculpt` flags (through the same
/// parsing and validation), its offset, turn and scale as a [`Placement`].
fn place_one(
    i: usize,
    mut merged: toml::Table,
    file: &Path,
    text: &str,
    quiet: bool,
) -> Result<(Sculpture, Placement, PrintSettings)> {
    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let offset = floats(merged.remove("offset").as_ref(), 3, "offset")?.unwrap_or(vec![0.0; 3]);
    let turn = floats(merged.remove("rotate_z").as_ref(), 1, "rotate_z")?.map_or(0.0, |v| v[0]);
    let scale = floats(merged.remove("scale_by").as_ref(), 1, "scale_by")?.map_or(1.0, |v| v[0]);
    if !(scale.is_finite() && scale > 0.0) {
        bail!("place {}: scale_by must be positive", i + 1);
    }
    let mut argv = vec!["futurist".to_string(), "sculpt".to_string()];
    argv.extend(recipe::table_to_flags(&merged, file, text, &dir, &[])?);
    let command = super::Cli::command().mut_subcommand("sculpt", |c| c.args_override_self(true));
    let m = command.try_get_matches_from(&argv).map_err(|e| {
        anyhow::anyhow!(
            "place {}: {}",
            i + 1,
            e.to_string().lines().next().unwrap_or("")
        )
    })?;
    let cli = <super::Cli as clap::FromArgMatches>::from_arg_matches(&m)?;
    let super::Command::Sculpt(args) = &cli.command else {
        bail!("not a sculpt recipe")
    };
    let settings = args.settings()?;
    if settings.colour != futurist::colour::Colouring::None {
        bail!(
            "place {}: --colour is not supported in a composition of [[place]] sculptures (colour each one on its own)",
            i + 1
        );
    }
    let scene = futurist::scene::load_path(args.input())?;
    let label = format!("place {} {}", i + 1, args.input().display());
    let s = super::bar::with_stages(quiet, &label, None, |progress| {
        futurist::sculpt::sculpt(&scene, &settings, progress)
    })
    .with_context(|| format!("place {}", i + 1))?;
    if !quiet {
        eprintln!(
            "placed {} ({} triangles)",
            args.input().display(),
            s.mesh.triangles.len()
        );
    }
    let placement = Placement {
        offset: [offset[0], offset[1], offset[2]],
        rotate_z_deg: turn,
        scale,
    };
    Ok((s, placement, settings.print))
}

/// Runs a composition recipe; returns the exit code.
pub fn run(file: &Path, table: &toml::Table, text: &str, quiet: bool) -> Result<i32> {
    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let outputs = outputs(file, table, &dir)?;
    let mut placed = Vec::new();
    let mut print = PrintSettings::default();
    for (i, merged) in placements(file, table)?.into_iter().enumerate() {
        let (s, p, pr) = place_one(i, merged, file, text, quiet)?;
        print = pr;
        placed.push((s, p));
    }
    let pieces: Vec<(&Sculpture, Placement)> = placed.iter().map(|(s, p)| (s, *p)).collect();
    let c = compose_placed(&pieces, &print)?;
    if let Some(why) = c.print.mesh.failure() {
        bail!("the composition failed the printability check ({why}); nothing written");
    }
    for o in &outputs {
        c.write(o)?;
        if !quiet {
            println!("wrote {}: {}", o.display(), super::describe(&c.print.mesh));
        }
    }
    let (lo, hi) = c.mesh.bounds();
    let longest = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f32::max);
    if !(futurist::mesh::units::SUSPICIOUSLY_SMALL_MM
        ..=futurist::mesh::units::SUSPICIOUSLY_LARGE_MM)
        .contains(&longest)
    {
        eprintln!(
            "futurist: warning: the composition is {longest:.2} mm across: check the placements' scale_by (sculptures are sized in millimetres by size)"
        );
    }
    for p in &c.print.problems {
        eprintln!("futurist: warning: {p}");
    }
    Ok(0)
}
