//! The edges style: the opaque picture with the creases between copies
//! inked (see [`super`]'s doc).
//!
//! The copies are rasterised together with one depth buffer: at every
//! pixel the nearest of them is the one whose surface the sharp union shows
//! there. A crease is where that copy changes between two neighbouring
//! pixels while the depth stays continuous (a jump is one copy passing in
//! front of another, an outline, not a crease). Guarantees: one layer draws no
//! ink; the same subject and view give the
//! same bytes. Limits: the ink is where the copies' sharp union creases; a
//! fillet (`blend`) moves the finished surface off it by up to its radius,
//! and the line is drawn only where the finished surface lies within the
//! subject's `reach` (plus three pixels) of the copies'.

use glam::Vec3;

use super::{Image, Subject, View, opaque, put, raster};
use crate::error::Result;

/// The ink of a crease.
const INK: Vec3 = Vec3::new(0.08, 0.08, 0.1);

/// How far (pixels) depth may change between neighbouring pixels of one
/// continuous surface.
const CONTINUOUS_PIXELS: f32 = 3.0;

/// The edges picture of `subject`.
pub(super) fn render(subject: &Subject, view: &View) -> Result<Image> {
    let (mut image, depth, stage) = opaque(subject.mesh, subject.colours, view)?;
    if subject.layers.is_empty() {
        return Ok(image);
    }
    let size = stage.camera.size;
    let mut screen = Vec::new();
    let mut tris = Vec::new();
    // The first triangle of each layer, to name a triangle's layer.
    let mut firsts = Vec::with_capacity(subject.layers.len());
    for l in subject.layers {
        let base = screen.len() as u32;
        firsts.push(tris.len() as u32);
        screen.extend(stage.camera.screen(&l.mesh.positions));
        tris.extend(l.mesh.triangles.iter().map(|t| t.map(|i| i + base)));
    }
    let copies = raster(size, &screen, &[], &[], &tris);
    let mm = 1.0 / stage.camera.scale;
    let near = subject.reach + CONTINUOUS_PIXELS * mm;
    let layer = |k: usize| -> Option<usize> {
        let t = copies.tri[k];
        let on_surface = t != u32::MAX && (depth[k] - copies.depth[k]).abs() <= near;
        on_surface.then(|| firsts.partition_point(|&f| f <= t) - 1)
    };
    let labels: Vec<Option<usize>> = (0..size * size).map(layer).collect();
    let mut ink = vec![false; size * size];
    for y in 0..size {
        for x in 0..size {
            let k = y * size + x;
            let Some(a) = labels[k] else { continue };
            let right = (x + 1 < size).then_some(k + 1);
            let down = (y + 1 < size).then_some(k + size);
            for j in [right, down].into_iter().flatten() {
                let crease = labels[j].is_some_and(|b| b != a)
                    && (copies.depth[k] - copies.depth[j]).abs() <= CONTINUOUS_PIXELS * mm;
                if crease {
                    ink[k] = true;
                    ink[j] = true;
                }
            }
        }
    }
    for (k, _) in ink.iter().enumerate().filter(|(_, i)| **i) {
        put(&mut image.rgb, k, INK);
    }
    Ok(image)
}
