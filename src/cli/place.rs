//! Compositions: a recipe with `[[place]]` tables puts several sculptures
//! (the same or other inputs, each with its own clip, time range and
//! technique) into one output — the thesis's crowd of walkers. Each
//! placement is sculpted on its own, moved by `offset = [x, y, z]` mm,
//! turned by `rotate_z` degrees and scaled by `scale_by`, and the placed
//! solids are rasterised together into one checked mesh.

use std::path::Path;

use anyhow::{Context, Result, bail};
use futurist::print::PrintSettings;
use futurist::sculpt::Sculpture;
use futurist::sculpt::place::{Placement, compose_placed};
use futurist::sculpt::recipe::Recipe;

/// Sculpts one placement (its recipe over the composition's keys).
fn place_one(
    i: usize,
    recipe: &Recipe,
    placement: Placement,
    quiet: bool,
) -> Result<(Sculpture, Placement, PrintSettings)> {
    placement.validate()?;
    let settings = recipe.settings()?;
    if settings.colour != futurist::colour::Colouring::None {
        bail!(
            "--colour is not supported in a composition of [[place]] sculptures (colour each one on its own)"
        );
    }
    let input = recipe.input()?;
    let scene = recipe.open_input()?;
    let label = format!("place {} {}", i + 1, input.display());
    let s = super::bar::with_stages(quiet, &label, None, |progress| {
        futurist::sculpt::sculpt(&scene, &settings, progress)
    })?;
    if !quiet {
        eprintln!(
            "placed {} ({} triangles)",
            input.display(),
            s.mesh.triangles.len()
        );
    }
    Ok((s, placement, settings.print))
}

/// Runs a composition recipe (read from `file`); returns the exit code.
pub fn run(file: &Path, recipe: &Recipe, quiet: bool) -> Result<i32> {
    let outputs = &recipe.output;
    if outputs.is_empty() {
        bail!("{}: a composition needs an output", file.display());
    }
    let mut placed = Vec::new();
    let mut print = PrintSettings::default();
    for (i, (r, p)) in recipe.placements()?.into_iter().enumerate() {
        let (s, p, pr) = place_one(i, &r, p, quiet).with_context(|| format!("place {}", i + 1))?;
        print = pr;
        placed.push((s, p));
    }
    let pieces: Vec<(&Sculpture, Placement)> = placed.iter().map(|(s, p)| (s, *p)).collect();
    let c = compose_placed(&pieces, &print)?;
    if let Some(why) = c.print.mesh.failure() {
        bail!("the composition failed the printability check ({why}); nothing written");
    }
    for o in outputs {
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
        eprintln!("futurist: warning: {}", super::recipe::words(p));
    }
    Ok(0)
}
