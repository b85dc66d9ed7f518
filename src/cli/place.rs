//! Compositions: a recipe with `[[place]]` tables puts several sculptures
//! (the same or other inputs, each with its own clip, time range and
//! technique) into one output — the thesis's crowd of walkers. Each
//! placement is sculpted on its own, moved by `offset = [x, y, z]` mm,
//! turned by `rotate_z` degrees and scaled by `scale_by`, and the placed
//! solids are rasterised together into one checked mesh.

use std::path::Path;

use anyhow::{Context, Result, bail};
use clap::CommandFactory;
use glam::{Mat4, Quat, Vec3};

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

/// Runs a composition recipe; returns the exit code.
pub fn run(file: &Path, table: &toml::Table, text: &str, quiet: bool) -> Result<i32> {
    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let Some(toml::Value::Array(places)) = table.get("place") else {
        bail!("{}: 'place' must be [[place]] tables", file.display())
    };
    let base: toml::Table = table
        .iter()
        .filter(|(k, _)| k.as_str() != "place")
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let outputs: Vec<std::path::PathBuf> = match base.get("output") {
        Some(toml::Value::String(s)) => vec![dir.join(s)],
        Some(toml::Value::Array(a)) => a
            .iter()
            .filter_map(|v| v.as_str())
            .map(|s| dir.join(s))
            .collect(),
        _ => bail!("{}: a composition needs an output", file.display()),
    };
    let mut points: Vec<f32> = Vec::new();
    let mut tris: Vec<u32> = Vec::new();
    let mut voxel = f64::INFINITY;
    let mut print = futurist::print::PrintSettings::default();
    for (i, p) in places.iter().enumerate() {
        let p = p
            .as_table()
            .with_context(|| format!("{}: place {} is not a table", file.display(), i + 1))?;
        let mut merged = base.clone();
        for (k, v) in p {
            merged.insert(k.clone(), v.clone());
        }
        let offset = floats(merged.remove("offset").as_ref(), 3, "offset")?.unwrap_or(vec![0.0; 3]);
        let turn = floats(merged.remove("rotate_z").as_ref(), 1, "rotate_z")?.map_or(0.0, |v| v[0]);
        let scale =
            floats(merged.remove("scale_by").as_ref(), 1, "scale_by")?.map_or(1.0, |v| v[0]);
        if !(scale.is_finite() && scale > 0.0) {
            bail!("place {}: scale_by must be positive", i + 1);
        }
        let mut argv = vec!["futurist".to_string(), "sculpt".to_string()];
        argv.extend(recipe::table_to_flags(&merged, file, text, &dir, &[])?);
        let command =
            super::Cli::command().mut_subcommand("sculpt", |c| c.args_override_self(true));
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
        print = settings.print;
        let scene = futurist::scene::load_path(args.input())?;
        let label = format!("place {} {}", i + 1, args.input().display());
        let s = super::bar::with_stages(quiet, &label, None, |progress| {
            futurist::sculpt::sculpt_with_progress(&scene, &settings, progress)
        })
        .with_context(|| format!("place {}", i + 1))?;
        voxel = voxel.min(s.report.voxel_mm);
        let xf = Mat4::from_scale_rotation_translation(
            Vec3::splat(scale),
            Quat::from_rotation_z(turn.to_radians()),
            Vec3::from_slice(&offset),
        );
        let base_index = (points.len() / 3) as u32;
        points.extend(
            s.mesh
                .positions
                .iter()
                .flat_map(|q| xf.transform_point3(Vec3::from(*q)).to_array()),
        );
        tris.extend(s.mesh.triangles.iter().flatten().map(|v| v + base_index));
        if !quiet {
            eprintln!(
                "placed {} ({} triangles)",
                args.input().display(),
                s.mesh.triangles.len()
            );
        }
    }
    let mut ls = futurist::vdb::LevelSet::from_mesh(
        &points,
        &tris,
        voxel,
        futurist::vdb::DEFAULT_HALF_WIDTH,
    )?;
    let clean = futurist::mesh::solid::CleanSettings {
        floor_mm3: futurist::finish::dust_floor(print.min_wall, voxel),
        keep_cavities: false,
    };
    let (mesh, _) = futurist::mesh::solid::mesh_clean(&mut ls, &clean)?;
    let report = futurist::print::print_check(&mesh, &print)?;
    if let Some(why) = report.mesh.failure() {
        bail!("the composition failed the printability check ({why}); nothing written");
    }
    for o in &outputs {
        match futurist::sculpt::Format::from_path(o)? {
            futurist::sculpt::Format::Mesh(f) => {
                futurist::mesh::export::write_atomic(o, &f.bytes(&mesh))?
            }
            futurist::sculpt::Format::Vdb => {
                futurist::mesh::export::write_atomic_with(o, |t| ls.write_vdb(t, "futurist"))?
            }
        }
        if !quiet {
            println!("wrote {}: {}", o.display(), super::describe(&report.mesh));
        }
    }
    for p in &report.problems {
        eprintln!("futurist: warning: {p}");
    }
    Ok(0)
}
