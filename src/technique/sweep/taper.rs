//! The comet's tail: the solid at each sample offset inward by the taper
//! times its normalised age, so the trace thins towards its oldest (or,
//! with [`TaperTo::End`], its newest) end.
//!
//! Each vertex moves in along its normal (the area-weighted mean of its
//! triangles'); between samples the sweep interpolates, so the offset
//! grows linearly with age. **Never below the printable wall**: a vertex
//! moves in by at most half the wall it stands on less half `min_wall`
//! (the wall measured by a ray from the vertex inward to the other side), so
//! a limb thinner than the taper keeps a `min_wall`-thick core, and no part
//! of the solid turns inside out. Where that limits the offset, it is
//! counted and the report says so.

use glam::DVec3;

use crate::compose::Solid;
use crate::mesh::TriMesh;
use crate::mesh::bins::Bins;

/// Which end of the trace is thin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaperTo {
    /// The start of the range (the oldest part: a comet's tail).
    #[default]
    Start,
    /// The end of the range.
    End,
}

/// What tapering one solid did.
#[derive(Debug, Clone, Copy, Default)]
pub struct Tapered {
    /// Vertices whose offset the wall limited.
    pub clamped: usize,
    /// The largest offset given up to the wall (mm).
    pub shortfall: f64,
}

/// Moves every vertex of the closed solid `s` inward by `offset` mm, less
/// where the wall it stands on is thinner than `2 offset + min_wall`.
pub fn offset_inward(s: &mut Solid, offset: f64, min_wall: f64) -> Tapered {
    let mut out = Tapered::default();
    if offset <= 0.0 || s.triangles.is_empty() {
        return out;
    }
    let n = s.points.len() / 3;
    let p: Vec<DVec3> = (0..n as u32).map(|i| s.point(i)).collect();
    let mut normals = vec![DVec3::ZERO; n];
    for t in s.triangles.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| p[i as usize]);
        let w = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += w;
        }
    }
    let mesh = s.to_mesh();
    let bins = Bins::new(&mesh, 0.0, 2.0);
    let reach = 2.0 * offset + min_wall;
    let moved: Vec<(DVec3, f64)> = {
        use rayon::prelude::*;
        (0..n)
            .into_par_iter()
            .map(|i| {
                let Some(normal) = normals[i].try_normalize() else {
                    return (p[i], 0.0);
                };
                let wall = wall_below(&mesh, &bins, &p, i as u32, -normal, reach);
                let allowed = (0.5 * (wall - min_wall)).max(0.0);
                let d = offset.min(allowed);
                (p[i] - normal * d, offset - d)
            })
            .collect()
    };
    for (i, (q, short)) in moved.into_iter().enumerate() {
        if short > 1e-9 * offset {
            out.clamped += 1;
            out.shortfall = out.shortfall.max(short);
        }
        s.points[3 * i..3 * i + 3].copy_from_slice(&q.as_vec3().to_array());
    }
    out
}

/// The distance from vertex `v` along `dir` to where the ray leaves the
/// solid (a triangle facing along the ray, not one of `v`'s own), or
/// `reach` if it does not within that.
fn wall_below(mesh: &TriMesh, bins: &Bins, p: &[DVec3], v: u32, dir: DVec3, reach: f64) -> f64 {
    let o = p[v as usize];
    let mut best = reach;
    bins.march(o, dir, reach, |t| {
        let tri = mesh.triangles[t as usize];
        if tri.contains(&v) {
            return best;
        }
        let corners = tri.map(|i| p[i as usize]);
        if let Some((d, normal)) = crate::mesh::thickness::ray_hit(o, dir, corners)
            && d > 0.0
            && normal.dot(dir) > 0.0
        {
            best = best.min(d);
        }
        best
    });
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball(r: f32) -> Solid {
        let s = crate::synth::Shape::icosphere(r, 3);
        Solid {
            points: s.positions.iter().flatten().copied().collect(),
            triangles: s.indices.clone(),
            closed: true,
            ..Solid::default()
        }
    }

    fn radii(s: &Solid) -> (f32, f32) {
        s.points
            .chunks_exact(3)
            .map(|q| glam::Vec3::from_slice(q).length())
            .fold((f32::MAX, 0.0f32), |(a, b), r| (a.min(r), b.max(r)))
    }

    #[test]
    fn a_ball_shrinks_by_the_offset_until_the_wall_stops_it() {
        let mut s = ball(10.0);
        let t = offset_inward(&mut s, 3.0, 0.8);
        assert_eq!(t.clamped, 0);
        let (lo, hi) = radii(&s);
        assert!(
            (lo - 7.0).abs() < 0.05 && (hi - 7.0).abs() < 0.05,
            "{lo} {hi}"
        );
        // Asked for more than the ball has: a core of half the wall is left.
        let mut s = ball(10.0);
        let t = offset_inward(&mut s, 30.0, 0.8);
        assert_eq!(t.clamped, s.points.len() / 3);
        let (lo, hi) = radii(&s);
        assert!(lo > 0.3 && hi < 0.5, "{lo} {hi}");
        assert!((t.shortfall - (30.0 - 9.6)).abs() < 0.1, "{t:?}");
    }
}
