//! From what a page sends to the library's [`Recipe`]: the page's settings
//! (a JSON object of recipe keys, values as the form holds them) read by
//! [`Recipe::from_table`] and checked by [`Recipe::settings`] (so
//! `Settings::validate` and `schema::check` give every message), the input
//! chosen among the studio's files, the command line's caps on `max_voxels`
//! and `max_copies` kept, and a preview's cheaper form.

use std::path::Path;

use futurist::sculpt::recipe::Recipe;
use futurist::sculpt::schema::{self, Group};

use super::security::Files;

/// The command line's caps: a page may ask for less, never more.
#[derive(Debug, Clone, Copy)]
pub struct Caps {
    /// `futurist studio --max-voxels` (else the library's default).
    pub max_voxels: Option<u64>,
    /// `futurist studio --max-copies` (else each technique's default).
    pub max_copies: Option<usize>,
}

/// A refusal of one setting (or of the whole request, `key` empty), in the
/// library's words.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FieldError {
    /// The recipe key.
    pub key: String,
    /// The library's message.
    pub message: String,
}

/// Why a page's request cannot be a recipe.
#[derive(Debug)]
pub enum Bad {
    /// The file is not one the studio offers (403).
    File(String),
    /// Settings the library refuses (422).
    Settings(Vec<FieldError>),
}

/// The recipe key a library error is about, if it names one.
fn key_of(e: &futurist::Error) -> String {
    use futurist::error::RecipeError;
    match e {
        futurist::Error::Setting { setting, .. } => (*setting).to_string(),
        futurist::Error::Recipe(
            RecipeError::BadValue { key, .. }
            | RecipeError::UnknownKey { key, .. }
            | RecipeError::Misplaced { key, .. },
        ) => key.clone(),
        futurist::Error::TooManyVoxels { .. } => "max_voxels".into(),
        futurist::Error::Limit {
            setting: Some(s), ..
        } => (*s).to_string(),
        _ => String::new(),
    }
}

fn field_error(e: &futurist::Error) -> FieldError {
    FieldError {
        key: key_of(e),
        message: e.to_string(),
    }
}

/// The page's settings as a TOML table: strings, booleans and numbers as
/// given, empty strings and `null` left out (the default applies). Keys of
/// files and placements are the studio's, not the page's.
fn table_of(settings: &serde_json::Map<String, serde_json::Value>) -> Result<toml::Table, Bad> {
    let mut t = toml::Table::new();
    for (key, value) in settings {
        let refuse = |message: &str| {
            Bad::Settings(vec![FieldError {
                key: key.clone(),
                message: message.into(),
            }])
        };
        if schema::find(key).is_some_and(|s| matches!(s.group, Group::Files | Group::Placement)) {
            return Err(refuse("set by the studio, not by the page"));
        }
        let v = match value {
            serde_json::Value::Null => continue,
            serde_json::Value::String(s) if s.trim().is_empty() => continue,
            serde_json::Value::String(s) => toml::Value::String(s.clone()),
            serde_json::Value::Bool(b) => toml::Value::Boolean(*b),
            serde_json::Value::Number(n) => match n.as_i64() {
                Some(i) => toml::Value::Integer(i),
                None => toml::Value::Float(n.as_f64().unwrap_or(f64::NAN)),
            },
            _ => return Err(refuse("must be a string, a number or true/false")),
        };
        t.insert(key.clone(), v);
    }
    Ok(t)
}

/// The page's settings as a recipe of `file`, checked, within the caps.
///
/// # Errors
/// [`Bad::File`] for a file the studio does not offer, [`Bad::Settings`]
/// with the library's message for each refused setting.
pub fn recipe_of(
    files: &Files,
    file: &str,
    settings: &serde_json::Map<String, serde_json::Value>,
    caps: Caps,
) -> Result<Recipe, Bad> {
    let input = files.resolve(file).map_err(|e| Bad::File(e.to_string()))?;
    let table = table_of(settings)?;
    let read = Recipe::from_table(&table, Path::new(""), "");
    let mut r = read.map_err(|e| Bad::Settings(vec![field_error(&e)]))?;
    r.input = Some(input);
    within_caps(&mut r, caps).map_err(|e| Bad::Settings(vec![e]))?;
    if let Err(e) = r.settings() {
        return Err(Bad::Settings(every_error(&table, &e)));
    }
    Ok(r)
}

/// The first error and, beside it, each other setting the library refuses
/// on its own (with the technique given), so every bad field shows its
/// message.
fn every_error(table: &toml::Table, first: &futurist::Error) -> Vec<FieldError> {
    let mut errors = vec![field_error(first)];
    for (key, value) in table {
        let mut one = toml::Table::new();
        if let Some(t) = table.get("technique") {
            one.insert("technique".into(), t.clone());
        }
        one.insert(key.clone(), value.clone());
        let refused = Recipe::from_table(&one, Path::new(""), "")
            .and_then(|r| r.settings().map(drop))
            .err();
        if let Some(e) = refused {
            let f = field_error(&e);
            if f.key == *key && !errors.iter().any(|x| x.key == f.key) {
                errors.push(f);
            }
        }
    }
    errors
}

/// Keeps `max_voxels` and `max_copies` at or below the command line's
/// values (the library's defaults when it gave none): a higher one is
/// refused, a missing one set to the cap the command line gave.
fn within_caps(r: &mut Recipe, caps: Caps) -> Result<(), FieldError> {
    let kind = r.technique.unwrap_or_default();
    let default = |key: &str| -> Option<u64> {
        schema::find(key)?
            .default_for(kind)
            .and_then(|d| d.parse().ok())
    };
    let voxels = caps.max_voxels.or_else(|| default("max_voxels"));
    let copies = caps
        .max_copies
        .map(|c| c as u64)
        .or_else(|| default("max_copies"));
    let over = |key: &str, v: u64, cap: u64| FieldError {
        key: key.into(),
        message: format!(
            "`{key}` {v} is above the studio's limit {cap} (futurist studio --{} raises it)",
            key.replace('_', "-")
        ),
    };
    match (r.max_voxels, voxels) {
        (Some(v), Some(cap)) if v > cap => return Err(over("max_voxels", v, cap)),
        (None, Some(_)) if caps.max_voxels.is_some() => r.max_voxels = caps.max_voxels,
        _ => {}
    }
    match (r.max_copies, copies) {
        (Some(v), Some(cap)) if v as u64 > cap => Err(over("max_copies", v as u64, cap)),
        (None, Some(_)) if caps.max_copies.is_some() => {
            r.max_copies = caps.max_copies;
            Ok(())
        }
        _ => Ok(()),
    }
}

/// The recipe a preview runs: at most `resolution` voxels along the longest
/// side, no triangle reduction (`tolerance` 0), one frame of a sequence; with what it left
/// out, in words. Walls are thickened as the export thickens them; the
/// wall probe is no finer than the preview's voxel ([`super::preview`]).
///
/// # Errors
/// What [`Recipe::settings`] refuses.
pub fn preview_recipe(r: &Recipe, resolution: u32) -> futurist::Result<(Recipe, Vec<String>)> {
    let s = r.settings()?;
    let own = (f64::from(s.size) / s.voxel()?).round() as u64;
    let mut p = r.clone();
    let mut skipped = Vec::new();
    if own > u64::from(resolution) {
        p.voxel = None;
        p.resolution = Some(resolution);
        skipped.push(format!(
            "detail: {resolution} voxels along the longest side, not {own}"
        ));
    }
    if s.print.min_wall > 0.0 {
        skipped.push(
            "the wall check's detail: walls probed on a grid no finer than the preview's voxel"
                .into(),
        );
    }
    let asked = p.tolerance.replace(0.0).is_some_and(|t| t > 0.0);
    if p.max_triangles.take().is_some() | asked {
        skipped.push("triangle reduction".into());
    }
    if p.sequence {
        p.sequence = false;
        p.fps = None;
        skipped.push("the sequence: one frame, at the end of the range".into());
    }
    p.settings()?;
    Ok((p, skipped))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files() -> Files {
        let here = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/CesiumMan/CesiumMan.glb");
        Files::new(Some(&here)).expect("CesiumMan is bundled")
    }

    fn settings(json: serde_json::Value) -> serde_json::Map<String, serde_json::Value> {
        json.as_object().cloned().unwrap_or_default()
    }

    #[test]
    fn the_library_refuses_and_the_caps_hold() {
        let caps = Caps {
            max_voxels: Some(1000),
            max_copies: None,
        };
        let bad = recipe_of(
            &files(),
            "",
            &settings(serde_json::json!({"count": "0", "size": "-1"})),
            caps,
        );
        let Err(Bad::Settings(errors)) = bad else {
            panic!("count 0 and size -1 are refused")
        };
        let keys: Vec<&str> = errors.iter().map(|e| e.key.as_str()).collect();
        assert!(
            keys.contains(&"count") && keys.contains(&"size"),
            "{errors:?}"
        );
        let over = recipe_of(
            &files(),
            "",
            &settings(serde_json::json!({"max_voxels": 5000})),
            caps,
        );
        assert!(matches!(over, Err(Bad::Settings(e)) if e[0].key == "max_voxels"));
        let ok = recipe_of(
            &files(),
            "",
            &settings(serde_json::json!({"count": 3})),
            caps,
        );
        let r = ok.expect("count 3 is fine");
        assert_eq!(r.max_voxels, Some(1000));
        let out = recipe_of(&files(), "../x.glb", &serde_json::Map::new(), caps);
        assert!(matches!(out, Err(Bad::File(_))));
        let copies = recipe_of(
            &files(),
            "",
            &settings(serde_json::json!({"max_copies": "20000"})),
            caps,
        );
        assert!(matches!(copies, Err(Bad::Settings(e)) if e[0].key == "max_copies"));
        let files_key = recipe_of(
            &files(),
            "",
            &settings(serde_json::json!({"output": "/etc/x.stl"})),
            caps,
        );
        assert!(matches!(files_key, Err(Bad::Settings(e)) if e[0].key == "output"));
        let (p, skipped) = preview_recipe(&r, 60).expect("a preview");
        assert_eq!(p.resolution, Some(60));
        assert!(!p.keep_thin && skipped.len() == 2, "{skipped:?}");
    }
}
