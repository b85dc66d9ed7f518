//! The settings schema: every setting of a sculpture defined once, in
//! [`SETTINGS`](crate::sculpt::recipe::SETTINGS) (generated with the [`Recipe`] type from one list in
//! `recipe.rs`), with its key, kind, group, limits, the setting it excludes
//! or goes with, and its help. Everything else is derived from it:
//!
//! - the [`Recipe`] fields and their TOML reading and writing ([`Field`]);
//! - the command line's `sculpt` flags (the CLI builds them from this table);
//! - the limits [`crate::sculpt::Settings::validate`] applies ([`check`]);
//! - which keys exclude or require others ([`Recipe::overlay`],
//!   [`Recipe::settings`]);
//! - the machine-readable schema ([`to_json`]; `futurist settings --json`),
//!   from which a front end builds its controls.
//!
//! Defaults are not written here: they are read from the library's own
//! `Default`s through [`Recipe::complete`] ([`Setting::default_for`]), so a
//! default changes in one place.
//!
//! ```
//! use futurist::sculpt::schema::{self, Kind};
//! use futurist::technique::Kind as Technique;
//!
//! let count = schema::find("count").unwrap();
//! assert_eq!(count.kind, Kind::Integer);
//! assert_eq!(count.default_for(Technique::Temporal).as_deref(), Some("8"));
//! // The limit the schema states is the one validation applies.
//! let err = futurist::sculpt::recipe::Recipe::from_toml("count = 0", std::path::Path::new(""))
//!     .and_then(|r| r.settings())
//!     .unwrap_err();
//! assert_eq!(err.to_string(), "count must be at least 1, got 0");
//! ```

use std::path::PathBuf;

use crate::error::{Error, Result, Rule};
use crate::sculpt::recipe::Recipe;
use crate::technique::Kind as Technique;

/// What a setting holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// On or off; given alone (`--bridge`, `bridge = true`).
    Flag,
    /// A whole number, zero or more.
    Integer,
    /// A number.
    Number,
    /// Three numbers.
    Numbers,
    /// Text.
    Text,
    /// A file.
    Path,
    /// Files (repeatable).
    Paths,
    /// One of [`Setting::choices`].
    Choice,
}

/// Where a setting belongs: a technique's own settings are used only with
/// it, the rest with any.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Group {
    /// What is read and written.
    Files,
    /// How an input other than glTF is read: frame rate, a skeleton's body.
    Input,
    /// The technique.
    Technique,
    /// Temporal snapshots.
    Temporal,
    /// Spatial snapshots.
    Spatial,
    /// Exploded snapshots.
    Exploded,
    /// Motion elasticity.
    Elastic,
    /// The continuous sweep.
    Sweep,
    /// A limit every technique has, with a default of its own.
    Limits,
    /// The clip, the time range and what counts as a part.
    Motion,
    /// Size, detail and the input's open parts.
    Detail,
    /// How the copies are combined: fillets, differentiation.
    Union,
    /// Bridges, base and the mesh's triangle budget.
    Finish,
    /// What a printer needs: walls, bed.
    Print,
    /// Time as colour.
    Colour,
    /// A composition's placement of one sculpture (in `[[place]]` only).
    Placement,
}

impl Group {
    /// The technique whose defaults this group's settings take.
    pub fn technique(self) -> Option<Technique> {
        match self {
            Group::Temporal => Some(Technique::Temporal),
            Group::Spatial => Some(Technique::Spatial),
            Group::Exploded => Some(Technique::Exploded),
            Group::Elastic => Some(Technique::Elastic),
            Group::Sweep => Some(Technique::Sweep),
            _ => None,
        }
    }
}

/// One setting.
#[derive(Debug, serde::Serialize)]
pub struct Setting {
    /// Its recipe key (the CLI's long flag is this with `-` for `_`).
    pub key: &'static str,
    /// What it holds.
    pub kind: Kind,
    /// Where it belongs.
    pub group: Group,
    /// Its help, one line per doc line.
    #[serde(skip)]
    pub help_lines: &'static [&'static str],
    /// The word the help shows for its value (`MM`, `N`, `SECONDS`).
    pub value_name: Option<&'static str>,
    /// The rule its value must keep (checked by [`check`]).
    #[serde(skip)]
    pub rule: Option<Rule>,
    /// A setting that says the same thing another way: giving both is
    /// refused, and giving one over a recipe drops the other.
    pub excludes: Option<&'static str>,
    /// The setting it goes with (`base_thickness` with `base`).
    pub requires: Option<&'static str>,
    /// Recipe text under which its default is read (`base = true` for
    /// `base_thickness`), for settings whose default applies only then.
    #[serde(skip)]
    pub default_when: &'static str,
    /// The default in words, where it is no value (`the clip's end`).
    pub default_text: Option<&'static str>,
    /// Kept out of the command line's help (benchmarking switches).
    pub hidden: bool,
    /// For a flag that is on by default, the name of the flag that turns it
    /// off (`pieces` for `bridge`: the command line's `--pieces`, a
    /// recipe's `bridge = false`).
    pub negation: Option<&'static str>,
    /// The help of [`Setting::negation`]'s flag.
    #[serde(skip)]
    pub negation_help: &'static str,
    /// The choices of a [`Kind::Choice`], from the type itself.
    #[serde(skip)]
    pub choices_of: fn() -> &'static [&'static str],
    /// Whether `text` reads as this setting's value (as a flag gives it).
    #[serde(skip)]
    pub parses: fn(&str) -> std::result::Result<(), String>,
}

impl Setting {
    /// A setting with nothing but its key, kind and group; the list in
    /// `recipe.rs` fills in the rest.
    pub(crate) const PLAIN: Setting = Setting {
        key: "",
        kind: Kind::Text,
        group: Group::Files,
        help_lines: &[],
        value_name: None,
        rule: None,
        excludes: None,
        requires: None,
        default_when: "",
        default_text: None,
        hidden: false,
        negation: None,
        negation_help: "",
        choices_of: no_choices,
        parses: |_| Ok(()),
    };

    /// Its help as one paragraph.
    pub fn help(&self) -> String {
        let lines: Vec<&str> = self.help_lines.iter().map(|l| l.trim()).collect();
        lines.join(" ")
    }

    /// The values a [`Kind::Choice`] takes.
    pub fn choices(&self) -> &'static [&'static str] {
        (self.choices_of)()
    }

    /// Its default with `technique`, as recipe text (`8`, `nodes`), read
    /// from the library's defaults; `None` where the default is no value
    /// (see [`Setting::default_text`]).
    pub fn default_for(&self, technique: Technique) -> Option<String> {
        Some(match self.default_value(technique)? {
            toml::Value::String(s) => s,
            v => v.to_string(),
        })
    }

    /// Its default with `technique` as a TOML value: what
    /// [`Recipe::complete`] writes for it when the recipe leaves it out
    /// (under [`Setting::default_when`]).
    pub fn default_value(&self, technique: Technique) -> Option<toml::Value> {
        let name = serde_plain(&technique)?;
        let text = format!("technique = \"{name}\"\n{}\n", self.default_when);
        let recipe = Recipe::from_toml(&text, std::path::Path::new(""))
            .ok()?
            .complete()
            .ok()?;
        toml::Table::try_from(&recipe).ok()?.remove(self.key)
    }

    /// Its defaults: one for all techniques, or one per technique where
    /// they differ (`max_copies`), in [`TECHNIQUES`] order.
    pub fn defaults(&self) -> Vec<(Technique, String)> {
        let techniques = match (self.group.technique(), self.group) {
            (Some(t), _) => vec![t],
            (None, Group::Limits) => TECHNIQUES.to_vec(),
            (None, _) => vec![Technique::Temporal],
        };
        techniques
            .into_iter()
            .filter_map(|t| Some((t, self.default_for(t)?)))
            .collect()
    }
}

/// Every technique, in the order the schema lists their defaults.
pub const TECHNIQUES: [Technique; 5] = [
    Technique::Temporal,
    Technique::Spatial,
    Technique::Exploded,
    Technique::Elastic,
    Technique::Sweep,
];

fn no_choices() -> &'static [&'static str] {
    &[]
}

/// A unit enum's serde name (`Technique::Spatial` -> `spatial`).
fn serde_plain<T: serde::Serialize>(v: &T) -> Option<String> {
    match serde_json::to_value(v).ok()? {
        serde_json::Value::String(s) => Some(s),
        _ => None,
    }
}

/// The setting of `key`.
pub fn find(key: &str) -> Option<&'static Setting> {
    crate::sculpt::recipe::SETTINGS
        .iter()
        .find(|s| s.key == key)
}

/// The setting whose [`Setting::negation`] is `name` (`pieces` -> `bridge`).
pub fn negated(name: &str) -> Option<&'static Setting> {
    crate::sculpt::recipe::SETTINGS
        .iter()
        .find(|s| s.negation == Some(name))
}

/// A number a rule can be checked on, shown as it was given.
pub trait Number: Copy + std::fmt::Display {
    /// The value as `f64` for the comparison.
    fn value(self) -> f64;
}

macro_rules! number {
    ($($t:ty),*) => { $(impl Number for $t { fn value(self) -> f64 { self as f64 } })* };
}
number!(f32, f64, usize, u32, u64);

/// Checks `value` against the rule [`SETTINGS`](crate::sculpt::recipe::SETTINGS) states for `key`.
///
/// # Errors
/// [`Error::Setting`] naming `key`, its rule and `value`.
///
/// # Panics
/// Never for a key of the list; a key the list does not have is a bug
/// caught by the schema's tests.
pub fn check(key: &'static str, value: impl Number) -> Result<()> {
    let Some(rule) = find(key).and_then(|s| s.rule.as_ref()) else {
        return Ok(());
    };
    if admits(rule, value.value()) {
        return Ok(());
    }
    Err(Error::setting(key, rule.clone(), value))
}

/// Whether `v` keeps `rule` (rules that are not about a number admit all).
fn admits(rule: &Rule, v: f64) -> bool {
    match *rule {
        Rule::Positive | Rule::PositiveSeconds => v.is_finite() && v > 0.0,
        Rule::NonNegative => v.is_finite() && v >= 0.0,
        Rule::AtLeast(n) => v >= n as f64,
        Rule::Between(lo, hi) => v.is_finite() && (lo..=hi).contains(&v),
        Rule::Fraction => v.is_finite() && (0.0..1.0).contains(&v),
        Rule::Time | Rule::Finite => v.is_finite(),
        _ => true,
    }
}

/// The rule as bounds a form can show: `(min, max, min_exclusive,
/// max_exclusive)`.
fn bounds(rule: &Rule) -> Option<(f64, Option<f64>, bool, bool)> {
    Some(match *rule {
        Rule::Positive | Rule::PositiveSeconds => (0.0, None, true, false),
        Rule::NonNegative => (0.0, None, false, false),
        Rule::AtLeast(n) => (n as f64, None, false, false),
        Rule::Between(lo, hi) => (lo, Some(hi), false, false),
        Rule::Fraction => (0.0, Some(1.0), false, true),
        _ => return None,
    })
}

/// The schema as JSON: one object per setting, in recipe order, with its
/// key, flag, kind, group, choices, defaults (per technique where they
/// differ), bounds, the settings it excludes or requires, and its help.
pub fn to_json() -> serde_json::Value {
    let settings: Vec<serde_json::Value> = crate::sculpt::recipe::SETTINGS
        .iter()
        .map(setting_json)
        .collect();
    serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "techniques": TECHNIQUES.iter().filter_map(serde_plain).collect::<Vec<_>>(),
        "settings": settings,
    })
}

fn setting_json(s: &Setting) -> serde_json::Value {
    let mut v = serde_json::to_value(s).unwrap_or_default();
    let defaults: serde_json::Map<String, serde_json::Value> = s
        .defaults()
        .into_iter()
        .filter_map(|(t, _)| {
            let value = serde_json::to_value(s.default_value(t)?).ok()?;
            Some((serde_plain(&t)?, value))
        })
        .collect();
    v["flag"] = format!("--{}", s.key.replace('_', "-")).into();
    v["help"] = s.help().into();
    v["choices"] = s.choices().into();
    v["defaults"] = defaults.into();
    if let Some((min, max, min_ex, max_ex)) = s.rule.as_ref().and_then(bounds) {
        v["minimum"] = min.into();
        v["maximum"] = max.into();
        v["minimum_exclusive"] = min_ex.into();
        v["maximum_exclusive"] = max_ex.into();
    }
    v
}

/// A recipe field: how its value is read from TOML and written back, and
/// what kind of setting it is. Numbers are read through their text, as a
/// command line gives them (`count = "12"`, `size = 100`), and written as
/// the shortest text that reads back to the same value.
pub trait Field: Sized {
    /// The kind of setting a field of this type is.
    const KIND: Kind;
    /// Reads the value.
    ///
    /// # Errors
    /// What it expected, in words.
    fn read(v: toml::Value) -> std::result::Result<Self, String>;
    /// Writes the value (only called when not [`Field::absent`]).
    fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error>;
    /// Not given: nothing to write.
    fn absent(&self) -> bool;
    /// The values of a choice.
    fn choices() -> &'static [&'static str] {
        &[]
    }
    /// Whether `text` reads as a value (as a command-line flag gives it).
    ///
    /// # Errors
    /// Why it does not.
    fn parses(text: &str) -> std::result::Result<(), String> {
        Self::read(toml::Value::String(text.into())).map(drop)
    }
}

/// A value a recipe field may hold once (`Option<T>`).
pub trait Scalar: Sized {
    /// The kind of setting.
    const KIND: Kind;
    /// Reads it.
    ///
    /// # Errors
    /// What it expected.
    fn read(v: toml::Value) -> std::result::Result<Self, String>;
    /// Writes it.
    fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error>;
    /// The values of a choice.
    fn choices() -> &'static [&'static str] {
        &[]
    }
}

/// A scalar's text, as given: a string or a number.
fn text(v: &toml::Value) -> std::result::Result<String, String> {
    match v {
        toml::Value::String(s) => Ok(s.clone()),
        toml::Value::Integer(i) => Ok(i.to_string()),
        toml::Value::Float(f) => Ok(f.to_string()),
        _ => Err("must be a string or a number".into()),
    }
}

fn parse<T: std::str::FromStr>(v: &toml::Value, what: &str) -> std::result::Result<T, String> {
    let s = text(v)?;
    s.trim().parse().map_err(|_| format!("{s:?} is not {what}"))
}

/// `f32` through its shortest text (0.1, not 0.10000000149011612).
fn short(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(f64::from(v))
}

macro_rules! whole {
    ($($t:ty),*) => {$(
        impl Scalar for $t {
            const KIND: Kind = Kind::Integer;
            fn read(v: toml::Value) -> std::result::Result<Self, String> {
                parse(&v, "a whole number, zero or more")
            }
            fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
                match i64::try_from(*self) {
                    Ok(i) => s.serialize_i64(i),
                    Err(_) => s.serialize_str(&self.to_string()),
                }
            }
        }
    )*};
}
whole!(usize, u32, u64);

impl Scalar for f32 {
    const KIND: Kind = Kind::Number;
    fn read(v: toml::Value) -> std::result::Result<Self, String> {
        parse(&v, "a number")
    }
    fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_f64(short(*self))
    }
}

impl Scalar for f64 {
    const KIND: Kind = Kind::Number;
    fn read(v: toml::Value) -> std::result::Result<Self, String> {
        parse(&v, "a number")
    }
    fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_f64(*self)
    }
}

impl Scalar for String {
    const KIND: Kind = Kind::Text;
    fn read(v: toml::Value) -> std::result::Result<Self, String> {
        text(&v)
    }
    fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self)
    }
}

impl Scalar for PathBuf {
    const KIND: Kind = Kind::Path;
    fn read(v: toml::Value) -> std::result::Result<Self, String> {
        text(&v).map(PathBuf::from)
    }
    fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        serde::Serialize::serialize(self, s)
    }
}

/// Choices: the enum's own serde names.
macro_rules! choice {
    ($($t:ty),*) => {$(
        impl Scalar for $t {
            const KIND: Kind = Kind::Choice;
            fn read(v: toml::Value) -> std::result::Result<Self, String> {
                v.try_into().map_err(|e: toml::de::Error| e.message().replace('\n', " "))
            }
            fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
                serde::Serialize::serialize(self, s)
            }
            fn choices() -> &'static [&'static str] {
                variants::<$t>()
            }
        }
    )*};
}
choice!(
    crate::technique::Kind,
    crate::technique::exploded::Timing,
    crate::technique::spatial::SpacingBy,
    crate::technique::sweep::TaperTo,
    crate::sculpt::PartsMode,
    crate::sculpt::OpenParts,
    crate::compose::Strategy,
    crate::compose::KeepWhole,
    crate::technique::pose::BridgeFrom,
    crate::colour::Mode,
    crate::scene::Body,
    crate::render::Style
);

impl<T: Scalar> Field for Option<T> {
    const KIND: Kind = T::KIND;
    fn read(v: toml::Value) -> std::result::Result<Self, String> {
        T::read(v).map(Some)
    }
    fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Some(v) => v.write(s),
            None => s.serialize_none(),
        }
    }
    fn absent(&self) -> bool {
        self.is_none()
    }
    fn choices() -> &'static [&'static str] {
        T::choices()
    }
}

impl Field for bool {
    const KIND: Kind = Kind::Flag;
    fn read(v: toml::Value) -> std::result::Result<Self, String> {
        match v {
            toml::Value::Boolean(b) => Ok(b),
            v => Err(format!(
                "invalid type: {}, expected a boolean",
                v.type_str()
            )),
        }
    }
    fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_bool(*self)
    }
    fn absent(&self) -> bool {
        !*self
    }
    fn parses(_: &str) -> std::result::Result<(), String> {
        Ok(())
    }
}

/// A flag that is on by default: `None` is "not given" (the default
/// applies), `Some(false)` turns it off.
impl Field for Option<bool> {
    const KIND: Kind = Kind::Flag;
    fn read(v: toml::Value) -> std::result::Result<Self, String> {
        match v {
            toml::Value::Boolean(b) => Ok(Some(b)),
            toml::Value::String(s) if s == "true" || s == "false" => Ok(Some(s == "true")),
            v => Err(format!(
                "invalid type: {}, expected a boolean",
                v.type_str()
            )),
        }
    }
    fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Some(b) => s.serialize_bool(*b),
            None => s.serialize_none(),
        }
    }
    fn absent(&self) -> bool {
        self.is_none()
    }
    fn parses(_: &str) -> std::result::Result<(), String> {
        Ok(())
    }
}

impl Field for Vec<PathBuf> {
    const KIND: Kind = Kind::Paths;
    fn read(v: toml::Value) -> std::result::Result<Self, String> {
        match v {
            toml::Value::Array(a) => a.into_iter().map(PathBuf::read).collect(),
            v => Ok(vec![PathBuf::read(v)?]),
        }
    }
    fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_seq(self)
    }
    fn absent(&self) -> bool {
        self.is_empty()
    }
}

impl Field for Option<[f32; 3]> {
    const KIND: Kind = Kind::Numbers;
    fn read(v: toml::Value) -> std::result::Result<Self, String> {
        let v: Vec<f32> = match v {
            toml::Value::Array(a) => a
                .into_iter()
                .map(f32::read)
                .collect::<std::result::Result<_, _>>()?,
            v => vec![f32::read(v)?],
        };
        <[f32; 3]>::try_from(v.as_slice())
            .map(Some)
            .map_err(|_| format!("needs 3 numbers, got {}", v.len()))
    }
    fn write<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Some(v) => s.collect_seq(v.iter().map(|c| short(*c))),
            None => s.serialize_none(),
        }
    }
    fn absent(&self) -> bool {
        self.is_none()
    }
}

/// `#[serde(with = "field")]` for every recipe field: [`Field`]'s reading
/// and writing.
pub(crate) mod field {
    use serde::Deserialize;
    use serde::de::Error as _;

    use super::Field;

    pub fn serialize<T: Field, S: serde::Serializer>(
        v: &T,
        s: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        v.write(s)
    }

    pub fn deserialize<'de, T: Field, D: serde::Deserializer<'de>>(
        d: D,
    ) -> std::result::Result<T, D::Error> {
        T::read(toml::Value::deserialize(d)?).map_err(D::Error::custom)
    }

    pub fn absent<T: Field>(v: &T) -> bool {
        v.absent()
    }
}

/// A unit enum's variant names as serde reads them: a deserializer that
/// records them and reads nothing.
fn variants<T: serde::de::DeserializeOwned>() -> &'static [&'static str] {
    let mut names = None;
    let _ = T::deserialize(introspect::Names(&mut names));
    names.unwrap_or(&[])
}

/// The names serde's derive lists for a struct's fields or an enum's
/// variants.
pub(crate) mod introspect {
    use serde::de::{self, Visitor};

    /// Records the names a derived `Deserialize` offers.
    pub struct Names<'a>(pub &'a mut Option<&'static [&'static str]>);

    impl<'de> de::Deserializer<'de> for Names<'_> {
        type Error = de::value::Error;

        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
            Err(de::Error::custom("only the names are read"))
        }

        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _name: &'static str,
            fields: &'static [&'static str],
            _visitor: V,
        ) -> Result<V::Value, Self::Error> {
            *self.0 = Some(fields);
            Err(de::Error::custom("only the names are read"))
        }

        fn deserialize_enum<V: Visitor<'de>>(
            self,
            _name: &'static str,
            variants: &'static [&'static str],
            _visitor: V,
        ) -> Result<V::Value, Self::Error> {
            *self.0 = Some(variants);
            Err(de::Error::custom("only the names are read"))
        }

        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
            bytes byte_buf option unit unit_struct newtype_struct seq tuple
            tuple_struct map identifier ignored_any
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sculpt::recipe::SETTINGS;

    fn settings_of(text: &str) -> Result<crate::sculpt::Settings> {
        Recipe::from_toml(text, std::path::Path::new(""))?.settings()
    }

    /// The settings of `text` with `key` set to `value` (given as text).
    fn settings_with(text: &str, key: &str, value: &str) -> Result<crate::sculpt::Settings> {
        let mut table: toml::Table = text.parse().unwrap();
        table.insert(key.into(), toml::Value::String(value.into()));
        let recipe = Recipe::from_table(&table, std::path::Path::new(""), "")?;
        recipe.read_options()?;
        recipe.settings()
    }

    fn context(s: &Setting, t: Technique) -> String {
        let name = serde_plain(&t).unwrap();
        format!("technique = \"{name}\"\n{}\n", s.default_when)
    }

    /// The schema lists every recipe key but `place`, in recipe order, and
    /// each key once.
    #[test]
    fn the_schema_is_the_recipe_keys() {
        let mut keys: Vec<&str> = SETTINGS.iter().map(|s| s.key).collect();
        keys.push("place");
        assert_eq!(keys, Recipe::keys());
        for s in SETTINGS {
            assert!(
                find(s.key).is_some_and(|f| std::ptr::eq(f, s)),
                "{} twice",
                s.key
            );
            assert_eq!(s.kind == Kind::Choice, !s.choices().is_empty(), "{}", s.key);
            for other in s.excludes.iter().chain(&s.requires) {
                assert!(find(other).is_some(), "{} names {other}", s.key);
            }
        }
        assert_eq!(find("technique").unwrap().choices().len(), TECHNIQUES.len());
    }

    /// A value just outside every limit the schema states is refused by
    /// the library's validation, naming the setting: the schema's limits
    /// are the ones applied.
    #[test]
    fn every_stated_limit_is_the_one_validation_applies() {
        let mut checked = Vec::new();
        for s in SETTINGS.iter().filter(|s| s.group != Group::Placement) {
            let Some(rule) = &s.rule else { continue };
            let bad = match *rule {
                Rule::Positive | Rule::PositiveSeconds => "0".to_string(),
                Rule::NonNegative => "-1".into(),
                Rule::AtLeast(n) => (n - 1).to_string(),
                Rule::Between(_, hi) => (hi + 1.0).to_string(),
                Rule::Fraction => "1".into(),
                Rule::Time | Rule::Finite => "inf".into(),
                ref r => panic!("{}: no bad value for {r:?}", s.key),
            };
            let techniques: Vec<Technique> = match s.group.technique() {
                Some(t) => vec![t],
                None if s.group == Group::Limits => s.defaults().iter().map(|d| d.0).collect(),
                None => vec![Technique::Temporal],
            };
            for t in techniques {
                let text = context(s, t);
                match settings_with(&text, s.key, &bad) {
                    Err(Error::Setting { setting, .. }) if setting == s.key => checked.push(s.key),
                    other => panic!("{text}{} = {bad}: {other:?}", s.key),
                }
            }
        }
        let ruled = SETTINGS
            .iter()
            .filter(|s| s.rule.is_some() && s.group != Group::Placement);
        assert!(ruled.clone().all(|s| checked.contains(&s.key)));
        assert!(ruled.count() >= 26);
    }

    /// Every default the schema shows, given explicitly, makes the same
    /// settings as leaving it out: the defaults shown are the library's.
    #[test]
    fn every_default_shown_is_the_librarys() {
        let mut checked = 0;
        for s in SETTINGS {
            for (t, d) in s.defaults() {
                let base = context(s, t);
                let given = settings_with(&base, s.key, &d).unwrap();
                assert_eq!(settings_of(&base).unwrap(), given, "{base}{} = {d}", s.key);
                checked += 1;
            }
        }
        assert!(checked >= 35, "{checked}");
    }

    fn default_of(settings: &[serde_json::Value], key: &str) -> serde_json::Value {
        let s = settings.iter().find(|s| s["key"] == key).unwrap();
        s["defaults"]["temporal"].clone()
    }

    #[test]
    fn the_json_schema_has_every_setting_with_its_bounds() {
        let json = to_json();
        let settings = json["settings"].as_array().unwrap();
        assert_eq!(settings.len(), SETTINGS.len());
        let count = settings.iter().find(|s| s["key"] == "count").unwrap();
        assert_eq!(count["flag"], "--count");
        assert_eq!(count["kind"], "integer");
        assert_eq!(count["group"], "temporal");
        assert_eq!(count["minimum"], 1.0);
        assert_eq!(count["defaults"]["temporal"], 8);
        let copies = settings.iter().find(|s| s["key"] == "max_copies").unwrap();
        assert_eq!(copies["defaults"]["exploded"], 2_000_000);
        assert_eq!(default_of(settings, "size"), serde_json::json!(100.0));
        assert_eq!(default_of(settings, "parts"), serde_json::json!("nodes"));
        let parts = settings.iter().find(|s| s["key"] == "parts").unwrap();
        assert_eq!(parts["choices"], serde_json::json!(["nodes", "joints"]));
        let jitter = settings
            .iter()
            .find(|s| s["key"] == "scale_jitter")
            .unwrap();
        assert_eq!(jitter["maximum_exclusive"], true);
    }
}
