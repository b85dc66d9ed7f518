//! Every choice of one sculpture, with the defaults the command line shows,
//! and their validation: [`Settings::validate`] checks every setting before
//! any work starts, so a bad value costs nothing.

use super::schema::check;
use crate::colour::Colouring;
use crate::compose::{Differentiate, Strategy};
use crate::error::{Error, Result, Rule};
use crate::print::PrintSettings;
use crate::scene::Scene;
use crate::technique::pose::BridgeFrom;
use crate::technique::{Technique, TimeRange};

/// What counts as a part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum PartsMode {
    /// Every node with a mesh is a part (a skinned mesh is one part).
    #[default]
    Nodes,
    /// Skinned meshes split into one part per dominant joint.
    Joints,
}

/// How detail is chosen.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Detail {
    /// Voxel edge in millimetres.
    Voxel(f64),
    /// Voxels along the longest side.
    Resolution(u32),
}

/// What to do with parts still open after welding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OpenParts {
    /// Fill holes with fans; parts that still have open edges become shells.
    #[default]
    Fill,
    /// Make every open part a shell of `shell` mm.
    Shell,
}

/// The palette colours and bands are drawn from when none is named.
pub const DEFAULT_PALETTE: &str = "viridis";

/// Every choice of one sculpture.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Settings {
    /// Clip by name or index; `None` for the first clip (or the rest pose).
    pub clip: Option<String>,
    /// Start time (seconds); default the clip's start.
    pub from: Option<f32>,
    /// End time (seconds); default the clip's end.
    pub to: Option<f32>,
    /// Technique and its settings.
    pub technique: Technique,
    /// Longest side of the result, millimetres.
    pub size: f32,
    /// Voxel size or resolution.
    pub detail: Detail,
    /// Refuse jobs needing more narrow-band voxels than this.
    pub max_voxels: u64,
    /// Open-part strategy.
    pub open: OpenParts,
    /// Wall thickness (mm) of shells made from open parts.
    pub shell: f32,
    /// Narrow-band half width in voxels.
    pub half_width: f32,
    /// Rasterisation strategy.
    pub strategy: Strategy,
    /// What counts as a part.
    pub parts: PartsMode,
    /// Surface differentiation, if wanted.
    pub differentiate: Option<Differentiate>,
    /// Fillet radius (mm) where copies are unioned; 0 is the sharp union.
    pub blend: f32,
    /// Tube radius (mm) to bridge separate bodies into one; `None` keeps
    /// them apart. On by default: a sculpture is one piece.
    pub bridge: Option<f32>,
    /// What the bridging tubes follow.
    pub bridge_from: BridgeFrom,
    /// Plinth thickness (mm) under the sculpture, if wanted.
    pub base: Option<f32>,
    /// Wall and bed checks.
    pub print: PrintSettings,
    /// Thicken walls thinner than `print.min_wall` (else only warn).
    pub thicken: bool,
    /// Reduce the mesh to at most this many triangles.
    pub max_triangles: Option<usize>,
    /// Reduce the mesh within this tolerance (mm), whatever its size; 0
    /// writes the full mesh (unless `max_triangles` asks for a reduction);
    /// `None` reduces a full mesh over [`crate::finish::reduce::REDUCE_ABOVE`]
    /// triangles within [`crate::finish::reduce::DEFAULT_TOLERANCE_VOXELS`].
    pub tolerance: Option<f32>,
    /// Time as colour: per-vertex colours, or the solid cut into bands.
    pub colour: Colouring,
    /// The gradient colours and bands are drawn from (a name, or
    /// `#RRGGBB,#RRGGBB`).
    pub palette: String,
}

/// Default `max_voxels`: about 8 GB of peak memory, a third of a 24 GB machine.
pub const DEFAULT_MAX_VOXELS: u64 = 500_000_000;

/// The narrow band (half width, voxels) that meshing needs: surface nets
/// reads the values at the ends of sign-changing grid edges, each within a
/// voxel of the surface, and the repair and cleaning read signs.
pub const MESHING_HALF_WIDTH: f32 = 2.0;

/// Default longest side (mm).
pub const DEFAULT_SIZE: f32 = 100.0;

/// Default voxel edge (mm).
pub const DEFAULT_VOXEL: f64 = 0.25;

/// Default shell thickness (mm) for open parts.
pub const DEFAULT_SHELL: f32 = 1.0;

impl Default for Settings {
    fn default() -> Self {
        Self {
            clip: None,
            from: None,
            to: None,
            technique: Technique::default(),
            size: DEFAULT_SIZE,
            detail: Detail::Voxel(DEFAULT_VOXEL),
            max_voxels: DEFAULT_MAX_VOXELS,
            open: OpenParts::Fill,
            shell: DEFAULT_SHELL,
            half_width: crate::vdb::DEFAULT_HALF_WIDTH,
            strategy: Strategy::default(),
            parts: PartsMode::Nodes,
            differentiate: None,
            blend: 0.0,
            bridge: Some(crate::finish::DEFAULT_STRUT_RADIUS),
            bridge_from: BridgeFrom::Centre,
            base: None,
            print: PrintSettings::default(),
            thicken: true,
            max_triangles: None,
            tolerance: None,
            colour: Colouring::None,
            palette: DEFAULT_PALETTE.into(),
        }
    }
}

impl Settings {
    /// Checks every setting, before any work.
    ///
    /// # Errors
    /// [`Error::Setting`] naming the first setting (by its recipe key) that
    /// breaks its rule, and its rule.
    pub fn validate(&self) -> Result<()> {
        check("size", self.size)?;
        self.colour.validate()?;
        crate::colour::palette::Palette::parse(&self.palette)?;
        self.colour
            .check_bands_of(matches!(self.technique, Technique::Elastic(_)))?;
        check("shell", self.shell)?;
        check("blend", self.blend)?;
        check("min_wall", self.print.min_wall)?;
        if let Some(r) = self.bridge {
            check("bridge_radius", r)?;
        }
        if let Some(t) = self.base {
            check("base_thickness", t)?;
        }
        if let Some(t) = self.tolerance {
            check("tolerance", t)?;
        }
        if !(self.half_width.is_finite() && self.half_width >= 2.0) {
            return Err(Error::setting(
                "half_width",
                Rule::AtLeast(2),
                self.half_width,
            ));
        }
        let voxel = self.voxel()?;
        // Any fillet up to the sculpture's size has a band (computed once
        // from it, on a coarser grid past `vdb::FILLET_HALF_WIDTH`): the one
        // limit is the size, whatever the copies.
        if self.blend > self.size {
            return Err(Error::setting(
                "blend",
                Rule::PastSetting {
                    other: "size",
                    limit: f64::from(self.size),
                    what: "the sculpture's longest side",
                },
                self.blend,
            ));
        }
        if let Some(d) = &self.differentiate {
            check("gap", d.gap)?;
            crate::vdb::widened_half_width(self.half_width, d.gap, voxel, "gap")?;
            if !self.technique.differentiates() {
                return Err(Error::setting(
                    "differentiate",
                    Rule::Techniques {
                        allowed: "temporal or spatial",
                        chosen: self.technique.name(),
                    },
                    "",
                ));
            }
        }
        self.technique.validate()
    }

    /// The voxel edge (mm) the detail asks for.
    ///
    /// # Errors
    /// A voxel or resolution that is not positive.
    pub fn voxel(&self) -> Result<f64> {
        match self.detail {
            Detail::Voxel(v) => check("voxel", v).map(|()| v),
            Detail::Resolution(n) => {
                check("resolution", n).map(|()| f64::from(self.size) / f64::from(n))
            }
        }
    }

    /// The compositor's share of the settings.
    ///
    /// # Errors
    /// A bad detail (see [`Settings::voxel`]).
    pub fn compose(&self) -> Result<crate::compose::Settings> {
        Ok(crate::compose::Settings {
            voxel: self.voxel()?,
            half_width: self.compose_half_width(),
            shell: self.shell,
            strategy: self.strategy,
            blend: self.blend,
            differentiate: self.differentiate,
        })
    }

    /// The band the compositor rasterises: [`MESHING_HALF_WIDTH`] when what
    /// follows only cleans, meshes and thickens the union (snapshots and
    /// exploded blocks, sharp, uncoloured, with no base; sharp bridging
    /// tubes only union in and re-mesh), which reads no distance past a
    /// voxel and a half from the surface; the full `half_width` for
    /// everything else (advection, fillets, cutters, bases and colour read
    /// distances farther out). A `.vdb` is
    /// written with the full band whatever was rasterised
    /// ([`crate::vdb::LevelSet::write_vdb_full_band`]).
    pub fn compose_half_width(&self) -> f32 {
        let meshing_only = matches!(
            self.technique,
            Technique::Temporal(_) | Technique::Spatial(_) | Technique::Exploded(_)
        ) && self.strategy == Strategy::Winding
            && self.blend == 0.0
            && self.differentiate.is_none()
            && self.base.is_none()
            && self.colour == Colouring::None;
        if meshing_only {
            self.half_width.min(MESHING_HALF_WIDTH)
        } else {
            self.half_width
        }
    }

    /// The finishing stage's share of the settings.
    pub fn finish(&self) -> crate::finish::Settings {
        crate::finish::Settings {
            bridge: self.bridge,
            base: self.base,
            blend: self.blend,
            tolerance: self.tolerance,
            max_triangles: self.max_triangles,
            print: self.print,
            thicken: self.thicken,
            keep_cavities: self.differentiate.is_some(),
        }
    }
}

/// The clip and time range `s` selects in `scene`.
///
/// # Errors
/// An unknown clip or an empty or reversed range.
pub fn time_range(scene: &Scene, s: &Settings) -> Result<(Option<usize>, TimeRange)> {
    let clip = match &s.clip {
        Some(key) => Some(scene.find_clip(key)?),
        None if scene.clips.is_empty() => None,
        None => Some(0),
    };
    let (start, end) = clip.map_or((0.0, 0.0), |c| (scene.clips[c].start, scene.clips[c].end));
    let from = s.from.unwrap_or(start);
    let to = s.to.unwrap_or(end);
    if !(from.is_finite() && to.is_finite()) || from > to {
        return Err(Error::TimeRange {
            from,
            to,
            start,
            end,
        });
    }
    Ok((clip, TimeRange { from, to }))
}

/// Default frames per second of an elastic sequence.
pub const DEFAULT_FPS: f32 = 24.0;

/// Most frames a sequence may have.
pub const MAX_FRAMES: usize = 100_000;

/// Motion elasticity as a sequence: one sculpture's settings per frame at
/// `fps` over the range, all sharing one print frame (fitted to the whole
/// range and its lag), so the frames line up as an animation.
///
/// # Errors
/// A technique other than elastic, a non-positive `fps`, an unknown clip or
/// bad range, or more than [`MAX_FRAMES`] frames.
pub fn elastic_sequence(scene: &Scene, s: &Settings, fps: f32) -> Result<Vec<Settings>> {
    let Technique::Elastic(e) = s.technique else {
        return Err(Error::setting(
            "sequence",
            Rule::Techniques {
                allowed: "elastic",
                chosen: s.technique.name(),
            },
            "",
        ));
    };
    check("fps", fps)?;
    let (_, range) = time_range(scene, s)?;
    let frames = ((range.to - range.from) * fps * (1.0 + 1e-6)).floor() as usize + 1;
    if frames > MAX_FRAMES {
        return Err(Error::Limit {
            needed: format!("{frames} frames"),
            setting: None,
            limit: MAX_FRAMES as u64,
            fixes: "lower {fps} or shorten {from}/{to}",
        });
    }
    let fit = TimeRange {
        from: range.from - e.stretch,
        to: range.to,
    };
    Ok((0..frames)
        .map(|k| Settings {
            technique: Technique::Elastic(crate::technique::elastic::Settings {
                at: Some(range.from + k as f32 / fps),
                fit: Some(fit),
                ..e
            }),
            ..s.clone()
        })
        .collect())
}
