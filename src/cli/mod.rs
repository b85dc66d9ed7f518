//! Commands: `inspect`, `sculpt`, `check`, `demo`. Exit codes: 0 ok, 1 failure, 2 usage.

mod bar;
mod batch;
mod collect;
mod demo;
mod docs;
mod flags;
mod gallery;
mod inspect;
mod place;
mod recipe;
mod shard;
mod sheet;
mod studio;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use futurist::colour::palette::Rgb;
use futurist::mesh::check::MeshReport;
use futurist::mesh::units::Units;
use futurist::print::PrintSettings;
use futurist::progress::Progress;
use futurist::render::{Copies, Style, Subject};
use futurist::sculpt::recipe::Recipe;
use futurist::sculpt::{self, PartsMode, Settings};

#[derive(Parser)]
#[command(
    name = "futurist",
    version,
    about = "Sculptures of motion from animated glTF: printable, watertight solids of a remembered movement."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Print nothing but errors.
    #[arg(long, short, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Show what an animation holds as futurist reads it: format and conversions, clips, parts,
    /// skins, morphs, bounds, closedness.
    #[command(
        after_help = "Examples:\n  futurist inspect CesiumMan.glb\n  futurist inspect walk.fbx\n  futurist inspect 'cache/cloth_####.obj'"
    )]
    Inspect {
        /// The animation: .glb/.gltf, .fbx, .bvh, or a mesh sequence (a #### pattern or a folder).
        input: PathBuf,
        /// Machine-readable JSON on stdout.
        #[arg(long)]
        json: bool,
        /// List parts as `sculpt --parts` would make them.
        #[arg(long, value_enum, default_value_t = PartsMode::default())]
        parts: PartsMode,
        /// A mesh sequence's frames per second, as `sculpt --frame-rate`.
        #[arg(long, value_name = "FPS")]
        frame_rate: Option<f32>,
        /// A BVH skeleton's body, as `sculpt --body`.
        #[arg(long, value_name = "capsules|sticks")]
        body: Option<String>,
        /// A BVH skeleton's limb radius, as `sculpt --limb`.
        #[arg(long, value_name = "F")]
        limb: Option<f32>,
    },
    /// Make a sculpture from an animation.
    #[command(
        after_help = "Example:\n  futurist sculpt CesiumMan.glb -o walk.stl --technique temporal --count 12 --size 120 --resolution 400 --report walk.json"
    )]
    Sculpt(flags::SculptArgs),
    /// List every sculpt setting: its flag and recipe key, default, limits and help.
    #[command(
        after_help = "The same settings are sculpt's flags and a recipe's keys.\n\nExamples:\n  futurist settings\n  futurist settings --json > settings.json"
    )]
    Settings {
        /// The schema as JSON (key, flag, kind, group, choices, defaults, bounds, help).
        #[arg(long)]
        json: bool,
    },
    /// Check that a mesh is printable: closed, manifold, outward, no crossings, walls, bed.
    #[command(
        after_help = "Exit 0 only when every check passes.\n\nExample:\n  futurist check walk.3mf --min-wall 0.8 --bed 220x220x250 --json"
    )]
    Check {
        /// An STL, 3MF, OBJ or PLY file.
        input: PathBuf,
        /// JSON on stdout.
        #[arg(long)]
        json: bool,
        /// Thinnest printable wall in millimetres.
        #[arg(long, default_value_t = PrintSettings::default().min_wall, value_name = "MM")]
        min_wall: f32,
        /// Build volume XxYxZ in millimetres, e.g. 220x220x250.
        #[arg(long)]
        bed: Option<String>,
        /// The unit the file is in (mesh files carry none; futurist works in millimetres).
        #[arg(long, value_enum, default_value_t = Units::Mm)]
        units: Units,
        /// Multiply every coordinate by F (after --units).
        #[arg(long, value_name = "F", default_value_t = 1.0)]
        scale: f32,
    },
    /// Run many sculptures from a TOML job file, each with a manifest; collect them into a gallery.
    #[command(
        after_help = "Job file:\n  [base]\n  input = \"walk.glb\"\n  technique = \"exploded\"\n  [sweep]\n  seed = [1, 2, 3]\n  [[job]]\n  name = \"walk\"\n  output = \"out/{name}-{seed}.stl\"\n\n--shard auto reads the shard from Slurm (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN,\nSLURM_ARRAY_TASK_COUNT), a Kubernetes indexed Job (JOB_COMPLETION_INDEX, with the count from\nauto/N or FUTURIST_SHARD_COUNT) or GNU parallel (PARALLEL_SEQ, with the count from auto/N\nor FUTURIST_SHARD_COUNT).\n\nExamples:\n  futurist batch jobs.toml --jobs 2 --resume --shard 1/4\n  futurist batch jobs.toml --resume --shard auto\n  futurist batch jobs.toml --collect"
    )]
    Batch {
        /// The job file.
        jobs_file: PathBuf,
        /// Jobs to run at once (OpenVDB already uses every core within a job).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Skip jobs whose manifest matches (same input, recipe, versions and outputs).
        #[arg(long)]
        resume: bool,
        /// This process's part: I/N (every N-th job from the I-th, 1-based), or auto / auto/N from the scheduler.
        #[arg(long, value_name = "I/N|auto[/N]")]
        shard: Option<String>,
        /// Print the jobs this shard would run (index and name) and stop.
        #[arg(long, conflicts_with = "collect")]
        list: bool,
        /// Run nothing: read every job's manifest, report what is missing, failed or stale, and write index.json, gallery.html and contact-sheet.png.
        #[arg(long, conflicts_with_all = ["shard", "resume"])]
        collect: bool,
        /// Where --collect writes (default: the job file's folder; created if missing).
        #[arg(long, value_name = "DIR", requires = "collect")]
        collect_dir: Option<PathBuf>,
        /// A JSON summary on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Render a preview picture of a mesh (STL, 3MF, OBJ, PLY; in its colours, if any) or a level set (.vdb).
    #[command(after_help = "Example:\n  futurist render walk.stl -o walk.png --turntable 8")]
    Render {
        /// A mesh file.
        input: PathBuf,
        /// The picture (PNG); with --turntable, numbered (walk_01.png, ...).
        #[arg(short, long)]
        output: PathBuf,
        /// N views around the object instead of one.
        #[arg(long, value_name = "N")]
        turntable: Option<u32>,
        /// Picture size in pixels.
        #[arg(long, default_value_t = 800)]
        pixels: u32,
        /// opaque, see-through (every part translucent, depth-ordered) or edges (the creases
        /// between a file's parts drawn; a file of one part has none).
        #[arg(
            long,
            visible_alias = "style",
            value_name = "STYLE",
            default_value = "opaque",
            value_parser = clap::builder::TypedValueParser::map(
                clap::builder::PossibleValuesParser::new(Style::NAMES),
                |s| Style::parse(&s).unwrap_or_default()
            )
        )]
        preview_style: Style,
        /// The unit the file is in (mesh files carry none; futurist works in millimetres).
        #[arg(long, value_enum, default_value_t = Units::Mm)]
        units: Units,
        /// Multiply every coordinate by F (after --units).
        #[arg(long, value_name = "F", default_value_t = 1.0)]
        scale: f32,
    },
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    #[command(
        after_help = "Example:\n  futurist completions bash > /etc/bash_completion.d/futurist"
    )]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff).
    #[command(after_help = "Example:\n  futurist man > futurist.1 && man ./futurist.1")]
    Man,
    /// Choose a sculpture by looking at it: a local web studio (127.0.0.1 only, with a per-run token).
    #[command(
        after_help = "Prints the page's address (http://127.0.0.1:PORT/?token=...) on stdout; Ctrl-C stops it (exit 130).\nSee docs/studio.md (ssh -L for a remote machine, the security model).\n\nExamples:\n  futurist studio tests/data/CesiumMan/CesiumMan.glb --open\n  futurist studio animations/ --port 8765 --out exports"
    )]
    Studio(studio::StudioArgs),
    /// Write example sculptures from built-in animations (no input needed).
    #[command(after_help = "Example:\n  futurist demo --out demo-out")]
    Demo {
        /// Output folder (created if missing).
        #[arg(long, default_value = "futurist-demo")]
        out: PathBuf,
    },
}

/// `--colour bands N` (as the flag reads aloud) is `--colour bands --bands N`.
fn colour_shorthand(args: Vec<String>) -> Vec<String> {
    let mut out = Vec::with_capacity(args.len() + 1);
    let mut it = args.into_iter().peekable();
    while let Some(a) = it.next() {
        let bands =
            a == "--colour=bands" || (a == "--colour" && it.peek().is_some_and(|v| v == "bands"));
        out.push(a.clone());
        if !bands {
            continue;
        }
        if a == "--colour" {
            out.extend(it.next());
        }
        if let Some(n) = it.next_if(|v| v.parse::<usize>().is_ok()) {
            out.extend(["--bands".to_string(), n]);
        }
    }
    out
}

/// `futurist inspect`.
fn inspect_cmd(c: &Command) -> Result<i32> {
    let Command::Inspect {
        input,
        json,
        parts,
        frame_rate,
        body,
        limb,
    } = c
    else {
        unreachable!("inspect_cmd is called with inspect's arguments");
    };
    let options = reading_options(*frame_rate, body.as_deref(), *limb)?;
    inspect::run(input, &options, *json, matches!(parts, PartsMode::Joints))
}

/// `inspect`'s reader flags as the recipe keys `sculpt` reads them with (the
/// same limits and messages).
fn reading_options(
    frame_rate: Option<f32>,
    body: Option<&str>,
    limb: Option<f32>,
) -> Result<futurist::scene::ReadOptions> {
    let mut text = String::new();
    if let Some(v) = frame_rate {
        text.push_str(&format!("frame_rate = {v}\n"));
    }
    if let Some(v) = body {
        text.push_str(&format!("body = {v:?}\n"));
    }
    if let Some(v) = limb {
        text.push_str(&format!("limb = {v}\n"));
    }
    let reading = futurist::sculpt::recipe::Recipe::from_toml(&text, Path::new(""))?;
    Ok(reading.read_options()?)
}

/// Runs the CLI; returns the process exit code.
pub fn run() -> i32 {
    // Ctrl-C, SIGTERM (a scheduler's cancel or preemption) or SIGHUP: stop
    // every job, remove half-written temporary files, exit 130.
    let _ = ctrlc::set_handler(|| {
        futurist::progress::cancel_all();
        futurist::mesh::export::remove_temporary_files();
        eprintln!("futurist: interrupted; no partial output was left");
        std::process::exit(130);
    });
    let argv = colour_shorthand(std::env::args().collect());
    let command = Cli::command().mut_subcommand("sculpt", |c| c.args_override_self(true));
    let parsed = command
        .try_get_matches_from(&argv)
        .and_then(|m| Cli::from_arg_matches(&m).map(|c| (c, m)));
    let (cli, matches) = match parsed {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let result = match (&cli.command, matches.subcommand()) {
        (Command::Sculpt(args), Some(("sculpt", m))) => sculpt_entry(args, m, cli.quiet),
        _ => dispatch(&cli),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("futurist: error: {}", one_line(&message(&e)));
            1
        }
    }
}

/// An error as the command line says it: every setting the library names
/// by its recipe key named by its flag (`min_wall` -> `--min-wall`), the
/// causes after their contexts.
pub(crate) fn message(e: &anyhow::Error) -> String {
    e.chain()
        .map(|c| match c.downcast_ref::<futurist::Error>() {
            Some(f) => recipe::describe(f),
            None => c.to_string(),
        })
        .collect::<Vec<_>>()
        .join(": ")
}

/// `futurist sculpt`: the recipe file (if any) with the flags given over
/// it, saved if asked, then one sculpture, a sequence or a composition.
fn sculpt_entry(args: &flags::SculptArgs, m: &clap::ArgMatches, quiet: bool) -> Result<i32> {
    let flags = recipe::of_flags(m)?;
    let recipe = match &args.recipe {
        Some(file) => recipe::read(file)?.overlay(&flags)?,
        None => flags,
    };
    if !recipe.place.is_empty() {
        let file = args.recipe.as_deref().unwrap_or(Path::new(""));
        return place::run(file, &recipe, quiet);
    }
    for (what, missing) in [
        ("INPUT", recipe.input.is_none()),
        ("-o/--output", recipe.output.is_empty()),
    ] {
        if missing {
            eprintln!(
                "futurist: error: sculpt needs {what} (on the command line or in the recipe)"
            );
            return Ok(2);
        }
    }
    if let Some(path) = &recipe.save_recipe {
        recipe::save(&recipe, path)?;
    }
    sculpt_cmd(&recipe, quiet, None)
}

fn dispatch(cli: &Cli) -> Result<i32> {
    match &cli.command {
        c @ Command::Inspect { .. } => inspect_cmd(c),
        Command::Sculpt(_) => unreachable!("sculpt runs through sculpt_entry"),
        Command::Check {
            input,
            json,
            min_wall,
            bed,
            units,
            scale,
        } => check_cmd(
            input,
            *json,
            *min_wall,
            bed.as_deref(),
            unit_factor(*units, *scale)?,
            cli.quiet,
        ),
        Command::Demo { out } => demo::run(out, cli.quiet),
        Command::Studio(args) => studio::run(args, cli.quiet),
        Command::Settings { json } => flags::print_settings(*json),
        Command::Batch {
            jobs_file,
            jobs,
            resume,
            shard,
            list,
            collect,
            collect_dir,
            json,
        } => batch::run(
            jobs_file,
            &batch::Options {
                jobs_at_once: *jobs,
                resume: *resume,
                shard: shard.as_deref(),
                list: *list,
                collect: collect.then_some(collect_dir.as_deref()),
                json: *json,
                quiet: cli.quiet,
            },
        ),
        Command::Render {
            input,
            output,
            turntable,
            pixels,
            preview_style,
            units,
            scale,
        } => render_cmd(
            input,
            output,
            (*turntable, *pixels, *preview_style),
            unit_factor(*units, *scale)?,
            cli.quiet,
        ),
        Command::Completions { shell } => {
            clap_complete::generate(
                *shell,
                &mut Cli::command(),
                "futurist",
                &mut std::io::stdout(),
            );
            Ok(0)
        }
        Command::Man => {
            clap_mangen::Man::new(Cli::command()).render(&mut std::io::stdout())?;
            Ok(0)
        }
    }
}

pub(crate) fn describe(m: &MeshReport) -> String {
    format!(
        "{} triangles, volume {:.1} mm³, {} bod{}{}, bbox {:.1} x {:.1} x {:.1} mm, {}",
        m.triangles,
        m.volume,
        m.bodies,
        if m.bodies == 1 { "y" } else { "ies" },
        if m.cavities > 0 {
            format!(" ({} cavities)", m.cavities)
        } else {
            String::new()
        },
        m.bbox_max[0] - m.bbox_min[0],
        m.bbox_max[1] - m.bbox_min[1],
        m.bbox_max[2] - m.bbox_min[2],
        match m.failure() {
            None => "closed, manifold, outward: printable".to_string(),
            Some(f) => format!("NOT printable: {f}"),
        }
    )
}

/// An error as one line: line breaks as spaces, other control characters
/// (from a file name or a name in a file) escaped, so that the message can
/// neither break the line nor drive the terminal.
pub(crate) fn one_line(msg: &str) -> String {
    msg.chars()
        .map(|c| match c {
            '\n' | '\r' => " ".to_string(),
            c if c.is_control() => c.escape_default().to_string(),
            c => c.to_string(),
        })
        .collect()
}

/// Validates outputs before any work: known formats, not the input, distinct.
pub(crate) fn check_outputs(input: &Path, outputs: &[PathBuf]) -> Result<()> {
    for (i, o) in outputs.iter().enumerate() {
        sculpt::Format::from_path(o)?;
        futurist::mesh::export::refuse_overwriting(o, input)?;
        if outputs[..i].contains(o) {
            bail!("output {} is given twice", o.display());
        }
        if let Some(dir) = o.parent().filter(|d| !d.as_os_str().is_empty())
            && !dir.is_dir()
        {
            bail!("output folder {} does not exist", dir.display());
        }
    }
    Ok(())
}

/// `futurist sculpt`; `progress` is given when a batch runs the job.
fn sculpt_cmd(recipe: &Recipe, quiet: bool, progress: Option<&Progress>) -> Result<i32> {
    sculpt_meshes(recipe, quiet, progress).map(|_| 0)
}

/// `futurist sculpt`'s work: the check of each mesh written (one, or one per
/// frame of an elastic `--sequence`).
fn sculpt_meshes(
    args: &Recipe,
    quiet: bool,
    progress: Option<&Progress>,
) -> Result<Vec<MeshReport>> {
    let input = args.input()?;
    check_outputs(input, &args.output)?;
    for side in [&args.report, &args.preview].into_iter().flatten() {
        futurist::mesh::export::refuse_overwriting(side, input)?;
        if args.output.contains(side) {
            bail!(
                "{} is given both as an output and as a report or preview",
                side.display()
            );
        }
    }
    let settings = args.settings()?;
    for o in &args.output {
        futurist::colour::check_output(o, settings.colour)?;
    }
    let scene = futurist::scene::open(input, &args.read_options()?)?;
    if args.sequence {
        let mut reports = Vec::new();
        for (k, frame) in args.frames(&scene)?.iter().enumerate() {
            let number = |p: &Path| numbered(p, k + 1);
            let job = Job {
                settings: frame,
                outputs: args.output.iter().map(|o| number(o)).collect(),
                report: args.report.as_deref().map(number),
                preview: args.preview.as_deref().map(number),
                card: progress.is_some(),
            };
            reports.push(write_sculpture(args, &scene, &job, quiet, progress)?);
        }
        return Ok(reports);
    }
    let job = Job {
        settings: &settings,
        outputs: args.output.clone(),
        report: args.report.clone(),
        preview: args.preview.clone(),
        card: progress.is_some(),
    };
    Ok(vec![write_sculpture(args, &scene, &job, quiet, progress)?])
}

/// One sculpture to make and where its files go (a sequence's frame has
/// its own, numbered).
struct Job<'a> {
    settings: &'a Settings,
    outputs: Vec<PathBuf>,
    report: Option<PathBuf>,
    preview: Option<PathBuf>,
    /// The preview is a batch job's gallery card ([`gallery::card_style`]).
    card: bool,
}

/// `out.stl` -> `out_0007.stl`.
fn numbered(p: &Path, k: usize) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = p
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    p.with_file_name(format!("{stem}_{k:04}{ext}"))
}

/// Sculpts once and writes outputs, preview and report, with a progress bar
/// on a terminal. `progress`, if given, is reported into instead (a batch
/// shows it in its own bar). Returns the written mesh's check.
fn write_sculpture(
    args: &Recipe,
    scene: &futurist::scene::Scene,
    job: &Job,
    quiet: bool,
    progress: Option<&Progress>,
) -> Result<MeshReport> {
    let label = format!(
        "{} {}",
        if args.sequence { "frame" } else { "sculpting" },
        job.outputs.first().and_then(|o| o.file_name()).map_or_else(
            || args.input.clone().unwrap_or_default().display().to_string(),
            |n| n.to_string_lossy().into_owned()
        )
    );
    bar::with_stages(quiet, &label, progress, |progress| {
        write_sculpture_in(args, scene, job, quiet, progress)
    })
}

fn write_sculpture_in(
    args: &Recipe,
    scene: &futurist::scene::Scene,
    job: &Job,
    quiet: bool,
    progress: &Progress,
) -> Result<MeshReport> {
    let Job {
        settings,
        outputs,
        report,
        preview,
        card,
    } = job;
    let sculpture = sculpt::sculpt(scene, settings, progress)?;
    let rep = &sculpture.report;
    if !quiet {
        print_notes(rep, args.json);
    }
    if let Some(why) = rep.mesh.failure() {
        bail!("the mesh failed the printability check ({why}); nothing written");
    }
    if !quiet && !args.json {
        for line in colour_lines(&sculpture) {
            bar::above(|| println!("{line}"));
        }
    }
    progress.begin("write");
    for (k, o) in outputs.iter().enumerate() {
        progress.part(k, outputs.len());
        sculpture
            .write(o)
            .with_context(|| format!("writing {}", o.display()))?;
        if !quiet && !args.json {
            bar::above(|| println!("wrote {}: {}", o.display(), describe(&rep.mesh)));
            if let Some(r) = &rep.reduction {
                bar::above(|| println!("  {}", recipe::words(&r.summary())));
            }
            for (b, p) in sculpture.bands.iter().zip(sculpture.band_paths(o)) {
                bar::above(|| println!("wrote {}: {}", p.display(), describe(&b.print.mesh)));
            }
        }
    }
    if args.json {
        let text = serde_json::to_string_pretty(&serde_json::json!({
            "input": args.input.clone().unwrap_or_default().display().to_string(),
            "outputs": outputs,
            "report": rep,
        }))?;
        bar::above(|| println!("{text}"));
    }
    if let Some(p) = preview {
        progress.begin("preview");
        let (mesh, colours) = sculpture.preview()?;
        let subject = Subject::with(&mesh, colours.as_deref(), &sculpture.copies);
        let copies = rep.copies_per_part.iter().copied().max().unwrap_or(0);
        let style = match card {
            true => gallery::card_style(args.preview_style, copies),
            false => args.preview_style.unwrap_or_default(),
        };
        write_pictures(&subject, style, p, args.turntable, 800)?;
    }
    if let Some(r) = report {
        let json = serde_json::to_vec_pretty(&serde_json::json!({
            "input": args.input.clone().unwrap_or_default().display().to_string(),
            "outputs": outputs.iter().map(|o| o.display().to_string()).collect::<Vec<_>>(),
            "report": rep,
        }))?;
        futurist::mesh::export::write_atomic(r, &json)?;
    }
    Ok(rep.mesh.clone())
}

/// The report's warnings and the sweep's line, above the progress bar.
fn print_notes(rep: &sculpt::Report, json: bool) {
    bar::above(|| {
        for w in &rep.warnings {
            eprintln!("futurist: warning: {}", recipe::words(w));
        }
    });
    for p in rep.paths.iter().filter(|_| !json) {
        bar::above(|| println!("{}", p.line()));
    }
    if let Some(line) = rep.joining().filter(|_| !json) {
        bar::above(|| println!("{}", recipe::words(&line)));
    }
    if let Some(s) = rep.sweep.as_ref().filter(|_| !json) {
        let fastest = if s.fastest_mm_per_s > 0.0 {
            format!(
                "fastest point {:.0} mm/s ({}, at {:.2} s)",
                s.fastest_mm_per_s, s.fastest_part, s.fastest_at_s
            )
        } else {
            "nothing moves between samples".into()
        };
        bar::above(|| {
            println!(
                "swept {} intervals between {} samples (within {:.3} mm); {fastest}",
                s.intervals, s.samples, s.tolerance_mm
            )
        });
    }
}

/// What time as colour made, one line each: the palette's range, or every
/// band with its span, volume and pieces.
fn colour_lines(s: &sculpt::Sculpture) -> Vec<String> {
    let Some(c) = &s.report.colour else {
        return Vec::new();
    };
    let mut lines = Vec::new();
    if let Some((lo, hi)) = c.vertex_times_s {
        let legend: Vec<String> = c
            .legend
            .iter()
            .map(|(t, hex)| format!("{t:.2} s {hex}"))
            .collect();
        lines.push(format!(
            "coloured by time in {} ({}); vertices from {lo:.2} s to {hi:.2} s",
            c.palette,
            legend.join(", ")
        ));
    }
    if !c.bands.is_empty() {
        lines.push(format!("{} bands by time in {}:", c.bands.len(), c.palette));
    }
    for b in &c.bands {
        let merged = match b.pieces_merged_in {
            0 => String::new(),
            n => format!(", {n} thin piece(s) from a neighbour"),
        };
        lines.push(format!(
            "  band {} ({}): {:.2} s to {:.2} s, {:.1} mm³ in {} piece(s){merged}",
            b.band, b.colour, b.from_s, b.to_s, b.volume_mm3, b.bodies
        ));
    }
    lines
}

/// One picture, or `n` around the object numbered `stem_01.png`, ..., of
/// `subject` in `style`.
pub(crate) fn write_pictures(
    subject: &Subject,
    style: Style,
    path: &Path,
    turntable: Option<u32>,
    pixels: u32,
) -> Result<()> {
    use futurist::render::{View, render_styled};
    let render = |view: &View| render_styled(subject, style, view);
    match turntable {
        None => futurist::mesh::export::write_atomic(
            path,
            &render(&View {
                pixels,
                ..View::default()
            })?
            .png_bytes()?,
        )?,
        Some(0) => bail!("--turntable needs at least 1 view"),
        Some(n) => {
            for k in 0..n {
                let view = View {
                    pixels,
                    azimuth: View::default().azimuth + 360.0 * k as f32 / n as f32,
                    ..View::default()
                };
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let p = path.with_file_name(format!("{stem}_{:02}.png", k + 1));
                futurist::mesh::export::write_atomic(&p, &render(&view)?.png_bytes()?)?;
            }
        }
    }
    Ok(())
}

/// Millimetres per file unit, from `--units` and `--scale`.
fn unit_factor(units: Units, scale: f32) -> Result<f32> {
    if !(scale.is_finite() && scale > 0.0) {
        bail!("--scale must be a positive number, got {scale}");
    }
    Ok(units.to_mm() * scale)
}

/// Reads a mesh file in `factor` millimetres per unit, with its vertex
/// colours if it has them (PLY, OBJ, 3MF).
fn read_scaled(input: &Path, factor: f32) -> Result<(futurist::mesh::TriMesh, Option<Vec<Rgb>>)> {
    let (mut mesh, colours) = futurist::mesh::formats::read_mesh_coloured(input)?;
    scale_mesh(&mut mesh, factor);
    Ok((mesh, colours))
}

/// Multiplies every coordinate by `factor`.
fn scale_mesh(mesh: &mut futurist::mesh::TriMesh, factor: f32) {
    if factor != 1.0 {
        for p in &mut mesh.positions {
            *p = p.map(|v| v * factor);
        }
    }
}

/// The unit hint for a mesh, if its size looks like another unit.
pub(crate) fn unit_hint(mesh: &futurist::mesh::TriMesh) -> Option<String> {
    let (lo, hi) = mesh.bounds();
    futurist::mesh::units::hint((0..3).map(|k| hi[k] - lo[k]).fold(0.0, f32::max))
}

/// `futurist render`: `(turntable, pixels, style)` as its flags give them.
fn render_cmd(
    input: &Path,
    output: &Path,
    (turntable, pixels, style): (Option<u32>, u32, Style),
    factor: f32,
    quiet: bool,
) -> Result<i32> {
    if output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
        != Some("png")
    {
        bail!("{}: the picture must be a .png", output.display());
    }
    futurist::mesh::export::refuse_overwriting(output, input)?;
    let is_vdb = input
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("vdb"));
    let (mesh, colours) = if is_vdb {
        let set = futurist::vdb::LevelSet::read_vdb(input)?;
        (futurist::mesh::TriMesh::from_level_set(&set)?, None)
    } else {
        read_scaled(input, factor)?
    };
    let copies = file_parts(input, is_vdb, style, factor)?;
    let subject = Subject::with(&mesh, colours.as_deref(), &copies);
    write_pictures(&subject, style, output, turntable, pixels)?;
    if let Some(n) = futurist::render::style_note(&subject, style).filter(|_| !quiet) {
        eprintln!("futurist: note: {n}");
    }
    if let Some(h) = unit_hint(&mesh).filter(|_| !quiet) {
        eprintln!("futurist: note: {}", recipe::words(&h));
    }
    if !quiet {
        println!("rendered {} -> {}", input.display(), output.display());
    }
    Ok(0)
}

/// A file's parts as layers for the see-through and edges styles (none
/// for opaque, a level set, or a file of one part).
fn file_parts(input: &Path, is_vdb: bool, style: Style, factor: f32) -> Result<Copies> {
    if style == Style::Opaque || is_vdb {
        return Ok(Copies::default());
    }
    let mut parts: Vec<_> = futurist::mesh::formats::read_mesh_parts(input)?
        .into_iter()
        .map(|(_, m)| m)
        .collect();
    parts.iter_mut().for_each(|m| scale_mesh(m, factor));
    let palette = futurist::colour::palette::Palette::parse(sculpt::DEFAULT_PALETTE)?;
    Ok(Copies::from_parts(parts, &palette))
}

fn check_cmd(
    input: &Path,
    json: bool,
    min_wall: f32,
    bed: Option<&str>,
    factor: f32,
    quiet: bool,
) -> Result<i32> {
    if !(min_wall.is_finite() && min_wall >= 0.0) {
        bail!("--min-wall must be zero or positive, got {min_wall}");
    }
    let settings = futurist::print::PrintSettings {
        min_wall,
        bed: bed.map(futurist::print::parse_bed).transpose()?,
        probe_voxel: None,
    };
    let label = format!("checking {}", input.display());
    let checked = bar::with_stages(quiet, &label, None, |progress| -> Result<_> {
        progress.begin("read");
        let mut parts = futurist::mesh::formats::read_mesh_parts(input)?;
        let mut all = futurist::mesh::TriMesh::default();
        for (_, mesh) in &mut parts {
            scale_mesh(mesh, factor);
            all.positions.extend_from_slice(&mesh.positions);
        }
        progress.begin("check");
        let reports = parts
            .iter()
            .map(|(name, mesh)| {
                futurist::print::print_check(mesh, &settings, progress).map(|r| (name.clone(), r))
            })
            .collect::<futurist::Result<Vec<_>>>()?;
        Ok((reports, unit_hint(&all)))
    })?;
    let (reports, hint) = checked;
    let printable = reports.iter().all(|(_, r)| r.printable());
    if let [(_, r)] = &reports[..] {
        print_check_report(input, r, hint.as_deref(), json)?;
        return Ok(if printable { 0 } else { 1 });
    }
    if json {
        let parts = reports
            .iter()
            .map(|(name, r)| {
                let mut v = serde_json::to_value(r)?;
                v["name"] = serde_json::json!(name);
                Ok(v)
            })
            .collect::<Result<Vec<_>>>()?;
        let v = serde_json::json!({"parts": parts, "printable": printable, "unit_hint": hint});
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("{}: {} parts", input.display(), reports.len());
        for (k, (name, r)) in reports.iter().enumerate() {
            let name = futurist::scene::display_name(name);
            println!("  part {} \"{name}\": {}", k + 1, describe(&r.mesh));
            for p in &r.problems {
                println!("    problem: {}", recipe::words(p));
            }
        }
        if let Some(h) = &hint {
            println!("  note: {}", recipe::words(h));
        }
        let failing: Vec<String> = reports
            .iter()
            .enumerate()
            .filter(|(_, (_, r))| !r.printable())
            .map(|(k, _)| (k + 1).to_string())
            .collect();
        if failing.is_empty() {
            println!("  printable (every part)");
        } else {
            println!("  NOT printable (part {})", failing.join(", "));
        }
    }
    Ok(if printable { 0 } else { 1 })
}

/// `futurist check`'s output for a file of one solid.
fn print_check_report(
    input: &Path,
    r: &futurist::print::PrintReport,
    hint: Option<&str>,
    json: bool,
) -> Result<()> {
    if json {
        let mut v = serde_json::to_value(r)?;
        v["unit_hint"] = serde_json::json!(hint);
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("{}: {}", input.display(), describe(&r.mesh));
        for p in &r.problems {
            println!("  problem: {}", recipe::words(p));
        }
        if let Some(h) = hint {
            println!("  note: {}", recipe::words(h));
        }
        println!(
            "  {}",
            if r.printable() {
                "printable"
            } else {
                "NOT printable"
            }
        );
    }
    Ok(())
}
