//! The length unit a mesh file is in. Mesh files carry no unit (STL, OBJ
//! and PLY) or one that exporters often get wrong, and futurist reads
//! millimetres; a figure a few millimetres tall is almost always a file in
//! metres or inches read as millimetres, as slicers warn.

/// A length unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Units {
    /// Millimetres (the default: what slicers assume).
    #[default]
    Mm,
    /// Centimetres.
    Cm,
    /// Metres (glTF's unit, and many exporters').
    M,
    /// Inches.
    In,
}

impl Units {
    /// Millimetres per unit.
    pub fn to_mm(self) -> f32 {
        match self {
            Self::Mm => 1.0,
            Self::Cm => 10.0,
            Self::M => 1000.0,
            Self::In => 25.4,
        }
    }
}

/// Below this longest side (mm) a mesh is probably not in millimetres.
pub const SUSPICIOUSLY_SMALL_MM: f32 = 5.0;
/// Above this longest side (mm) a mesh is probably not in millimetres.
pub const SUSPICIOUSLY_LARGE_MM: f32 = 1000.0;

/// A one-line hint when a mesh whose longest side is `longest` mm looks like
/// it is in another unit, naming the setting that rescales it (`` `units` ``,
/// `` `scale` ``; see [`crate::error::name_settings`]); `None` for a
/// plausible size.
pub fn hint(longest: f32) -> Option<String> {
    if !(longest.is_finite() && longest > 0.0) {
        return None;
    }
    if longest < SUSPICIOUSLY_SMALL_MM {
        let (unit, flag) = if longest * Units::M.to_mm() <= 3000.0 {
            (Units::M, "m")
        } else {
            (Units::In, "in")
        };
        let other = if unit == Units::M {
            format!(
                "; in inches, `units` in makes it {:.0} mm",
                longest * Units::In.to_mm()
            )
        } else {
            String::new()
        };
        return Some(format!(
            "the mesh is only {longest:.2} mm across: it looks like it is in {}; \
             `units` {flag} makes it {:.0} mm{other}",
            if unit == Units::M { "metres" } else { "inches" },
            longest * unit.to_mm(),
        ));
    }
    if longest > SUSPICIOUSLY_LARGE_MM {
        return Some(format!(
            "the mesh is {longest:.0} mm across, over a metre: if it is not in \
             millimetres, `scale` rescales it (e.g. `scale` 0.1 for tenths of a millimetre)"
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_meshes_look_like_metres_and_large_ones_get_a_scale() {
        let h = hint(2.5).unwrap();
        assert!(
            h.contains("metres") && h.contains("`units` m ") && h.contains("2500 mm"),
            "{h}"
        );
        let h = hint(4.0).unwrap();
        assert!(h.contains("`units` in makes it 102 mm"), "{h}");
        assert!(hint(100.0).is_none());
        assert!(hint(5.0).is_none());
        assert!(hint(2000.0).unwrap().contains("`scale` rescales it"));
        assert!(hint(0.0).is_none() && hint(f32::NAN).is_none());
    }
}
