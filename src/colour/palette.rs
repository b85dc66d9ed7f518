//! Palettes: a time in [0, 1] (0 the start of the motion, 1 its end) to an
//! 8-bit sRGB colour.
//!
//! The named palettes are matplotlib's perceptually uniform colour maps
//! (viridis, magma, plasma, cividis; their data is CC0), sampled at 17 evenly
//! spaced control points and interpolated linearly **in sRGB** (not in linear
//! light): between neighbouring control points the lightness L\* stays
//! monotone to within 0.12 units, so a darker band is always earlier (or,
//! for none of these, later). A two-colour ramp `"#RRGGBB,#RRGGBB"` is
//! interpolated the same way. Guarantees: [`Palette::at`] is deterministic,
//! clamps `u` to [0, 1] (NaN counts as 0) and gives exactly the first and
//! last control points at 0 and 1.
//!
//! ```
//! use futurist::colour::palette::Palette;
//!
//! let p = Palette::parse("#000000, #FF8000")?;
//! assert_eq!(p.at(0.0), [0, 0, 0]);
//! assert_eq!(p.at(1.0), [255, 128, 0]);
//! assert_eq!(p.at(0.5), [128, 64, 0]);
//! assert_eq!(Palette::default().bands(3), vec![[68, 1, 84], [33, 145, 140], [253, 231, 37]]);
//! # Ok::<(), futurist::Error>(())
//! ```

use crate::error::{Error, Result};

/// An 8-bit sRGB colour.
pub type Rgb = [u8; 3];

/// A colour gradient: evenly spaced control points, interpolated in sRGB.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Palette {
    /// `viridis`, …, or the two-colour ramp as `#RRGGBB,#RRGGBB`.
    name: String,
    /// At least two control points, the first at 0 and the last at 1.
    #[serde(skip)]
    points: Vec<Rgb>,
}

/// matplotlib's maps at u = k / 16 (rounded to 8 bits).
const VIRIDIS: [Rgb; 17] = [
    [68, 1, 84],
    [72, 24, 106],
    [71, 45, 123],
    [66, 64, 134],
    [59, 82, 139],
    [51, 99, 141],
    [44, 114, 142],
    [38, 130, 142],
    [33, 145, 140],
    [31, 160, 136],
    [40, 174, 128],
    [63, 188, 115],
    [94, 201, 98],
    [132, 212, 75],
    [173, 220, 48],
    [216, 226, 25],
    [253, 231, 37],
];
const MAGMA: [Rgb; 17] = [
    [0, 0, 4],
    [10, 8, 34],
    [29, 17, 71],
    [54, 16, 107],
    [81, 18, 124],
    [106, 28, 129],
    [131, 38, 129],
    [156, 46, 127],
    [183, 55, 121],
    [208, 65, 111],
    [231, 82, 99],
    [245, 107, 92],
    [252, 137, 97],
    [254, 167, 114],
    [254, 196, 136],
    [253, 226, 163],
    [252, 253, 191],
];
const PLASMA: [Rgb; 17] = [
    [13, 8, 135],
    [49, 5, 151],
    [76, 2, 161],
    [102, 0, 167],
    [126, 3, 168],
    [149, 17, 161],
    [170, 35, 149],
    [188, 53, 135],
    [204, 71, 120],
    [218, 90, 106],
    [230, 108, 92],
    [240, 128, 78],
    [248, 149, 64],
    [253, 172, 51],
    [253, 197, 39],
    [248, 223, 37],
    [240, 249, 33],
];
const CIVIDIS: [Rgb; 17] = [
    [0, 34, 78],
    [0, 46, 106],
    [26, 56, 111],
    [50, 67, 109],
    [67, 78, 108],
    [83, 90, 109],
    [97, 101, 111],
    [111, 112, 115],
    [125, 124, 120],
    [140, 136, 120],
    [155, 148, 118],
    [171, 160, 114],
    [188, 174, 108],
    [205, 187, 99],
    [222, 201, 88],
    [240, 216, 70],
    [254, 232, 56],
];

/// The named palettes, in [`Palette::NAMES`] order.
const NAMED: [&[Rgb]; 4] = [&VIRIDIS, &MAGMA, &PLASMA, &CIVIDIS];

impl Palette {
    /// Names accepted by [`Palette::parse`], for help text and errors.
    pub const NAMES: &'static [&'static str] = &["viridis", "magma", "plasma", "cividis"];

    /// `"viridis"` etc. (any case), or a two-colour ramp `"#RRGGBB,#RRGGBB"`
    /// (case-insensitive hex, spaces around the comma allowed).
    ///
    /// # Errors
    /// [`Error::Invalid`], one line naming `--palette` and what it accepts.
    pub fn parse(s: &str) -> Result<Palette> {
        let t = s.trim();
        let lower = t.to_ascii_lowercase();
        if let Some(k) = Self::NAMES.iter().position(|&n| n == lower) {
            return Ok(Palette {
                name: Self::NAMES[k].to_string(),
                points: NAMED[k].to_vec(),
            });
        }
        let ramp = t
            .split_once(',')
            .and_then(|(a, b)| Some([hex(a.trim())?, hex(b.trim())?]));
        match ramp {
            Some([a, b]) => Ok(Palette {
                name: format!("{},{}", hex_string(a), hex_string(b)),
                points: vec![a, b],
            }),
            None => Err(Error::setting(
                "palette",
                crate::error::Rule::Format(format!(
                    "one of {}, or two colours \"#RRGGBB,#RRGGBB\"",
                    Self::NAMES.join(", ")
                )),
                crate::scene::display_name(s),
            )),
        }
    }

    /// The palette's name: one of [`Palette::NAMES`], or `#RRGGBB,#RRGGBB`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Colour at `u` in [0, 1] (clamped; NaN counts as 0).
    pub fn at(&self, u: f32) -> Rgb {
        let u = if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) };
        let last = self.points.len() - 1;
        let t = u * last as f32;
        let i = (t.floor() as usize).min(last - 1);
        let f = t - i as f32;
        let (a, b) = (self.points[i], self.points[i + 1]);
        [0, 1, 2].map(|c| (f32::from(a[c]) * (1.0 - f) + f32::from(b[c]) * f).round() as u8)
    }

    /// `n` evenly spaced colours for `n` bands: band 0 (the start of the
    /// motion) is `at(0)`, the last `at(1)`; one band is `at(0.5)`.
    pub fn bands(&self, n: usize) -> Vec<Rgb> {
        match n {
            0 => Vec::new(),
            1 => vec![self.at(0.5)],
            _ => (0..n).map(|k| self.at(k as f32 / (n - 1) as f32)).collect(),
        }
    }
}

impl Default for Palette {
    /// viridis.
    fn default() -> Self {
        Palette {
            name: Self::NAMES[0].to_string(),
            points: VIRIDIS.to_vec(),
        }
    }
}

/// `#RRGGBB` (any case) as a colour.
fn hex(s: &str) -> Option<Rgb> {
    let h = s.strip_prefix('#')?;
    if h.len() != 6 || !h.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let byte = |k: usize| u8::from_str_radix(&h[2 * k..2 * k + 2], 16).ok();
    Some([byte(0)?, byte(1)?, byte(2)?])
}

/// A colour as `#RRGGBB` (upper-case hex, as 3MF writes colours).
pub fn hex_string(c: Rgb) -> String {
    format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2])
}

/// An 8-bit sRGB channel in linear light (0..=1), the IEC 61966-2-1 curve.
pub fn srgb_to_linear(c: u8) -> f32 {
    let v = f32::from(c) / 255.0;
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// A linear-light channel (clamped to 0..=1) as 8-bit sRGB, rounded: the
/// inverse of [`srgb_to_linear`] (`linear_to_srgb(srgb_to_linear(c)) == c`
/// for every `c`).
pub fn linear_to_srgb(l: f32) -> u8 {
    let l = if l.is_nan() { 0.0 } else { l.clamp(0.0, 1.0) };
    let v = if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (v * 255.0).round() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips_every_byte() {
        for c in 0..=255u8 {
            assert_eq!(linear_to_srgb(srgb_to_linear(c)), c);
        }
    }

    #[test]
    fn hex_parses_and_prints() {
        assert_eq!(hex("#0aFf10"), Some([10, 255, 16]));
        assert_eq!(hex("0aff10"), None);
        assert_eq!(hex("#0aff1"), None);
        assert_eq!(hex("#0aff1g"), None);
        assert_eq!(hex_string([10, 255, 16]), "#0AFF10");
    }
}
