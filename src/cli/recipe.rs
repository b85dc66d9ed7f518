//! Recipes on the command line: the library's [`Recipe`] read from a file,
//! built from the flags given (each long flag is its key, `-` for `_`), the
//! flags put over the file ([`Recipe::overlay`]), and saved. The library
//! names settings by their keys; [`describe`] names them by their flags.

use std::path::Path;

use anyhow::{Context, Result};
use clap::parser::ValueSource;
use clap::{ArgAction, ArgMatches, CommandFactory};
use futurist::error::RecipeError;
use futurist::sculpt::recipe::Recipe;

/// The header of a saved recipe.
const HEADER: &str = "# futurist sculpt recipe: keys are the long flag names; paths are relative to this file's folder.\n";

/// The `sculpt` subcommand as clap describes it.
fn sculpt_command() -> clap::Command {
    super::Cli::command()
        .find_subcommand("sculpt")
        .cloned()
        .unwrap_or_default()
}

/// The flags given on the command line (not their defaults), as a recipe:
/// paths stay relative to the working directory.
pub fn of_flags(m: &ArgMatches) -> Result<Recipe> {
    let mut t = toml::Table::new();
    for a in sculpt_command().get_arguments() {
        let id = a.get_id().as_str();
        if m.value_source(id) != Some(ValueSource::CommandLine) {
            continue;
        }
        let key = match a.get_long() {
            Some("help" | "recipe") => continue,
            Some(long) => long.replace('-', "_"),
            None if id == "input_pos" => "input".into(),
            None => continue,
        };
        if let Some(s) = futurist::sculpt::schema::negated(&key) {
            t.insert(s.key.into(), toml::Value::Boolean(false));
            continue;
        }
        let value = match a.get_action() {
            ArgAction::SetTrue => toml::Value::Boolean(m.get_flag(id)),
            action => {
                let mut raw = m
                    .get_raw(id)
                    .into_iter()
                    .flatten()
                    .map(|v| toml::Value::String(v.to_string_lossy().into_owned()));
                if matches!(action, ArgAction::Append) {
                    toml::Value::Array(raw.collect())
                } else {
                    let Some(v) = raw.next_back() else { continue };
                    v
                }
            }
        };
        t.insert(key, value);
    }
    Recipe::from_table(&t, Path::new(""), "").map_err(|e| anyhow::anyhow!(describe(&e)))
}

/// Reads a recipe file (relative paths from its folder); errors name the
/// file and the line.
pub fn read(path: &Path) -> Result<Recipe> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading recipe {}", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new(""));
    Recipe::from_toml(&text, dir).map_err(|e| in_file(path, &e))
}

/// Reads a table of `file` (whose text is `text`) as a recipe, relative
/// paths from `dir`; errors name the file and the line.
pub fn from_table(table: &toml::Table, file: &Path, text: &str, dir: &Path) -> Result<Recipe> {
    Recipe::from_table(table, dir, text).map_err(|e| in_file(file, &e))
}

/// `e`, read from `file`, as one message naming the file.
fn in_file(file: &Path, e: &futurist::Error) -> anyhow::Error {
    let msg = describe(e);
    if msg.starts_with("line ") {
        anyhow::anyhow!("{} {msg}", file.display())
    } else {
        anyhow::anyhow!("{}: {msg}", file.display())
    }
}

/// Reads a TOML file (a batch's job file) into a table, with its text.
pub fn read_toml(path: &Path) -> Result<(toml::Table, String)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        anyhow::anyhow!("{}: {}", path.display(), e.to_string().replace('\n', " "))
    })?;
    Ok((table, text))
}

/// Writes what `recipe` runs (every setting, defaults included) to `path`,
/// its paths relative to `path`'s folder.
pub fn save(recipe: &Recipe, path: &Path) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new(""));
    let text = recipe.complete()?.relative_to(dir).to_toml()?;
    futurist::mesh::export::write_atomic(path, format!("{HEADER}{text}").as_bytes())?;
    Ok(())
}

/// The flag that sets recipe key `key` (`min_wall` -> `--min-wall`; a
/// setting of another command, such as `units`, by that command's flag), or
/// the key itself for those only a recipe has (`offset`, `scale_by`).
pub fn flag(key: &str) -> String {
    flag_of(key).unwrap_or_else(|| key.into())
}

fn flag_of(key: &str) -> Option<String> {
    if key == "input" {
        return Some("INPUT".into());
    }
    let long = key.replace('_', "-");
    let has = |c: &clap::Command| {
        c.get_arguments()
            .any(|a| a.get_long() == Some(long.as_str()))
    };
    let cli = super::Cli::command();
    let known = cli.find_subcommand("sculpt").is_some_and(has) || cli.get_subcommands().any(has);
    known.then(|| format!("--{long}"))
}

/// Library text (a warning, a print-check problem, a unit hint) in the
/// command line's words: every setting it names as `` `key` `` named by its
/// flag (`` `min_wall` `` -> `--min-wall`), the same names as [`describe`]
/// gives errors.
pub fn words(text: &str) -> String {
    futurist::error::name_settings(text, &|k| flag_of(k).unwrap_or_else(|| format!("`{k}`")))
}

/// A library error in the command line's words: settings named by their
/// flags.
pub fn describe(e: &futurist::Error) -> String {
    match e {
        futurist::Error::Recipe(RecipeError::UnknownKey { key, line }) => format!(
            "line {line}: unknown key '{key}' (keys are sculpt's long flag names, e.g. count, spacing_rel)"
        ),
        e => e.describe(&flag),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every long flag of `sculpt` is a recipe key, and every key but the
    /// placement keys is a flag.
    #[test]
    fn the_flags_are_the_recipe_keys() {
        let mut flags: Vec<String> = sculpt_command()
            .get_arguments()
            .filter_map(|a| a.get_long())
            .filter(|l| !matches!(*l, "help" | "recipe"))
            .map(|l| l.replace('-', "_"))
            .filter(|k| futurist::sculpt::schema::negated(k).is_none())
            .collect();
        let mut keys: Vec<String> = Recipe::keys()
            .iter()
            .filter(|k| !matches!(**k, "offset" | "rotate_z" | "scale_by" | "place"))
            .map(|k| k.to_string())
            .collect();
        flags.sort();
        keys.sort();
        assert_eq!(flags, keys);
        assert_eq!(flag("min_wall"), "--min-wall");
        assert_eq!(flag("scale_by"), "scale_by");
        assert_eq!(flag("units"), "--units");
        assert_eq!(
            words("walls thinner than `min_wall` 0.8 mm; `units` m; `other`"),
            "walls thinner than --min-wall 0.8 mm; --units m; `other`"
        );
        let no_colour = futurist::Error::Invalid(futurist::mesh::formats::NO_COLOUR.into());
        assert!(describe(&no_colour).contains("or use --colour bands N"));
        let parser = futurist::Error::Recipe(RecipeError::BadValue {
            key: "technique".into(),
            line: 1,
            message: "unknown variant `spacial`, expected `spatial`".into(),
        });
        assert!(describe(&parser).contains("unknown variant `spacial`"));
    }
}
