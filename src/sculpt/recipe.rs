//! Recipes: every choice of a sculpture (and the files it reads and writes)
//! as one serde value, read from and written to TOML.
//!
//! A recipe's keys are the settings' names (`input = "walk.glb"`,
//! `technique = "spatial"`, `spacing_rel = 0.5`), which the command line
//! spells as its long flags (`--spacing-rel`). Every key is optional: an
//! absent key takes the library's default ([`Settings::default`] and each
//! technique's `Settings::default`). A recipe with `[[place]]` tables is a
//! composition: each table is a recipe of its own, over the keys around it,
//! with a [`Placement`] (`offset`, `rotate_z`, `scale_by`).
//!
//! Guarantees:
//! - [`Recipe::from_toml`] refuses a key that names no setting, and a value
//!   of the wrong kind, naming the key and its line; relative paths are
//!   taken from the recipe's folder.
//! - Values read as they would from the command line: a number may be given
//!   as a string (`count = "12"`), a whole number where a fraction is
//!   expected (`size = 100`).
//! - [`Recipe::settings`] is the only way from a recipe to [`Settings`] and
//!   checks them with [`Settings::validate`]; [`Recipe::from`] a
//!   [`Settings`] writes every setting out, defaults included, so
//!   `Settings -> Recipe -> TOML -> Recipe -> Settings` gives the same
//!   settings (for the settings a recipe has keys for; `half_width`,
//!   spatial `samples_per_second` and elastic `fit` stay at their defaults)
//!   and so the same sculpture, byte for byte.
//!
//! ```
//! use futurist::sculpt::recipe::Recipe;
//! use futurist::sculpt::Technique;
//! use futurist::technique::spatial::Spacing;
//!
//! let r = Recipe::from_toml(
//!     "input = \"walk.glb\"\ntechnique = \"spatial\"\nspacing_rel = 0.25\nsize = 120\n",
//!     std::path::Path::new("recipes"),
//! )?;
//! assert_eq!(r.input.as_deref(), Some(std::path::Path::new("recipes/walk.glb")));
//! let s = r.settings()?;
//! assert_eq!(s.size, 120.0);
//! let Technique::Spatial(spatial) = s.technique else { panic!("not spatial") };
//! assert_eq!(spatial.spacing, Spacing::Relative(0.25));
//! // Written out whole, it reads back to the same settings.
//! let again = Recipe::from_toml(&Recipe::from(&s).to_toml()?, std::path::Path::new(""))?;
//! assert_eq!(again.settings()?, s);
//! // An unknown key is refused with its line.
//! let err = Recipe::from_toml("count = 3\ncuont = 4\n", std::path::Path::new("")).unwrap_err();
//! assert!(err.to_string().contains("line 2: unknown key 'cuont'"), "{err}");
//! # Ok::<(), futurist::Error>(())
//! ```

use std::path::{Component, Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::schema::{Field, Group, Setting, field};
use super::settings::DEFAULT_FPS;
use super::{Detail, OpenParts, PartsMode, Sculpture, Settings, place::Placement};
use crate::colour::{self, Colouring, DEFAULT_BANDS};
use crate::compose::{Differentiate, KeepWhole, Strategy};
use crate::error::{Error, RecipeError, Result, Rule};
use crate::print::PrintSettings;
use crate::progress::Progress;
use crate::technique::pose::BridgeFrom;
use crate::technique::spatial::{self, Spacing};
use crate::technique::temporal::{self, Steps};
use crate::technique::{Kind, Technique, elastic, exploded, sweep};

/// Declares every setting once: the [`Recipe`] struct (a field per setting,
/// its docs the setting's help) and [`SETTINGS`], the schema the command
/// line, validation and front ends read (see [`super::schema`]).
macro_rules! settings {
    ($(
        $(#[doc = $doc:literal])*
        $key:ident: $ty:ty => $group:ident { $($meta:ident: $value:expr),* $(,)? }
    )*) => {
        /// Every choice of one sculpture, or of a composition of several, as a
        /// recipe file holds it. `None` (or `false`, or empty) is "not given": the
        /// default applies. Field names are the TOML keys; [`SETTINGS`] describes
        /// each.
        #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct Recipe {
            $(
                $(#[doc = $doc])*
                #[serde(with = "field", skip_serializing_if = "field::absent")]
                pub $key: $ty,
            )*
            /// Composition: the placed sculptures, each over the keys around it.
            #[serde(skip_serializing_if = "Vec::is_empty")]
            pub place: Vec<Recipe>,
        }

        /// Every setting a recipe holds (all of [`Recipe`]'s keys but `place`),
        /// in recipe order.
        pub static SETTINGS: &[Setting] = &[$(
            Setting {
                key: stringify!($key),
                kind: <$ty as Field>::KIND,
                group: Group::$group,
                help_lines: &[$($doc),*],
                choices_of: <$ty as Field>::choices,
                parses: <$ty as Field>::parses,
                $($meta: $value,)*
                ..Setting::PLAIN
            },
        )*];
    };
}

settings! {
    /// The animation: .glb/.gltf, .fbx, .bvh, or a mesh sequence (frames/walk_####.obj, .ply,
    /// .stl, or a folder of numbered files).
    input: Option<PathBuf> => Files { value_name: Some("FILE") }
    /// Output file(s): .stl, .3mf, .obj, .ply, .glb (meshes) or .vdb (level set). Repeatable.
    output: Vec<PathBuf> => Files { value_name: Some("FILE") }
    /// Write a JSON report (settings, stamps, mesh facts, timings).
    report: Option<PathBuf> => Files { value_name: Some("FILE.json") }
    /// Write a preview picture of the sculpture.
    preview: Option<PathBuf> => Files { value_name: Some("FILE.png") }
    /// With `preview`: N pictures around the sculpture (FILE_01.png, ...).
    turntable: Option<u32> => Files { value_name: Some("N"), requires: Some("preview") }
    /// With `preview`: opaque, see-through (every copy translucent, in time order, so the
    /// overlaps show) or edges (the creases between copies drawn).
    preview_style: Option<crate::render::Style> => Files {
        value_name: Some("STYLE"),
        requires: Some("preview"),
        default_text: Some("opaque"),
    }
    /// Write the choices used, as a recipe.
    save_recipe: Option<PathBuf> => Files { value_name: Some("FILE.toml") }
    /// Print the report as JSON on stdout (instead of the summary lines).
    json: bool => Files {}
    /// A mesh sequence's frames per second (the cache's rate, not elastic's `fps`).
    frame_rate: Option<f32> => Input {
        value_name: Some("FPS"),
        rule: Some(Rule::Positive),
        default_when: "input = \"frames/walk_####.obj\"",
    }
    /// The body a BVH skeleton is given: capsules (printable) or sticks (Marey's thin limbs).
    body: Option<crate::scene::Body> => Input { default_when: "input = \"take.bvh\"" }
    /// A BVH skeleton's limb radius (`body` capsules), as a fraction of each bone's length,
    /// kept within 1.5%..8% of the skeleton's size.
    limb: Option<f32> => Input {
        value_name: Some("F"),
        rule: Some(Rule::Positive),
        default_when: "input = \"take.bvh\"",
    }
    /// Technique.
    technique: Option<Kind> => Technique {}
    /// Temporal: number of copies (first and last at the ends of the range).
    count: Option<usize> => Temporal { value_name: Some("N"), rule: Some(Rule::AtLeast(1)) }
    /// Temporal: a copy every SECONDS instead of `count`.
    every: Option<f32> => Temporal {
        value_name: Some("SECONDS"),
        rule: Some(Rule::PositiveSeconds),
        excludes: Some("count"),
    }
    /// Spatial: a copy every MM of each part's path (print millimetres).
    spacing: Option<f32> => Spatial { value_name: Some("MM"), rule: Some(Rule::Positive) }
    /// Spatial: a copy every F x the part's bounding-box diagonal.
    spacing_rel: Option<f32> => Spatial {
        value_name: Some("F"),
        rule: Some(Rule::Positive),
        excludes: Some("spacing"),
    }
    /// Spatial: what travels the spacing: the fastest point of each part's surface (straight
    /// from where it was at the last copy), or its centre along its path (the thesis's rule).
    spacing_by: Option<spatial::SpacingBy> => Spatial { value_name: Some("BY") }
    /// Refuse more copies than this (blocks for exploded, samples for a sweep).
    max_copies: Option<usize> => Limits { value_name: Some("N"), rule: Some(Rule::AtLeast(1)) }
    /// Exploded: adjacent triangles per piece.
    piece_size: Option<usize> => Exploded { value_name: Some("N"), rule: Some(Rule::AtLeast(1)) }
    /// Exploded: block thickness in millimetres (inward along the normal).
    thickness: Option<f32> => Exploded { value_name: Some("MM"), rule: Some(Rule::Positive) }
    /// Exploded: copies of every piece.
    copies: Option<usize> => Exploded { value_name: Some("N"), rule: Some(Rule::AtLeast(1)) }
    /// Exploded: how each piece's copies are spread in time.
    timing: Option<exploded::Timing> => Exploded {}
    /// Exploded: scale each copy by a random factor in 1 ± F.
    scale_jitter: Option<f32> => Exploded { value_name: Some("F"), rule: Some(Rule::Fraction) }
    /// Exploded: random seed (timing and jitter).
    seed: Option<u64> => Exploded {}
    /// Elastic: the time of the sculpture in seconds.
    at: Option<f32> => Elastic {
        value_name: Some("SECONDS"),
        rule: Some(Rule::Time),
        default_text: Some("the end of the range"),
    }
    /// Elastic: one sculpture per frame over the range, numbered (out_0001.stl, ...).
    sequence: bool => Elastic { excludes: Some("at") }
    /// Elastic: frames per second of a `sequence`.
    fps: Option<f32> => Elastic { rule: Some(Rule::Positive), default_when: "sequence = true" }
    /// Elastic: seconds of lag where the surface faces straight back from the motion.
    stretch: Option<f32> => Elastic { value_name: Some("SECONDS"), rule: Some(Rule::NonNegative) }
    /// Elastic: power on the stretch curve max(0, -cos θ).
    falloff: Option<f32> => Elastic { value_name: Some("P"), rule: Some(Rule::Positive) }
    /// Sweep: how far (voxels) the motion between two samples may stray from a straight line.
    sweep_tolerance: Option<f32> => Sweep { value_name: Some("VOXELS"), rule: Some(Rule::Positive) }
    /// Sweep: the trace thins with age, the oldest solid offset inward by MM (never below
    /// `min_wall`).
    taper: Option<f32> => Sweep { value_name: Some("MM"), rule: Some(Rule::NonNegative) }
    /// Sweep: which end of the trace `taper` thins.
    taper_to: Option<sweep::TaperTo> => Sweep { value_name: Some("END") }
    /// What counts as a part.
    parts: Option<PartsMode> => Motion {}
    /// Clip by name or index.
    clip: Option<String> => Motion { default_text: Some("the first clip") }
    /// Start time in seconds.
    from: Option<f32> => Motion { default_text: Some("the clip's start") }
    /// End time in seconds.
    to: Option<f32> => Motion { default_text: Some("the clip's end") }
    /// Longest side of the result in millimetres.
    size: Option<f32> => Detail { value_name: Some("MM"), rule: Some(Rule::Positive) }
    /// Voxel edge in millimetres.
    voxel: Option<f64> => Detail { value_name: Some("MM"), rule: Some(Rule::Positive) }
    /// Voxels along the longest side, instead of `voxel`.
    resolution: Option<u32> => Detail {
        value_name: Some("N"),
        rule: Some(Rule::AtLeast(1)),
        excludes: Some("voxel"),
    }
    /// Refuse jobs that need more narrow-band voxels than this.
    max_voxels: Option<u64> => Detail { value_name: Some("N") }
    /// What to do with parts that are not closed.
    open: Option<OpenParts> => Detail {}
    /// Wall thickness (mm) of shells made from open parts.
    shell: Option<f32> => Detail { value_name: Some("MM"), rule: Some(Rule::Positive) }
    /// Rasterisation strategy (for benchmarking; the same solid within a fraction of a voxel).
    strategy: Option<Strategy> => Detail { hidden: true }
    /// Fuse copies with a smooth (filleted) union of this radius in mm.
    blend: Option<f32> => Union { value_name: Some("MM"), rule: Some(Rule::NonNegative) }
    /// Join separate bodies into one piece (the default): tubes along the motion, then straight
    /// tubes, and a base where tubes cannot reach.
    bridge: Option<bool> => Finish {
        negation: Some("pieces"),
        negation_help: "Keep separate bodies apart (`bridge` off): the summary says how many.",
    }
    /// What bridging tubes follow: each part's centre, or points on its surface.
    bridge_from: Option<BridgeFrom> => Finish { value_name: Some("FROM") }
    /// Radius of bridging tubes and base struts in mm.
    bridge_radius: Option<f32> => Finish {
        value_name: Some("MM"),
        rule: Some(Rule::Positive),
    }
    /// Add a plinth under the sculpture, joined to its lowest points.
    base: bool => Finish {}
    /// Plinth thickness in mm.
    base_thickness: Option<f32> => Finish {
        value_name: Some("MM"),
        rule: Some(Rule::Positive),
        requires: Some("base"),
        default_when: "base = true",
    }
    /// Thinnest printable wall in mm: thinner walls are thickened (see `keep_thin`).
    min_wall: Option<f32> => Print { value_name: Some("MM"), rule: Some(Rule::NonNegative) }
    /// Keep walls thinner than `min_wall` as they are (and warn).
    keep_thin: bool => Print {}
    /// Warn if the result does not fit this build volume, XxYxZ mm.
    bed: Option<String> => Print { value_name: Some("XxYxZ"), default_text: Some("none") }
    /// Reduce the mesh to at most N triangles (within `tolerance`, one voxel when it is not given;
    /// re-checked, never writes a failing mesh, refused when no reduction within the tolerance meets it).
    max_triangles: Option<usize> => Finish { value_name: Some("N"), default_text: Some("no limit") }
    /// Reduce the mesh so that every point is within MM of the full-resolution surface and the full
    /// surface within MM of it (measured before writing). By default a full mesh of over 4 million
    /// triangles is reduced within 0.2 voxel (0.01 mm at 0.05 mm voxels); 0 writes the full mesh.
    tolerance: Option<f32> => Finish {
        value_name: Some("MM"),
        rule: Some(Rule::NonNegative),
        default_text: Some("0.2 voxel above 4 M triangles"),
    }
    /// Surface differentiation: each copy minus the one before it.
    differentiate: bool => Union {}
    /// Which copy stays whole when differentiating.
    keep_whole: Option<KeepWhole> => Union {
        requires: Some("differentiate"),
        default_when: "differentiate = true",
    }
    /// Differentiate with the neighbour dilated by MM, leaving real gaps.
    gap: Option<f32> => Union {
        value_name: Some("MM"),
        rule: Some(Rule::NonNegative),
        requires: Some("differentiate"),
        default_when: "differentiate = true",
    }
    /// Time as colour: time colours every vertex by when the motion put it there (3MF, GLB,
    /// PLY, OBJ); bands cuts the solid by time into `bands` solids, one part each (3MF) or
    /// one STL each.
    colour: Option<colour::Mode> => Colour { value_name: Some("MODE") }
    /// With `colour` bands: how many bands.
    bands: Option<usize> => Colour {
        value_name: Some("N"),
        rule: Some(Rule::Between(2.0, colour::MAX_BANDS as f64)),
        default_when: "colour = \"bands\"",
    }
    /// The gradient for `colour`: viridis, magma, cividis, plasma, or a ramp "#RRGGBB,#RRGGBB".
    palette: Option<String> => Colour { value_name: Some("NAME") }
    /// Composition: moved by this (mm).
    offset: Option<[f32; 3]> => Placement { value_name: Some("X,Y,Z") }
    /// Composition: turned about +Z by this (degrees).
    rotate_z: Option<f32> => Placement { value_name: Some("DEGREES") }
    /// Composition: scaled by this.
    scale_by: Option<f32> => Placement { value_name: Some("F"), rule: Some(Rule::Positive) }
}

/// Keys that only mean something in a `[[place]]` table.
const PLACEMENT_KEYS: [&str; 3] = ["offset", "rotate_z", "scale_by"];

impl Recipe {
    /// Every key a recipe may hold, in the order [`Recipe::to_toml`]
    /// writes them (read from the type itself, so never out of date).
    pub fn keys() -> &'static [&'static str] {
        let mut fields = None;
        let _ = Recipe::deserialize(super::schema::introspect::Names(&mut fields));
        fields.unwrap_or(&[])
    }

    /// Reads a recipe from TOML `text`; relative paths are taken from `dir`
    /// (the recipe file's folder).
    ///
    /// # Errors
    /// [`RecipeError`]: text that is not TOML, a key that names no setting,
    /// a value of the wrong kind, a placement key outside `[[place]]`; each
    /// with its line.
    pub fn from_toml(text: &str, dir: &Path) -> Result<Recipe> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let line = e
                .span()
                .map_or(0, |s| text[..s.start].lines().count().max(1));
            RecipeError::Syntax {
                line,
                message: e.message().replace('\n', " "),
            }
        })?;
        Self::from_table(&table, dir, text)
    }

    /// Reads a recipe from a TOML table (a batch's job, say); relative paths
    /// are taken from `dir`. `text` is the file the table came from, for the
    /// lines errors name (`""` for none).
    ///
    /// # Errors
    /// As [`Recipe::from_toml`].
    pub fn from_table(table: &toml::Table, dir: &Path, text: &str) -> Result<Recipe> {
        let mut r = Self::read_table(table, text, true)?;
        if r.place.is_empty()
            && let Some(key) = PLACEMENT_KEYS.iter().find(|k| table.contains_key(**k))
        {
            return Err(RecipeError::Misplaced {
                key: (*key).into(),
                line: line_of(text, key),
            }
            .into());
        }
        r.resolve(dir);
        Ok(r)
    }

    fn read_table(table: &toml::Table, text: &str, top: bool) -> Result<Recipe> {
        let line = |key: &str| line_of(text, key);
        let keys = Self::keys();
        let mut plain = toml::Table::new();
        for (key, value) in table {
            if key == "adaptivity" {
                return Err(RecipeError::BadValue {
                    key: key.clone(),
                    line: line(key),
                    message: "OpenVDB's adaptive mesher is gone: the reduced mesh is asked for by \
                              `tolerance` (mm) and `max_triangles`"
                        .into(),
                }
                .into());
            }
            if !keys.contains(&key.as_str()) {
                return Err(RecipeError::UnknownKey {
                    key: key.clone(),
                    line: line(key),
                }
                .into());
            }
            if key == "place" {
                continue;
            }
            let one: toml::Table = [(key.clone(), value.clone())].into_iter().collect();
            toml::Value::Table(one)
                .try_into::<Recipe>()
                .map_err(|e| RecipeError::BadValue {
                    key: key.clone(),
                    line: line(key),
                    message: e.message().replace('\n', " "),
                })?;
            plain.insert(key.clone(), value.clone());
        }
        let mut r: Recipe =
            toml::Value::Table(plain)
                .try_into()
                .map_err(|e: toml::de::Error| RecipeError::BadValue {
                    key: String::new(),
                    line: 0,
                    message: e.message().replace('\n', " "),
                })?;
        if let Some(places) = table.get("place") {
            let misplaced = || RecipeError::Misplaced {
                key: "place".into(),
                line: line("place"),
            };
            let bad = |message: &str| RecipeError::BadValue {
                key: "place".into(),
                line: line("place"),
                message: message.into(),
            };
            if !top {
                return Err(misplaced().into());
            }
            let toml::Value::Array(places) = places else {
                return Err(bad("must be [[place]] tables").into());
            };
            for p in places {
                let t = p
                    .as_table()
                    .ok_or_else(|| bad("every [[place]] must be a table"))?;
                r.place.push(Self::read_table(t, text, false)?);
            }
        }
        Ok(r)
    }

    /// The recipe as TOML: the keys that are given, in [`Recipe::keys`]
    /// order; numbers as the shortest text that reads back to the same
    /// value.
    ///
    /// # Errors
    /// A path that is not UTF-8.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::Invalid(format!("recipe: {e}")))
    }

    fn table(&self) -> Result<toml::Table> {
        toml::Table::try_from(self).map_err(|e| Error::Invalid(format!("recipe: {e}")))
    }

    /// This recipe with `over`'s keys put over it (what a command line does
    /// to a recipe file): every key `over` gives replaces this one's, and
    /// one of two keys that say the same thing ([`Setting::excludes`]:
    /// `count` and `every`, say) drops the other.
    ///
    /// # Errors
    /// A path that is not UTF-8.
    pub fn overlay(&self, over: &Recipe) -> Result<Recipe> {
        let mut t = self.table()?;
        for (key, value) in over.table()? {
            if let Some(other) = alternative(&key) {
                t.remove(other);
            }
            t.insert(key, value);
        }
        Self::read_table(&t, "", true)
    }

    /// Takes relative paths from `dir`.
    fn resolve(&mut self, dir: &Path) {
        if dir.as_os_str().is_empty() {
            return;
        }
        self.each_path(&mut |p| {
            if p.is_relative() {
                *p = dir.join(&*p);
            }
        });
    }

    fn each_path(&mut self, f: &mut dyn FnMut(&mut PathBuf)) {
        let singles = [
            &mut self.input,
            &mut self.report,
            &mut self.preview,
            &mut self.save_recipe,
        ];
        singles.into_iter().flatten().for_each(&mut *f);
        self.output.iter_mut().for_each(&mut *f);
        for p in &mut self.place {
            p.each_path(f);
        }
    }

    /// This recipe with its paths (relative to the working directory)
    /// made relative to `dir`, where it is to be saved.
    pub fn relative_to(&self, dir: &Path) -> Recipe {
        let mut r = self.clone();
        r.each_path(&mut |p| *p = relative(p, dir));
        r
    }

    /// The settings this recipe chooses, defaults for what it leaves out,
    /// checked ([`Settings::validate`]).
    ///
    /// # Errors
    /// Two keys that exclude each other (`count` and `every`, …), a key
    /// given without the one it goes with (`base_thickness` without
    /// `base`), an unreadable `bed`, or what [`Settings::validate`] refuses.
    pub fn settings(&self) -> Result<Settings> {
        self.check_pairs()?;
        if let Some(fps) = self.fps {
            super::schema::check("fps", fps)?;
        }
        let d = Settings::default();
        let s = Settings {
            clip: self.clip.clone(),
            from: self.from,
            to: self.to,
            technique: self.technique(),
            size: self.size.unwrap_or(d.size),
            detail: match (self.voxel, self.resolution) {
                (_, Some(n)) => Detail::Resolution(n),
                (Some(v), None) => Detail::Voxel(v),
                (None, None) => d.detail,
            },
            max_voxels: self.max_voxels.unwrap_or(d.max_voxels),
            open: self.open.unwrap_or(d.open),
            shell: self.shell.unwrap_or(d.shell),
            strategy: self.strategy.unwrap_or(d.strategy),
            parts: self.parts.unwrap_or(d.parts),
            differentiate: self.differentiate.then(|| Differentiate {
                keep_whole: self.keep_whole.unwrap_or_default(),
                gap: self.gap.unwrap_or(Differentiate::default().gap),
            }),
            blend: self.blend.unwrap_or(d.blend),
            bridge: self.bridge.unwrap_or(d.bridge.is_some()).then(|| {
                self.bridge_radius
                    .or(d.bridge)
                    .unwrap_or(crate::finish::DEFAULT_STRUT_RADIUS)
            }),
            bridge_from: self.bridge_from.unwrap_or(d.bridge_from),
            base: self.base.then(|| {
                self.base_thickness
                    .unwrap_or(crate::finish::base::DEFAULT_THICKNESS)
            }),
            print: PrintSettings {
                min_wall: self.min_wall.unwrap_or(d.print.min_wall),
                bed: self
                    .bed
                    .as_deref()
                    .map(crate::print::parse_bed)
                    .transpose()?,
                probe_voxel: None,
            },
            thicken: !self.keep_thin,
            max_triangles: self.max_triangles,
            tolerance: self.tolerance,
            colour: Colouring::of(
                self.colour.unwrap_or_default(),
                self.bands.unwrap_or(DEFAULT_BANDS),
            ),
            palette: self.palette.clone().unwrap_or(d.palette),
            half_width: d.half_width,
        };
        s.validate()?;
        Ok(s)
    }

    /// Refuses two keys that exclude each other, and a key without the one
    /// it goes with.
    fn check_pairs(&self) -> Result<()> {
        let given = self.table()?;
        for s in SETTINGS.iter().filter(|s| given.contains_key(s.key)) {
            if let Some(other) = s.excludes.filter(|o| given.contains_key(*o)) {
                return Err(Error::setting(s.key, Rule::Excludes(other), ""));
            }
            if let Some(other) = s.requires.filter(|o| !given.contains_key(*o)) {
                return Err(Error::setting(s.key, Rule::Requires(other), ""));
            }
        }
        Ok(())
    }

    /// The technique and its settings, defaults for what is not given.
    fn technique(&self) -> Technique {
        match self.technique.unwrap_or_default() {
            Kind::Temporal => {
                let t = temporal::Settings::default();
                Technique::Temporal(temporal::Settings {
                    steps: match (self.count, self.every) {
                        (_, Some(s)) => Steps::Every(s),
                        (Some(n), None) => Steps::Count(n),
                        (None, None) => t.steps,
                    },
                    max_copies: self.max_copies.unwrap_or(t.max_copies),
                })
            }
            Kind::Spatial => {
                let t = spatial::Settings::default();
                Technique::Spatial(spatial::Settings {
                    spacing: match (self.spacing, self.spacing_rel) {
                        (Some(mm), _) => Spacing::Mm(mm),
                        (None, Some(f)) => Spacing::Relative(f),
                        (None, None) => t.spacing,
                    },
                    spacing_by: self.spacing_by.unwrap_or(t.spacing_by),
                    max_copies: self.max_copies.unwrap_or(t.max_copies),
                    ..t
                })
            }
            Kind::Elastic => {
                let t = elastic::Settings::DEFAULT;
                Technique::Elastic(elastic::Settings {
                    at: self.at,
                    stretch: self.stretch.unwrap_or(t.stretch),
                    falloff: self.falloff.unwrap_or(t.falloff),
                    fit: None,
                })
            }
            Kind::Sweep => {
                let t = sweep::Settings::DEFAULT;
                Technique::Sweep(sweep::Settings {
                    tolerance: self.sweep_tolerance.unwrap_or(t.tolerance),
                    max_samples: self.max_copies.unwrap_or(t.max_samples),
                    taper: self.taper.unwrap_or(t.taper),
                    taper_to: self.taper_to.unwrap_or(t.taper_to),
                })
            }
            Kind::Exploded => {
                let t = exploded::Settings::DEFAULT;
                Technique::Exploded(exploded::Settings {
                    piece_size: self.piece_size.unwrap_or(t.piece_size),
                    thickness: self.thickness.unwrap_or(t.thickness),
                    copies: self.copies.unwrap_or(t.copies),
                    timing: self.timing.unwrap_or(t.timing),
                    scale_jitter: self.scale_jitter.unwrap_or(t.scale_jitter),
                    seed: self.seed.unwrap_or(t.seed),
                    max_copies: self.max_copies.unwrap_or(t.max_copies),
                })
            }
        }
    }

    /// Frames per second of a `sequence`.
    pub fn fps(&self) -> f32 {
        self.fps.unwrap_or(DEFAULT_FPS)
    }

    /// This recipe as it ran: every setting written out, defaults included
    /// ([`Recipe::from`] its [`Recipe::settings`]), with its files, its
    /// `json` and its sequence (`save_recipe` left out).
    ///
    /// # Errors
    /// As [`Recipe::settings`].
    pub fn complete(&self) -> Result<Recipe> {
        Ok(Recipe {
            input: self.input.clone(),
            output: self.output.clone(),
            report: self.report.clone(),
            preview: self.preview.clone(),
            turntable: self.turntable,
            preview_style: self.preview_style,
            json: self.json,
            sequence: self.sequence,
            fps: self.sequence.then(|| self.fps()),
            ..self.reading(Recipe::from(&self.settings()?))?
        })
    }

    /// The settings of every sculpture the recipe makes of `scene`: one,
    /// or with `sequence` one per frame ([`super::elastic_sequence`]).
    ///
    /// # Errors
    /// As [`Recipe::settings`] and [`super::elastic_sequence`].
    pub fn frames(&self, scene: &crate::scene::Scene) -> Result<Vec<Settings>> {
        let s = self.settings()?;
        if self.sequence {
            return super::elastic_sequence(scene, &s, self.fps());
        }
        Ok(vec![s])
    }

    /// The recipe's `input`, or [`RecipeError::Missing`].
    ///
    /// # Errors
    /// No `input`.
    pub fn input(&self) -> Result<&Path> {
        self.input
            .as_deref()
            .ok_or_else(|| RecipeError::Missing { key: "input" }.into())
    }

    /// Sculpts the recipe's input with its settings, reporting into
    /// `progress` (see [`super::sculpt`]); write it with
    /// [`Sculpture::write`] to each of `output`.
    ///
    /// # Errors
    /// No input, a `sequence` (many sculptures: see [`Recipe::frames`]),
    /// or what reading the input and [`super::sculpt`] refuse.
    pub fn sculpt(&self, progress: &Progress) -> Result<Sculpture> {
        if self.sequence {
            return Err(Error::setting("sequence", Rule::Excludes("sculpt"), ""));
        }
        let settings = self.settings()?;
        let scene = self.open_input()?;
        super::sculpt(&scene, &settings, progress)
    }

    /// How the input is read: the readers' settings and the limits.
    ///
    /// # Errors
    /// A limit variable that is not a number.
    pub fn read_options(&self) -> Result<crate::scene::ReadOptions> {
        let d = crate::scene::ReadOptions::from_env()?;
        let o = crate::scene::ReadOptions {
            frame_rate: self.frame_rate.unwrap_or(d.frame_rate),
            body: self.body.unwrap_or(d.body),
            limb: self.limb.unwrap_or(d.limb),
            ..d
        };
        super::schema::check("frame_rate", o.frame_rate)?;
        super::schema::check("limb", o.limb)?;
        Ok(o)
    }

    /// `r` with the reader settings the input's kind takes, given or default.
    fn reading(&self, r: Recipe) -> Result<Recipe> {
        use crate::scene::InputKind;
        let o = self.read_options()?;
        let kind = self.input.as_deref().map(InputKind::of_name);
        let bvh = kind == Some(InputKind::Bvh);
        Ok(Recipe {
            frame_rate: (kind == Some(InputKind::Sequence)).then_some(o.frame_rate),
            body: bvh.then_some(o.body),
            limb: bvh.then_some(o.limb),
            ..r
        })
    }

    /// Reads the recipe's input with [`Recipe::read_options`].
    ///
    /// # Errors
    /// No input, or what its reader refuses.
    pub fn open_input(&self) -> Result<crate::scene::Scene> {
        crate::scene::open(self.input()?, &self.read_options()?)
    }

    /// The composition's placements: each `[[place]]` recipe over the keys
    /// around it, with its [`Placement`].
    ///
    /// # Errors
    /// A path that is not UTF-8.
    pub fn placements(&self) -> Result<Vec<(Recipe, Placement)>> {
        let base = Recipe {
            place: Vec::new(),
            ..self.clone()
        };
        self.place
            .iter()
            .map(|p| {
                let r = base.overlay(p)?;
                let d = Placement::default();
                let placement = Placement {
                    offset: r.offset.unwrap_or(d.offset),
                    rotate_z_deg: r.rotate_z.unwrap_or(d.rotate_z_deg),
                    scale: r.scale_by.unwrap_or(d.scale),
                };
                Ok((r, placement))
            })
            .collect()
    }
}

impl From<&Settings> for Recipe {
    /// Every setting of `s` as a key (defaults included); no files.
    fn from(s: &Settings) -> Recipe {
        let (colour, bands) = s.colour.mode();
        let mut r = Recipe {
            technique: Some(s.technique.kind()),
            clip: s.clip.clone(),
            from: s.from,
            to: s.to,
            size: Some(s.size),
            max_voxels: Some(s.max_voxels),
            open: Some(s.open),
            shell: Some(s.shell),
            strategy: Some(s.strategy),
            parts: Some(s.parts),
            differentiate: s.differentiate.is_some(),
            keep_whole: s.differentiate.map(|d| d.keep_whole),
            gap: s.differentiate.map(|d| d.gap),
            blend: Some(s.blend),
            bridge: Some(s.bridge.is_some()),
            bridge_radius: s.bridge,
            bridge_from: Some(s.bridge_from),
            base: s.base.is_some(),
            base_thickness: s.base,
            min_wall: Some(s.print.min_wall),
            keep_thin: !s.thicken,
            bed: s.print.bed.map(|[x, y, z]| format!("{x}x{y}x{z}")),
            max_triangles: s.max_triangles,
            tolerance: s.tolerance,
            colour: Some(colour),
            bands,
            palette: Some(s.palette.clone()),
            ..Recipe::default()
        };
        match s.detail {
            Detail::Voxel(v) => r.voxel = Some(v),
            Detail::Resolution(n) => r.resolution = Some(n),
        }
        match s.technique {
            Technique::Temporal(t) => {
                match t.steps {
                    Steps::Count(n) => r.count = Some(n),
                    Steps::Every(e) => r.every = Some(e),
                }
                r.max_copies = Some(t.max_copies);
            }
            Technique::Spatial(t) => {
                match t.spacing {
                    Spacing::Mm(mm) => r.spacing = Some(mm),
                    Spacing::Relative(f) => r.spacing_rel = Some(f),
                }
                r.spacing_by = Some(t.spacing_by);
                r.max_copies = Some(t.max_copies);
            }
            Technique::Elastic(t) => {
                r.at = t.at;
                r.stretch = Some(t.stretch);
                r.falloff = Some(t.falloff);
            }
            Technique::Sweep(t) => {
                r.sweep_tolerance = Some(t.tolerance);
                r.max_copies = Some(t.max_samples);
                r.taper = Some(t.taper);
                r.taper_to = Some(t.taper_to);
            }
            Technique::Exploded(t) => {
                r.piece_size = Some(t.piece_size);
                r.thickness = Some(t.thickness);
                r.copies = Some(t.copies);
                r.timing = Some(t.timing);
                r.scale_jitter = Some(t.scale_jitter);
                r.seed = Some(t.seed);
                r.max_copies = Some(t.max_copies);
            }
        }
        r
    }
}

/// The key that says what `key` says another way (`every` for `count`).
fn alternative(key: &str) -> Option<&'static str> {
    SETTINGS.iter().find_map(|s| match s.excludes {
        Some(other) if s.key == key => Some(other),
        Some(other) if other == key => Some(s.key),
        _ => None,
    })
}

/// The line of `text` on which `key = …` first appears (0 if none).
fn line_of(text: &str, key: &str) -> usize {
    text.lines()
        .position(|l| {
            let t = l.trim_start();
            t.strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map_or(0, |i| i + 1)
}

/// `path` (relative to the working directory, or absolute) as seen from
/// `dir`, both taken lexically (`..` removes the component before it).
fn relative(path: &Path, dir: &Path) -> PathBuf {
    let cwd = std::env::current_dir().unwrap_or_default();
    let absolute = |p: &Path| -> Vec<std::ffi::OsString> {
        let mut out: Vec<std::ffi::OsString> = Vec::new();
        for c in cwd.join(p).components() {
            match c {
                Component::ParentDir => {
                    out.pop();
                }
                Component::Normal(n) => out.push(n.to_os_string()),
                Component::RootDir | Component::CurDir | Component::Prefix(_) => {}
            }
        }
        out
    };
    let (p, d) = (absolute(path), absolute(dir));
    let common = p.iter().zip(&d).take_while(|(a, b)| a == b).count();
    let mut rel = PathBuf::new();
    for _ in common..d.len() {
        rel.push("..");
    }
    for c in &p[common..] {
        rel.push(c);
    }
    rel
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<Recipe> {
        Recipe::from_toml(text, Path::new(""))
    }

    #[test]
    fn keys_are_the_fields_in_order() {
        let keys = Recipe::keys();
        assert_eq!(keys.first(), Some(&"input"));
        assert_eq!(keys.last(), Some(&"place"));
        assert!(keys.contains(&"spacing_rel") && keys.contains(&"max_voxels"));
        assert_eq!(keys.len(), 64);
    }

    #[test]
    fn values_read_as_the_command_line_reads_them() {
        let r = read(
            "count = \"12\"\nsize = 100\nseed = \"18446744073709551615\"\noutput = \"a.stl\"\n",
        )
        .unwrap();
        assert_eq!(r.count, Some(12));
        assert_eq!(r.size, Some(100.0));
        assert_eq!(r.seed, Some(u64::MAX));
        assert_eq!(r.output, vec![PathBuf::from("a.stl")]);
        let err = read("\n\ncount = \"many\"\n").unwrap_err().to_string();
        assert_eq!(
            err,
            "line 3: 'count': \"many\" is not a whole number, zero or more"
        );
        let err = read("technique = \"spacial\"\n").unwrap_err().to_string();
        assert!(
            err.starts_with("line 1: 'technique': unknown variant `spacial`"),
            "{err}"
        );
        let err = read("offset = [1, 2, 3]\n").unwrap_err().to_string();
        assert_eq!(
            err,
            "line 1: 'offset' belongs in a [[place]] table of a composition"
        );
        let err = read("count = 3\n[[place]]\n[[place.place]]\n").unwrap_err();
        assert!(
            matches!(err, Error::Recipe(RecipeError::Misplaced { .. })),
            "{err}"
        );
        let err = read("count = = 3\n").unwrap_err();
        assert!(
            matches!(err, Error::Recipe(RecipeError::Syntax { line: 1, .. })),
            "{err}"
        );
    }

    #[test]
    fn paths_are_taken_from_the_recipe_folder() {
        let r = Recipe::from_toml(
            "input = \"../walk.glb\"\noutput = [\"a.stl\", \"/abs/b.3mf\"]\n[[place]]\ninput = \"c.glb\"\n",
            Path::new("recipes"),
        )
        .unwrap();
        assert_eq!(r.input, Some(PathBuf::from("recipes/../walk.glb")));
        assert_eq!(
            r.output,
            vec![PathBuf::from("recipes/a.stl"), PathBuf::from("/abs/b.3mf")]
        );
        assert_eq!(r.place[0].input, Some(PathBuf::from("recipes/c.glb")));
        assert_eq!(
            relative(Path::new("a/b/c.stl"), Path::new("a/d")),
            PathBuf::from("../b/c.stl")
        );
    }

    /// Settings -> recipe -> TOML -> recipe -> settings, for every technique
    /// with values other than the defaults.
    #[test]
    fn settings_round_trip_through_toml() {
        let techniques = [
            Technique::Temporal(temporal::Settings {
                steps: Steps::Every(0.1),
                max_copies: 77,
            }),
            Technique::Spatial(spatial::Settings {
                spacing: Spacing::Mm(3.3),
                spacing_by: spatial::SpacingBy::Centre,
                ..Default::default()
            }),
            Technique::Elastic(elastic::Settings {
                at: Some(0.7),
                stretch: 0.3,
                falloff: 2.5,
                fit: None,
            }),
            Technique::Sweep(sweep::Settings {
                tolerance: 0.2,
                max_samples: 99,
                taper: 0.4,
                taper_to: sweep::TaperTo::End,
            }),
            Technique::Exploded(exploded::Settings {
                seed: u64::MAX,
                copies: 3,
                scale_jitter: 0.1,
                ..Default::default()
            }),
        ];
        for technique in techniques {
            let s = Settings {
                technique,
                clip: Some("Walk".into()),
                from: Some(0.1),
                to: Some(0.9),
                size: 123.4,
                detail: Detail::Resolution(77),
                differentiate: technique.differentiates().then_some(Differentiate {
                    keep_whole: KeepWhole::Last,
                    gap: 0.3,
                }),
                bridge: Some(2.2),
                base: Some(4.4),
                print: PrintSettings {
                    min_wall: 0.7,
                    bed: Some([220.0, 220.5, 250.0]),
                    probe_voxel: None,
                },
                thicken: false,
                max_triangles: Some(5000),
                tolerance: Some(0.03),
                colour: if matches!(technique, Technique::Elastic(_)) {
                    Colouring::Time
                } else {
                    Colouring::Bands(5)
                },
                palette: "magma".into(),
                ..Settings::default()
            };
            let text = Recipe::from(&s).to_toml().unwrap();
            let back = read(&text).unwrap().settings().unwrap();
            assert_eq!(back, s, "{text}");
        }
    }

    /// Bridging is the default; a recipe's `bridge = false` (the command
    /// line's `--pieces`) keeps bodies apart, and stays so written out.
    #[test]
    fn bridging_is_on_unless_a_recipe_turns_it_off() {
        let on = Settings::default().bridge;
        assert_eq!(on, Some(crate::finish::DEFAULT_STRUT_RADIUS));
        assert_eq!(read("").unwrap().settings().unwrap().bridge, on);
        assert_eq!(
            read("bridge = true\n").unwrap().settings().unwrap().bridge,
            on
        );
        let radius = read("bridge_radius = 2\n").unwrap().settings().unwrap();
        assert_eq!(radius.bridge, Some(2.0));
        let off = read("bridge = false\nbridge_radius = 2\n")
            .unwrap()
            .settings()
            .unwrap();
        assert_eq!(off.bridge, None);
        let text = Recipe::from(&off).to_toml().unwrap();
        assert!(text.contains("bridge = false"), "{text}");
        assert_eq!(read(&text).unwrap().settings().unwrap(), off);
        let over = read("bridge = false\n")
            .unwrap()
            .overlay(&read("bridge = true\n").unwrap())
            .unwrap();
        assert_eq!(over.settings().unwrap().bridge, on);
        assert!(read("bridge = 1\n").is_err());
    }

    #[test]
    fn an_overlay_replaces_keys_and_their_alternatives() {
        let file = read("count = 9\nresolution = 120\noutput = \"a.stl\"\n").unwrap();
        let flags = read("every = 0.5\noutput = [\"b.stl\", \"c.stl\"]\n").unwrap();
        let r = file.overlay(&flags).unwrap();
        assert_eq!(
            (r.count, r.every, r.resolution),
            (None, Some(0.5), Some(120))
        );
        assert_eq!(r.output.len(), 2);
        let err = read("count = 9\nevery = 0.5\n")
            .unwrap()
            .settings()
            .unwrap_err();
        assert_eq!(err.to_string(), "every cannot be used with count");
        let err = read("base_thickness = 2\n")
            .unwrap()
            .settings()
            .unwrap_err();
        assert_eq!(err.to_string(), "base_thickness goes with base");
    }
}
