//! The see-through style: every layer translucent, composited in depth
//! order by depth peeling (see [`super`]'s doc).
//!
//! Guarantees: exact depth order (every pass takes, at each pixel, the
//! nearest fragment strictly behind the last one, ordered by depth then by
//! triangle number, so coincident surfaces are taken one after the other and
//! never twice); the same subject and view give the same bytes; memory is a
//! few picture-sized buffers and the layers' screen positions, whatever the
//! depth complexity. Limits: at most [`MAX_PEELS`] surfaces a pixel (what
//! lies behind them shows as the background would); a pixel stops once
//! less than [`CLEAR`] of the background would show through it.

use glam::Vec3;

use super::{BASE, Image, Stage, Subject, View, albedo_of, check_subject, cover, put};
use crate::error::{Error, Result};

/// The most surfaces composited at one pixel.
pub const MAX_PEELS: usize = 32;

/// A pixel whose transmittance falls below this is finished.
const CLEAR: f32 = 1.0 / 256.0;

/// Opacity of a layer's faces turned to the eye (those turned away take
/// half), and of a plain mesh drawn alone.
const LAYER_ALPHA: f32 = 0.3;

/// Opacity of the finished mesh drawn as an envelope over the layers.
const ENVELOPE_ALPHA: f32 = 0.12;

/// Every surface to composite, in screen space, one list.
struct Surfaces {
    screen: Vec<Vec3>,
    normal: Vec<Vec3>,
    albedo: Vec<Vec3>,
    tris: Vec<[u32; 3]>,
    /// Opacity of each triangle's faces turned to the eye.
    alpha: Vec<f32>,
}

impl Surfaces {
    /// The layers, then (faint) the finished mesh; or the mesh alone.
    fn of(subject: &Subject, stage: &Stage) -> Result<Self> {
        let mut s = Surfaces {
            screen: Vec::new(),
            normal: Vec::new(),
            albedo: Vec::new(),
            tris: Vec::new(),
            alpha: Vec::new(),
        };
        for l in subject.layers {
            let c = albedo_of(Some(&[l.colour]))[0];
            s.add(
                &l.mesh,
                &vec![c; l.mesh.positions.len()],
                LAYER_ALPHA,
                stage,
            )?;
        }
        let mut albedo = albedo_of(subject.colours);
        if albedo.is_empty() {
            albedo = vec![BASE; subject.mesh.positions.len()];
        }
        let alpha = if subject.layers.is_empty() {
            LAYER_ALPHA
        } else {
            ENVELOPE_ALPHA
        };
        s.add(subject.mesh, &albedo, alpha, stage)?;
        Ok(s)
    }

    fn add(
        &mut self,
        mesh: &crate::mesh::TriMesh,
        albedo: &[Vec3],
        alpha: f32,
        stage: &Stage,
    ) -> Result<()> {
        let base = self.screen.len();
        let total = base as u64 + mesh.positions.len() as u64;
        let tris = self.tris.len() as u64 + mesh.triangles.len() as u64;
        if total >= u64::from(u32::MAX) || tris >= u64::from(u32::MAX) {
            return Err(Error::Invalid(
                "see-through preview: more than 2^32 vertices or triangles in all".into(),
            ));
        }
        self.screen.extend(stage.camera.screen(&mesh.positions));
        self.normal.extend(super::vertex_normals(mesh));
        self.albedo.extend_from_slice(albedo);
        let b = base as u32;
        self.tris
            .extend(mesh.triangles.iter().map(|t| t.map(|i| i + b)));
        self.alpha
            .extend(std::iter::repeat_n(alpha, mesh.triangles.len()));
        Ok(())
    }
}

/// A fragment: depth, triangle and two barycentric weights.
#[derive(Clone, Copy)]
struct Fragment {
    z: f32,
    tri: u32,
    w0: f32,
    w1: f32,
}

const NONE: Fragment = Fragment {
    z: f32::INFINITY,
    tri: u32::MAX,
    w0: 0.0,
    w1: 0.0,
};

/// `(z, tri)` comes after `(pz, ptri)`: deeper, or as deep and later.
fn after(z: f32, tri: u32, pz: f32, ptri: u32) -> bool {
    z > pz || (z == pz && tri > ptri)
}

/// One pass: at every pixel, the nearest fragment after `last`.
fn peel(size: usize, s: &Surfaces, last: &[(f32, u32)], out: &mut [Fragment]) {
    out.fill(NONE);
    for (ti, t) in s.tris.iter().enumerate() {
        let ti = ti as u32;
        cover(size, t.map(|i| s.screen[i as usize]), |k, w0, w1, _, z| {
            let (pz, pt) = last[k];
            let o = out[k];
            if after(z, ti, pz, pt) && after(o.z, o.tri, z, ti) {
                out[k] = Fragment { z, tri: ti, w0, w1 };
            }
        });
    }
}

/// The fragment's colour, lit, and its opacity.
fn shade(s: &Surfaces, stage: &Stage, f: Fragment) -> (Vec3, f32) {
    let t = s.tris[f.tri as usize];
    let w = [f.w0, f.w1, 1.0 - f.w0 - f.w1];
    let (mut n, mut c) = (Vec3::ZERO, Vec3::ZERO);
    for (i, &v) in t.iter().enumerate() {
        n += s.normal[v as usize] * w[i];
        c += s.albedo[v as usize] * w[i];
    }
    let n = n.normalize_or_zero();
    let alpha = s.alpha[f.tri as usize];
    let alpha = if n.dot(stage.camera.eye) < 0.0 {
        alpha * 0.5
    } else {
        alpha
    };
    (stage.lit(n, c), alpha)
}

/// The see-through picture of `subject`.
pub(super) fn render(subject: &Subject, view: &View) -> Result<Image> {
    check_subject(subject.mesh, subject.colours, view)?;
    let stage = Stage::new(subject.mesh, view);
    let size = stage.camera.size;
    let s = Surfaces::of(subject, &stage)?;
    let n = size * size;
    let mut last = vec![(f32::NEG_INFINITY, 0u32); n];
    let mut colour = vec![Vec3::ZERO; n];
    let mut through = vec![1.0f32; n];
    let mut frags = vec![NONE; n];
    let mut covered = vec![false; n];
    for _ in 0..MAX_PEELS {
        peel(size, &s, &last, &mut frags);
        let mut found = false;
        for k in 0..n {
            let f = frags[k];
            if f.tri == u32::MAX {
                // Nothing behind: nothing in a later pass either.
                last[k] = (f32::INFINITY, u32::MAX);
                continue;
            }
            found = true;
            covered[k] = true;
            let (c, a) = shade(&s, &stage, f);
            colour[k] += c * (through[k] * a);
            through[k] *= 1.0 - a;
            last[k] = if through[k] < CLEAR {
                (f32::INFINITY, u32::MAX)
            } else {
                (f.z, f.tri)
            };
        }
        if !found {
            break;
        }
    }
    let mut rgb = vec![0u8; n * 3];
    for y in 0..size {
        for x in 0..size {
            let k = y * size + x;
            let behind = stage.ground.behind(&stage.camera, x, y);
            put(&mut rgb, k, colour[k] + behind * through[k]);
        }
    }
    Ok(Image {
        size: view.pixels,
        rgb,
        covered: covered.iter().filter(|&&c| c).count() as u64,
    })
}
