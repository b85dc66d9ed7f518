//! Preview pictures: a small software renderer (orthographic camera from the
//! front-right and above, smooth Lambert shading with a key and a fill light,
//! a ground plane with the object's shadow). Deterministic: the same mesh and
//! view give the same PNG bytes.

use glam::{Vec2, Vec3};

use crate::error::{Error, Result};
use crate::mesh::TriMesh;

/// Preview settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Image width and height in pixels.
    pub pixels: u32,
    /// Camera azimuth in degrees around +Z (0 looks from the front, -Y).
    pub azimuth: f32,
    /// Camera elevation in degrees above the ground.
    pub elevation: f32,
}

impl Default for View {
    fn default() -> Self {
        Self {
            pixels: 800,
            azimuth: 35.0,
            elevation: 25.0,
        }
    }
}

/// An RGB picture.
pub struct Image {
    /// Width = height in pixels.
    pub size: u32,
    /// RGB bytes, row-major from the top.
    pub rgb: Vec<u8>,
    /// Pixels covered by the object.
    pub covered: u64,
}

struct Raster {
    depth: Vec<f32>,
    normal: Vec<Vec3>,
}

/// Rasterises triangles given in screen space (x, y pixels, z depth, smaller nearer).
fn raster(size: usize, pts: &[Vec3], normals: &[Vec3], tris: &[[u32; 3]]) -> Raster {
    let mut r = Raster {
        depth: vec![f32::INFINITY; size * size],
        normal: vec![Vec3::ZERO; size * size],
    };
    for t in tris {
        let [a, b, c] = t.map(|i| pts[i as usize]);
        let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        if area.abs() < 1e-12 {
            continue;
        }
        let x0 = a.x.min(b.x).min(c.x).floor().max(0.0) as usize;
        let x1 = (a.x.max(b.x).max(c.x).ceil() as usize).min(size - 1);
        let y0 = a.y.min(b.y).min(c.y).floor().max(0.0) as usize;
        let y1 = (a.y.max(b.y).max(c.y).ceil() as usize).min(size - 1);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w0 = ((b.x - p.x) * (c.y - p.y) - (b.y - p.y) * (c.x - p.x)) / area;
                let w1 = ((c.x - p.x) * (a.y - p.y) - (c.y - p.y) * (a.x - p.x)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * a.z + w1 * b.z + w2 * c.z;
                let k = y * size + x;
                if z < r.depth[k] {
                    r.depth[k] = z;
                    if !normals.is_empty() {
                        let [na, nb, nc] = t.map(|i| normals[i as usize]);
                        r.normal[k] = (na * w0 + nb * w1 + nc * w2).normalize_or_zero();
                    }
                }
            }
        }
    }
    r
}

/// Renders a preview of `mesh` (print frame: millimetres, +Z up).
///
/// # Errors
/// An empty mesh or a view with zero pixels.
pub fn render(mesh: &TriMesh, view: &View) -> Result<Image> {
    if mesh.triangles.is_empty() || view.pixels == 0 || view.pixels > 8192 {
        return Err(Error::Invalid(
            "nothing to render (empty mesh or a picture size outside 1..=8192)".into(),
        ));
    }
    let size = view.pixels as usize;
    let (lo, hi) = mesh.bounds();
    let (lo, hi) = (Vec3::from(lo), Vec3::from(hi));
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-6);
    let (az, el) = (view.azimuth.to_radians(), view.elevation.to_radians());
    // Camera looks along -eye; eye from the front (-Y) rotated by azimuth.
    let eye = Vec3::new(az.sin() * el.cos(), -az.cos() * el.cos(), el.sin());
    let right = Vec3::Z.cross(eye).normalize();
    let up = eye.cross(right);
    let scale = size as f32 / (2.3 * radius);
    let to_screen = |p: Vec3| {
        let d = p - centre;
        Vec3::new(
            size as f32 * 0.5 + d.dot(right) * scale,
            size as f32 * 0.5 - d.dot(up) * scale,
            -d.dot(eye),
        )
    };
    // Smooth vertex normals (area weighted).
    let mut normals = vec![Vec3::ZERO; mesh.positions.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| Vec3::from(mesh.positions[i as usize]));
        let n = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    normals.iter_mut().for_each(|n| *n = n.normalize_or_zero());
    let screen: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|&p| to_screen(Vec3::from(p)))
        .collect();
    let object = raster(size, &screen, &normals, &mesh.triangles);

    // Shadow: the mesh projected onto the ground along the key light.
    let key = Vec3::new(-0.45, -0.6, 0.95).normalize();
    let fill = Vec3::new(0.7, 0.2, 0.4).normalize();
    let ground_z = lo.z;
    let shadow_res = 512usize;
    let span = radius * 4.0;
    let to_ground = |p: Vec3| {
        let g = p - key * ((p.z - ground_z) / key.z);
        Vec3::new(
            (g.x - centre.x + span * 0.5) / span * shadow_res as f32,
            (g.y - centre.y + span * 0.5) / span * shadow_res as f32,
            0.0,
        )
    };
    let shadow_pts: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|&p| to_ground(Vec3::from(p)))
        .collect();
    let shadow = raster(shadow_res, &shadow_pts, &[], &mesh.triangles);

    let mut rgb = vec![0u8; size * size * 3];
    let mut covered = 0u64;
    let base = Vec3::new(0.80, 0.74, 0.66);
    for y in 0..size {
        for x in 0..size {
            let k = y * size + x;
            let colour = if object.depth[k].is_finite() {
                covered += 1;
                let n = object.normal[k];
                let n = if n.dot(eye) < 0.0 { -n } else { n };
                let light = 0.22 + 0.7 * n.dot(key).max(0.0) + 0.25 * n.dot(fill).max(0.0);
                base * light.min(1.25)
            } else {
                // Ray through the pixel meets the ground plane?
                let sx = (x as f32 + 0.5 - size as f32 * 0.5) / scale;
                let sy = -(y as f32 + 0.5 - size as f32 * 0.5) / scale;
                let origin = centre + right * sx + up * sy;
                let sky =
                    Vec3::new(0.93, 0.94, 0.96) - Vec3::splat(0.12) * (y as f32 / size as f32);
                if eye.z > 1e-3 {
                    let g = origin - eye * ((origin.z - ground_z) / eye.z);
                    let gx = ((g.x - centre.x + span * 0.5) / span * shadow_res as f32) as isize;
                    let gy = ((g.y - centre.y + span * 0.5) / span * shadow_res as f32) as isize;
                    let inside = (0..shadow_res as isize).contains(&gx)
                        && (0..shadow_res as isize).contains(&gy);
                    let fade =
                        (1.0 - ((g - centre).truncate().length() / (span * 0.5))).clamp(0.0, 1.0);
                    let floor = Vec3::new(0.86, 0.86, 0.84) * (0.75 + 0.25 * fade);
                    if inside && shadow.depth[gy as usize * shadow_res + gx as usize].is_finite() {
                        floor * 0.62
                    } else {
                        floor
                    }
                } else {
                    sky
                }
            };
            for c in 0..3 {
                rgb[k * 3 + c] = (colour[c].clamp(0.0, 1.0) * 255.0).round() as u8;
            }
        }
    }
    Ok(Image {
        size: view.pixels,
        rgb,
        covered,
    })
}

impl Image {
    /// PNG bytes.
    ///
    /// # Errors
    /// Encoder failure.
    pub fn png_bytes(&self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.size, self.size);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc
                .write_header()
                .map_err(|e| Error::Invalid(format!("PNG: {e}")))?;
            w.write_image_data(&self.rgb)
                .map_err(|e| Error::Invalid(format!("PNG: {e}")))?;
        }
        Ok(out)
    }

    /// Fraction of pixels covered by the object.
    pub fn coverage(&self) -> f64 {
        self.covered as f64 / (f64::from(self.size) * f64::from(self.size))
    }
}
