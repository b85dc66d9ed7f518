//! Preview pictures: a small software renderer (orthographic camera from the
//! front-right and above, smooth Lambert shading with a key and a fill light,
//! a ground plane with the object's shadow). Deterministic: the same mesh and
//! view give the same PNG bytes. [`render_coloured`] shades the same way
//! with per-vertex colours (interpolated across each triangle like the
//! normal, in sRGB) in place of the grey albedo.
//!
//! [`render_styled`] draws a [`Subject`] (the finished mesh and, for a
//! sculpture, its posed copies as [`Layer`]s in time order) in a [`Style`]:
//! - `opaque`: [`render_coloured`], byte for byte.
//! - `see-through` (`seethrough.rs`): every layer translucent (each in its
//!   colour along the palette by its time, faces turned away at half the
//!   opacity of faces turned to the eye), and the finished mesh as a faint
//!   envelope over them (what bridges, base and thickening add), composited
//!   in exact depth order by depth peeling: each pass finds, at every
//!   pixel, the nearest surface behind the last one found, ties broken by
//!   triangle order. At most [`MAX_PEELS`] surfaces a pixel; a pixel stops
//!   once less than 1/256 of the background would show through it. Memory:
//!   a few buffers of the picture's size, whatever the layers hold. A mesh
//!   without layers is drawn translucent on its own.
//! - `edges` (`edges.rs`): the opaque picture with the creases between copies
//!   inked: pixels where the copy whose surface is nearest the eye changes
//!   from one pixel to the next while the surface stays continuous (within
//!   three pixels in depth), where the finished surface lies within the
//!   subject's `reach` of the copies' (so no line is drawn under a bridge,
//!   a base or a fillet wider than that). Without layers (a plain mesh) it
//!   is the opaque picture, and [`style_note`] says so.

mod edges;
mod seethrough;

use glam::{Vec2, Vec3};

use crate::colour::palette::{Palette, Rgb};
use crate::error::{Error, Result};
use crate::mesh::TriMesh;
use crate::technique::{Plan, TimeRange};

pub use seethrough::MAX_PEELS;

/// How a preview draws the sculpture (a recipe's `preview_style`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Style {
    /// The finished surface, lit (the default).
    #[default]
    Opaque,
    /// Every copy translucent, so the overlaps and the sequence show.
    SeeThrough,
    /// The finished surface with the creases between copies drawn.
    Edges,
}

impl Style {
    /// Every style's name, as recipes and flags spell them.
    pub const NAMES: &'static [&'static str] = &["opaque", "see-through", "edges"];

    /// The style `name` names.
    ///
    /// # Errors
    /// A name that is none of [`Style::NAMES`].
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "opaque" => Ok(Self::Opaque),
            "see-through" => Ok(Self::SeeThrough),
            "edges" => Ok(Self::Edges),
            _ => Err(Error::Invalid(format!(
                "unknown preview style '{name}': one of {}",
                Self::NAMES.join(", ")
            ))),
        }
    }
}

/// One surface the see-through and edges styles draw on its own: a posed
/// copy of a part, or a file's part (print frame, mm).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Layer {
    /// Its triangles.
    pub mesh: TriMesh,
    /// Its colour.
    pub colour: Rgb,
}

/// A sculpture's posed copies, in time order, for its styled previews.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Copies {
    /// The copies: the plan's solids, earliest first.
    pub layers: Vec<Layer>,
    /// How far (mm) the finished surface may lie from the copies' own.
    pub reach: f32,
}

impl Copies {
    /// Takes `plan`'s solids (leaving it none) as layers in time order
    /// (by each solid's earliest time, then the plan's order), each
    /// coloured by that time along `palette` over `range`.
    pub fn from_plan(plan: &mut Plan, range: TimeRange, palette: &Palette, reach: f32) -> Self {
        let span = range.to - range.from;
        let solids = std::mem::take(&mut plan.solids);
        let mut timed: Vec<(f32, usize, Layer)> = solids
            .into_iter()
            .enumerate()
            .map(|(i, s)| {
                let t = plan.span_of(i).0;
                let u = if span > 0.0 {
                    (t - range.from) / span
                } else {
                    0.5
                };
                let mesh = TriMesh {
                    positions: s
                        .points
                        .chunks_exact(3)
                        .map(|p| [p[0], p[1], p[2]])
                        .collect(),
                    triangles: s
                        .triangles
                        .chunks_exact(3)
                        .map(|t| [t[0], t[1], t[2]])
                        .collect(),
                };
                let colour = palette.at(u);
                (t, i, Layer { mesh, colour })
            })
            .collect();
        timed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        Self {
            layers: timed.into_iter().map(|(_, _, l)| l).collect(),
            reach,
        }
    }

    /// Layers of a file's parts in file order, coloured along `palette`
    /// (none for a file of one part: there is nothing to tell apart).
    pub fn from_parts(parts: Vec<TriMesh>, palette: &Palette) -> Self {
        if parts.len() < 2 {
            return Self::default();
        }
        let n = parts.len() - 1;
        let layers = parts
            .into_iter()
            .enumerate()
            .map(|(i, mesh)| Layer {
                mesh,
                colour: palette.at(i as f32 / n as f32),
            })
            .collect();
        Self { layers, reach: 0.0 }
    }
}

/// What a styled preview draws.
#[derive(Debug, Clone, Copy)]
pub struct Subject<'a> {
    /// The finished surface (what opaque draws; see-through's envelope).
    pub mesh: &'a TriMesh,
    /// One colour per vertex of `mesh`, or grey.
    pub colours: Option<&'a [Rgb]>,
    /// The copies (or parts) in time order; empty for a plain mesh.
    pub layers: &'a [Layer],
    /// How far (mm) `mesh` may lie from the layers' surfaces (edges).
    pub reach: f32,
}

impl<'a> Subject<'a> {
    /// A plain mesh: no layers.
    pub fn plain(mesh: &'a TriMesh, colours: Option<&'a [Rgb]>) -> Self {
        Self {
            mesh,
            colours,
            layers: &[],
            reach: 0.0,
        }
    }

    /// `mesh` with `copies`.
    pub fn with(mesh: &'a TriMesh, colours: Option<&'a [Rgb]>, copies: &'a Copies) -> Self {
        Self {
            mesh,
            colours,
            layers: &copies.layers,
            reach: copies.reach,
        }
    }
}

/// Renders `subject` in `style` (see the module's doc).
///
/// # Errors
/// As [`render_coloured`], or a layer with too many triangles to number.
pub fn render_styled(subject: &Subject, style: Style, view: &View) -> Result<Image> {
    match style {
        Style::Opaque => render_coloured(subject.mesh, subject.colours, view),
        Style::SeeThrough => seethrough::render(subject, view),
        Style::Edges => edges::render(subject, view),
    }
}

/// What `style` could not do for `subject`, in words (a plain mesh has
/// no copies whose creases edges could draw).
pub fn style_note(subject: &Subject, style: Style) -> Option<String> {
    (style == Style::Edges && subject.layers.is_empty()).then(|| {
        "edges needs copies (a sculpture's preview) or a file of several parts; \
         this is one mesh, drawn opaque without creases"
            .to_string()
    })
}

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
    /// Interpolated vertex colours, when there are any.
    colour: Vec<Vec3>,
    /// The triangle nearest at each pixel (`u32::MAX`: none).
    tri: Vec<u32>,
}

/// Calls `f(pixel, w0, w1, w2, depth)` for every pixel centre inside the
/// screen-space triangle `abc` (x, y pixels, z depth), with its
/// barycentric weights; skips degenerate triangles.
fn cover(size: usize, [a, b, c]: [Vec3; 3], mut f: impl FnMut(usize, f32, f32, f32, f32)) {
    let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    if area.abs() < 1e-12 {
        return;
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
            f(y * size + x, w0, w1, w2, w0 * a.z + w1 * b.z + w2 * c.z);
        }
    }
}

/// Rasterises triangles given in screen space (x, y pixels, z depth,
/// smaller nearer), interpolating `normals` and `colours` (per vertex, or
/// empty for none).
fn raster(
    size: usize,
    pts: &[Vec3],
    normals: &[Vec3],
    colours: &[Vec3],
    tris: &[[u32; 3]],
) -> Raster {
    let mut r = Raster {
        depth: vec![f32::INFINITY; size * size],
        normal: vec![Vec3::ZERO; size * size],
        colour: if colours.is_empty() {
            Vec::new()
        } else {
            vec![Vec3::ZERO; size * size]
        },
        tri: vec![u32::MAX; size * size],
    };
    for (ti, t) in tris.iter().enumerate() {
        cover(size, t.map(|i| pts[i as usize]), |k, w0, w1, w2, z| {
            if z < r.depth[k] {
                r.depth[k] = z;
                r.tri[k] = ti as u32;
                if !normals.is_empty() {
                    let [na, nb, nc] = t.map(|i| normals[i as usize]);
                    r.normal[k] = (na * w0 + nb * w1 + nc * w2).normalize_or_zero();
                }
                if !colours.is_empty() {
                    let [ca, cb, cc] = t.map(|i| colours[i as usize]);
                    r.colour[k] = ca * w0 + cb * w1 + cc * w2;
                }
            }
        });
    }
    r
}

/// Renders a preview of `mesh` (print frame: millimetres, +Z up).
///
/// # Errors
/// An empty mesh or a view with zero pixels.
pub fn render(mesh: &TriMesh, view: &View) -> Result<Image> {
    render_coloured(mesh, None, view)
}

/// As [`render`], with `colours` (one per vertex) in place of the grey:
/// each pixel's colour is interpolated from its triangle's corners like its
/// normal, then shaded the same way.
///
/// # Errors
/// As [`render`], or not one colour per vertex.
pub fn render_coloured(mesh: &TriMesh, colours: Option<&[Rgb]>, view: &View) -> Result<Image> {
    Ok(opaque(mesh, colours, view)?.0)
}

/// The opaque picture, with the object's depth at every pixel (infinite
/// where it is not) and the stage it was lit on.
fn opaque(
    mesh: &TriMesh,
    colours: Option<&[Rgb]>,
    view: &View,
) -> Result<(Image, Vec<f32>, Stage)> {
    check_subject(mesh, colours, view)?;
    let albedo = albedo_of(colours);
    let stage = Stage::new(mesh, view);
    let size = stage.camera.size;
    let normals = vertex_normals(mesh);
    let screen = stage.camera.screen(&mesh.positions);
    let object = raster(size, &screen, &normals, &albedo, &mesh.triangles);
    let mut rgb = vec![0u8; size * size * 3];
    let mut covered = 0u64;
    for y in 0..size {
        for x in 0..size {
            let k = y * size + x;
            let colour = if object.depth[k].is_finite() {
                covered += 1;
                let albedo = object.colour.get(k).copied().unwrap_or(BASE);
                stage.lit(object.normal[k], albedo)
            } else {
                stage.ground.behind(&stage.camera, x, y)
            };
            put(&mut rgb, k, colour);
        }
    }
    let image = Image {
        size: view.pixels,
        rgb,
        covered,
    };
    Ok((image, object.depth, stage))
}

/// Writes `colour` (0..1 per channel) as pixel `k`'s bytes.
fn put(rgb: &mut [u8], k: usize, colour: Vec3) {
    for c in 0..3 {
        rgb[k * 3 + c] = (colour[c].clamp(0.0, 1.0) * 255.0).round() as u8;
    }
}

/// The grey albedo of an uncoloured mesh.
const BASE: Vec3 = Vec3::new(0.80, 0.74, 0.66);

/// Refuses an empty mesh, a picture size outside 1..=8192, or colours that
/// are not one per vertex.
fn check_subject(mesh: &TriMesh, colours: Option<&[Rgb]>, view: &View) -> Result<()> {
    if mesh.triangles.is_empty() || view.pixels == 0 || view.pixels > 8192 {
        return Err(Error::Invalid(
            "nothing to render (empty mesh or a picture size outside 1..=8192)".into(),
        ));
    }
    if let Some(c) = colours.filter(|c| c.len() != mesh.positions.len()) {
        return Err(Error::Invalid(format!(
            "{} colours for a mesh of {} vertices: give one colour per vertex",
            c.len(),
            mesh.positions.len()
        )));
    }
    Ok(())
}

/// sRGB bytes as 0..1 albedos (empty for none).
fn albedo_of(colours: Option<&[Rgb]>) -> Vec<Vec3> {
    colours
        .unwrap_or_default()
        .iter()
        .map(|c| Vec3::from(c.map(|v| f32::from(v) / 255.0)))
        .collect()
}

/// The camera, the lights and the ground a mesh is shown on: framed on
/// the mesh's bounding box.
struct Stage {
    camera: Camera,
    key: Vec3,
    fill: Vec3,
    ground: Ground,
}

impl Stage {
    fn new(mesh: &TriMesh, view: &View) -> Self {
        let (lo, hi) = mesh.bounds();
        let (lo, hi) = (Vec3::from(lo), Vec3::from(hi));
        let centre = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-6);
        let camera = Camera::new(view, centre, radius);
        let key = Vec3::new(-0.45, -0.6, 0.95).normalize();
        let fill = Vec3::new(0.7, 0.2, 0.4).normalize();
        let ground = Ground::new(mesh, key, centre, radius * 4.0, lo.z);
        Self {
            camera,
            key,
            fill,
            ground,
        }
    }

    /// `albedo` lit at a surface of normal `n` (turned to face the eye).
    fn lit(&self, n: Vec3, albedo: Vec3) -> Vec3 {
        let n = if n.dot(self.camera.eye) < 0.0 { -n } else { n };
        let light = 0.22 + 0.7 * n.dot(self.key).max(0.0) + 0.25 * n.dot(self.fill).max(0.0);
        albedo * light.min(1.25)
    }
}

/// Smooth vertex normals (area weighted).
fn vertex_normals(mesh: &TriMesh) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; mesh.positions.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| Vec3::from(mesh.positions[i as usize]));
        let n = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    normals.iter_mut().for_each(|n| *n = n.normalize_or_zero());
    normals
}

/// The orthographic camera: it looks along -`eye` at `centre`.
struct Camera {
    size: usize,
    centre: Vec3,
    eye: Vec3,
    right: Vec3,
    up: Vec3,
    /// Pixels per millimetre.
    scale: f32,
}

impl Camera {
    fn new(view: &View, centre: Vec3, radius: f32) -> Self {
        let size = view.pixels as usize;
        let (az, el) = (view.azimuth.to_radians(), view.elevation.to_radians());
        // Eye from the front (-Y) rotated by azimuth.
        let eye = Vec3::new(az.sin() * el.cos(), -az.cos() * el.cos(), el.sin());
        let right = Vec3::Z.cross(eye).normalize();
        let up = eye.cross(right);
        Self {
            size,
            centre,
            eye,
            right,
            up,
            scale: size as f32 / (2.3 * radius),
        }
    }

    /// Screen space: x, y in pixels, z depth (smaller nearer).
    fn to_screen(&self, p: Vec3) -> Vec3 {
        let d = p - self.centre;
        Vec3::new(
            self.size as f32 * 0.5 + d.dot(self.right) * self.scale,
            self.size as f32 * 0.5 - d.dot(self.up) * self.scale,
            -d.dot(self.eye),
        )
    }

    /// Every point in screen space.
    fn screen(&self, points: &[[f32; 3]]) -> Vec<Vec3> {
        points
            .iter()
            .map(|&p| self.to_screen(Vec3::from(p)))
            .collect()
    }
}

/// Side of the shadow map in cells.
const SHADOW_RES: usize = 512;

/// Shadow-map coordinates (in cells) of a point `g` on the ground, for a map
/// of side `span` millimetres centred under `centre`.
fn shadow_cell(centre: Vec3, span: f32, g: Vec3) -> (f32, f32) {
    let half = span * 0.5;
    (
        (g.x - centre.x + half) / span * SHADOW_RES as f32,
        (g.y - centre.y + half) / span * SHADOW_RES as f32,
    )
}

/// The ground plane under the object, with its shadow: the mesh projected
/// onto the ground along the key light.
struct Ground {
    shadow: Raster,
    centre: Vec3,
    /// Side of the square the shadow map covers, in millimetres.
    span: f32,
    z: f32,
}

impl Ground {
    fn new(mesh: &TriMesh, key: Vec3, centre: Vec3, span: f32, z: f32) -> Self {
        let pts: Vec<Vec3> = mesh
            .positions
            .iter()
            .map(|&p| {
                let p = Vec3::from(p);
                let (u, v) = shadow_cell(centre, span, p - key * ((p.z - z) / key.z));
                Vec3::new(u, v, 0.0)
            })
            .collect();
        Self {
            shadow: raster(SHADOW_RES, &pts, &[], &[], &mesh.triangles),
            centre,
            span,
            z,
        }
    }

    /// The colour behind the object at pixel (`x`, `y`): the ray through the
    /// pixel meets the floor (shadowed or not), or else the sky.
    fn behind(&self, camera: &Camera, x: usize, y: usize) -> Vec3 {
        let size = camera.size;
        let sx = (x as f32 + 0.5 - size as f32 * 0.5) / camera.scale;
        let sy = -(y as f32 + 0.5 - size as f32 * 0.5) / camera.scale;
        let origin = camera.centre + camera.right * sx + camera.up * sy;
        let sky = Vec3::new(0.93, 0.94, 0.96) - Vec3::splat(0.12) * (y as f32 / size as f32);
        let eye = camera.eye;
        if eye.z > 1e-3 {
            let g = origin - eye * ((origin.z - self.z) / eye.z);
            let (u, v) = shadow_cell(self.centre, self.span, g);
            let (gx, gy) = (u as isize, v as isize);
            let inside =
                (0..SHADOW_RES as isize).contains(&gx) && (0..SHADOW_RES as isize).contains(&gy);
            let fade =
                (1.0 - ((g - self.centre).truncate().length() / (self.span * 0.5))).clamp(0.0, 1.0);
            let floor = Vec3::new(0.86, 0.86, 0.84) * (0.75 + 0.25 * fade);
            if inside && self.shadow.depth[gy as usize * SHADOW_RES + gx as usize].is_finite() {
                floor * 0.62
            } else {
                floor
            }
        } else {
            sky
        }
    }
}

impl Image {
    /// PNG bytes.
    ///
    /// # Errors
    /// Encoder failure.
    pub fn png_bytes(&self) -> Result<Vec<u8>> {
        encode_png(self.size, self.size, &self.rgb)
    }

    /// Fraction of pixels covered by the object.
    pub fn coverage(&self) -> f64 {
        self.covered as f64 / (f64::from(self.size) * f64::from(self.size))
    }
}

/// PNG bytes of a `width` x `height` RGB picture (rows from the top), as
/// [`Image::png_bytes`] writes them: deterministic, 8-bit RGB.
///
/// # Errors
/// `rgb` is not `width * height * 3` bytes, or the encoder fails.
pub fn encode_png(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>> {
    if rgb.len() as u64 != u64::from(width) * u64::from(height) * 3 {
        return Err(Error::Invalid(format!(
            "PNG: {} bytes for a {width} x {height} RGB picture",
            rgb.len()
        )));
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc
            .write_header()
            .map_err(|e| Error::Invalid(format!("PNG: {e}")))?;
        w.write_image_data(rgb)
            .map_err(|e| Error::Invalid(format!("PNG: {e}")))?;
    }
    Ok(out)
}
