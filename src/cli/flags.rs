//! `sculpt`'s flags, built from the library's settings schema
//! ([`futurist::sculpt::schema`]): one long flag per setting (its key with
//! `-` for `_`), with the setting's help, value name, choices, default (read
//! from the library's `Default`s), the flag it excludes or goes with, under
//! a heading per group. Nothing about a setting is written here: a new
//! setting in the library is a new flag.
//!
//! The values are read back from the matches as a recipe
//! ([`super::recipe::of_flags`]), so [`SculptArgs`] keeps only `--recipe`.

use std::path::PathBuf;

use clap::builder::PossibleValuesParser;
use clap::{Arg, ArgAction, ArgMatches, Command};
use futurist::sculpt::recipe::SETTINGS;
use futurist::sculpt::schema::{Group, Kind, Setting};

/// `sculpt`'s arguments as parsed: the recipe file; every setting is read
/// from the matches by [`super::recipe::of_flags`].
pub struct SculptArgs {
    /// `--recipe FILE.toml`.
    pub recipe: Option<PathBuf>,
}

impl clap::FromArgMatches for SculptArgs {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        Ok(Self {
            recipe: m.get_one::<PathBuf>("recipe").cloned(),
        })
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(m)?;
        Ok(())
    }
}

impl clap::Args for SculptArgs {
    fn augment_args(cmd: Command) -> Command {
        let input = Arg::new("input_pos")
            .value_name("INPUT")
            .help("The animation: .glb/.gltf (plain, quantized, meshopt or Draco), .fbx, .bvh, or a mesh sequence ('frames/walk_####.obj', .ply, .stl, or a folder of numbered files).")
            .required_unless_present_any(["input", "recipe"]);
        let recipe = Arg::new("recipe")
            .long("recipe")
            .value_name("FILE.toml")
            .value_parser(clap::value_parser!(PathBuf))
            .help("Read the choices from a TOML recipe (keys = long flag names); flags given here override it.");
        let cmd = cmd.arg(input).arg(recipe);
        SETTINGS
            .iter()
            .filter(|s| s.group != Group::Placement)
            .fold(cmd, |cmd, s| {
                let cmd = cmd.arg(flag(s));
                match s.negation {
                    Some(_) => cmd.arg(negation(s)),
                    None => cmd,
                }
            })
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        Self::augment_args(cmd)
    }
}

/// The flag of setting `s`.
fn flag(s: &'static Setting) -> Arg {
    let mut a = Arg::new(s.key)
        .long(s.key.replace('_', "-"))
        .help(help(s))
        .help_heading(heading(s.group))
        .hide(s.hidden);
    a = match s.kind {
        Kind::Flag => a.action(ArgAction::SetTrue),
        Kind::Paths => a.action(ArgAction::Append),
        Kind::Choice => a.value_parser(PossibleValuesParser::new(s.choices())),
        _ => a.value_parser(move |v: &str| (s.parses)(v).map(|()| v.to_string())),
    };
    if s.kind != Kind::Flag {
        a = a.value_name(
            s.value_name
                .map_or_else(|| s.key.to_uppercase(), str::to_string),
        );
    }
    if let Some(other) = s.excludes {
        a = a.conflicts_with(other);
    }
    if let Some(other) = s.requires {
        a = a.requires(other);
    }
    if let [(_, d)] = &s.defaults()[..] {
        a = a.default_value(d.clone());
    }
    match s.key {
        "input" => a.hide(true),
        "output" => a.short('o').required_unless_present("recipe"),
        _ => a,
    }
}

/// The flag that turns off setting `s`, a flag on by default (`--pieces`
/// for `--bridge`); read back as the setting's key set to `false`.
fn negation(s: &'static Setting) -> Arg {
    let name = s.negation.unwrap_or_default();
    Arg::new(name)
        .long(name.replace('_', "-"))
        .help(in_flags(s.negation_help))
        .help_heading(heading(s.group))
        .hide(s.hidden)
        .action(ArgAction::SetTrue)
        .conflicts_with(s.key)
}

/// Library text with the settings it names (`` `key` ``) named by their
/// flags, the negating flags (`pieces`) included.
fn in_flags(text: &str) -> String {
    let as_flag = |k: &str| {
        let known = futurist::sculpt::schema::find(k).is_some()
            || futurist::sculpt::schema::negated(k).is_some();
        if known {
            format!("--{}", k.replace('_', "-"))
        } else {
            format!("`{k}`")
        }
    };
    futurist::error::name_settings(text.strip_suffix('.').unwrap_or(text), &as_flag)
}

/// The setting's help in the command line's words (settings named by their
/// flags), with its defaults where they are words or differ by technique.
fn help(s: &Setting) -> String {
    let mut text = in_flags(&s.help());
    let defaults = s.defaults();
    if let Some(words) = s.default_text {
        text.push_str(&format!(" [default: {words}]"));
    } else if defaults.len() > 1 {
        let each: Vec<String> = defaults
            .iter()
            .map(|(t, d)| format!("{}: {d}", t.name()))
            .collect();
        text.push_str(&format!(" [default: {}]", each.join(", ")));
    }
    text
}

/// The help heading of a group.
fn heading(g: Group) -> &'static str {
    match g {
        Group::Files => "Files",
        Group::Input => "Reading the input",
        Group::Technique => "Technique",
        Group::Temporal => "Temporal snapshot",
        Group::Spatial => "Spatial snapshot",
        Group::Exploded => "Exploded snapshot",
        Group::Elastic => "Motion elasticity",
        Group::Sweep => "Sweep",
        Group::Limits => "Limits",
        Group::Motion => "Motion",
        Group::Detail => "Size and detail",
        Group::Union => "Union and differentiation",
        Group::Finish => "Bridges, base and mesh",
        Group::Print => "Printing",
        Group::Colour => "Time as colour",
        Group::Placement => "Placement",
    }
}

/// `futurist settings`: every setting under its heading (flag, value, its
/// default and help), or with `json` the library's schema.
pub fn print_settings(json: bool) -> anyhow::Result<i32> {
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&futurist::sculpt::schema::to_json())?
        );
        return Ok(0);
    }
    let mut group = None;
    for s in SETTINGS.iter().filter(|s| !s.hidden) {
        if group != Some(s.group) {
            println!("\n{}:", heading(s.group));
            group = Some(s.group);
        }
        let value = match s.kind {
            Kind::Flag => String::new(),
            Kind::Choice => format!(" {}", s.choices().join("|")),
            _ => format!(" {}", s.value_name.unwrap_or("VALUE")),
        };
        println!(
            "  --{}{value}  (recipe key {})",
            s.key.replace('_', "-"),
            s.key
        );
        println!("      {}", help(s));
        if let [(_, d)] = &s.defaults()[..] {
            println!("      [default: {d}]");
        }
        if let Some(name) = s.negation {
            println!("  --{}  (recipe {} = false)", name.replace('_', "-"), s.key);
            println!("      {}", in_flags(s.negation_help));
        }
    }
    Ok(0)
}
