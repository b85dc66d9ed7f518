//! Units and placement: from glTF's world (metres, +Y up) to the print frame
//! (millimetres, +Z up), scaled so the longest side is `size` millimetres,
//! centred on the origin in x and y and standing on z = 0.

use glam::Vec3;

use crate::error::{Error, Result};

/// glTF (x, y, z) with +Y up to (x, -z, y) with +Z up: a proper rotation of
/// +90° about x, so handedness and the model's front (-Y after) are kept.
pub fn y_up_to_z_up(p: Vec3) -> Vec3 {
    Vec3::new(p.x, -p.z, p.y)
}

/// The similarity transform world -> print frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Frame {
    /// Millimetres per world unit (metre).
    pub scale: f32,
    /// Added after rotating and scaling.
    pub offset: [f32; 3],
}

impl Frame {
    /// Fits world-space bounds so that their longest side is `size` mm.
    /// Degenerate (point-like) bounds get scale 1000 (metres to millimetres).
    pub fn fit(world_min: Vec3, world_max: Vec3, size: f32) -> Self {
        let (a, b) = (y_up_to_z_up(world_min), y_up_to_z_up(world_max));
        let (lo, hi) = (a.min(b), a.max(b));
        let extent = (hi - lo).max_element();
        let scale = if extent > 0.0 { size / extent } else { 1000.0 };
        let centre = (lo + hi) * 0.5 * scale;
        Self {
            scale,
            offset: [-centre.x, -centre.y, -lo.z * scale],
        }
    }

    /// Maps a world point into the print frame.
    pub fn apply(&self, p: Vec3) -> Vec3 {
        y_up_to_z_up(p) * self.scale + Vec3::from(self.offset)
    }

    /// The frame for posed world points (every pose a technique will place),
    /// refusing non-finite ones, which a broken skin or animation makes.
    ///
    /// # Errors
    /// [`Error::Invalid`] when a point is not finite, or when every point is
    /// at one place (the parts have no size: a node scaled to 0).
    pub fn fit_points(points: impl Iterator<Item = Vec3>, size: f32) -> Result<Self> {
        let (lo, hi) = bounds_of(points);
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(Error::Invalid(
                "posed geometry is not finite (bad skin or animation data)".into(),
            ));
        }
        if lo == hi {
            return Err(Error::Invalid(format!(
                "nothing to sculpt: every posed point is at one place ({lo}), so the parts have no size (a node scaled to 0, or morph weights that swamp the mesh?)"
            )));
        }
        Ok(Self::fit(lo, hi, size))
    }
}

/// Axis-aligned bounds of points (`+inf, -inf` for none).
pub fn bounds_of(points: impl Iterator<Item = Vec3>) -> (Vec3, Vec3) {
    points.fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(a, b), p| (a.min(p), b.max(p)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metres_y_up_become_millimetres_z_up_on_the_bed() {
        // A 2 m tall (y) box 1 m wide (x), 0.5 m deep (z), fitted to 100 mm.
        let f = Frame::fit(Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 2.0, 0.5), 100.0);
        assert_eq!(f.scale, 50.0);
        let top = f.apply(Vec3::new(1.0, 2.0, 0.0));
        let bottom = f.apply(Vec3::new(0.0, 0.0, 0.5));
        assert!(
            (top - Vec3::new(25.0, 12.5, 100.0)).length() < 1e-4,
            "{top}"
        );
        assert!(
            (bottom - Vec3::new(-25.0, -12.5, 0.0)).length() < 1e-4,
            "{bottom}"
        );
    }
}
