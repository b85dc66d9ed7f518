//! The convex hull of a handful of points (a triangle at two times: six),
//! as a closed, outward-facing triangle mesh, for rasterising by winding
//! number: inside it the winding number is exactly one.
//!
//! Brute force over the point triples (twenty for six points), each
//! supporting plane kept once by the set of points on it, its polygon
//! ordered around the plane's normal and fanned. The result is checked
//! (every edge met once in each direction, positive volume); a hull that
//! fails, through rounding in near-degenerate cases, is `None`, as is a flat
//! or empty one, and the caller falls back on [`tetrahedra`].

use glam::DVec3;

/// Triangles (indices into `points`) of the convex hull of `points` (at
/// most 16), outward-facing; `None` when the points are (within rounding)
/// coplanar, or when rounding made the faces disagree.
pub fn convex_hull(points: &[DVec3]) -> Option<Vec<[usize; 3]>> {
    assert!(points.len() <= 16, "convex_hull is for a handful of points");
    let scale = points
        .iter()
        .flat_map(|p| p.to_array())
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .max(1e-30);
    let extent = bounds_extent(points);
    if extent <= 1e-12 * scale {
        return None;
    }
    let tol = 1e-9 * extent;
    // Distinct points only (a vertex that did not move is one point).
    let mut distinct: Vec<usize> = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        if distinct.iter().all(|&j| points[j].distance(*p) > tol) {
            distinct.push(i);
        }
    }
    if distinct.len() < 4 {
        return None;
    }
    let mut faces: Vec<(u32, DVec3)> = Vec::new();
    let d = &distinct;
    for a in 0..d.len() {
        for b in a + 1..d.len() {
            for c in b + 1..d.len() {
                let (pa, pb, pc) = (points[d[a]], points[d[b]], points[d[c]]);
                let n = (pb - pa).cross(pc - pa);
                if n.length() <= 1e-12 * extent * extent {
                    continue;
                }
                let n = n.normalize();
                let (mut above, mut below, mut mask) = (false, false, 0u32);
                for &m in d {
                    let s = n.dot(points[m] - pa);
                    if s > tol {
                        above = true;
                    } else if s < -tol {
                        below = true;
                    } else {
                        mask |= 1 << m;
                    }
                }
                let outward = match (above, below) {
                    (false, false) => return None, // all coplanar
                    (true, true) => continue,
                    (false, true) => n,
                    (true, false) => -n,
                };
                if !faces
                    .iter()
                    .any(|&(m, o)| m == mask && o.dot(outward) > 0.0)
                {
                    faces.push((mask, outward));
                }
            }
        }
    }
    let mut tris = Vec::new();
    for (mask, normal) in faces {
        let on: Vec<usize> = (0..points.len()).filter(|m| mask & (1 << m) != 0).collect();
        let centre = on.iter().map(|&m| points[m]).sum::<DVec3>() / on.len() as f64;
        let u = (points[on[0]] - centre).normalize_or_zero();
        let w = normal.cross(u);
        let flat: Vec<(f64, f64, usize)> = on
            .iter()
            .map(|&m| {
                let q = points[m] - centre;
                (q.dot(u), q.dot(w), m)
            })
            .collect();
        let ring = strict_hull_2d(flat, tol * extent);
        for k in 1..ring.len().saturating_sub(1) {
            tris.push([ring[0], ring[k], ring[k + 1]]);
        }
    }
    is_closed_and_positive(points, &tris).then_some(tris)
}

/// The three tetrahedra of the prism `a0 b0 c0 / a1 b1 c1` (points 0-2 and
/// 3-5), each outward-facing (a flat one left out): together they hold
/// every point of the triangle moving linearly between its two positions
/// up to the twist of its sides. Used where [`convex_hull`] gives up.
pub fn tetrahedra(points: &[DVec3; 6]) -> Vec<[usize; 3]> {
    let mut out = Vec::new();
    for t in [[0, 1, 2, 3], [1, 2, 3, 4], [2, 3, 4, 5]] {
        let [a, b, c, d] = t.map(|i| points[i]);
        let v = (b - a).cross(c - a).dot(d - a);
        if v.abs() <= 1e-12 * bounds_extent(points).powi(3) {
            continue;
        }
        let [i, j, k, l] = t;
        // Faces outward when the tetrahedron (a, b, c, d) is positive.
        let faces = [[i, k, j], [i, j, l], [j, k, l], [k, i, l]];
        for f in faces {
            out.push(if v > 0.0 { f } else { [f[0], f[2], f[1]] });
        }
    }
    out
}

/// The corners of the 2D convex hull of `pts` (x, y, index), counter-
/// clockwise, points on its edges or inside left out (Andrew's monotone
/// chain; `tol` is the least doubled area of a corner).
fn strict_hull_2d(mut pts: Vec<(f64, f64, usize)>, tol: f64) -> Vec<usize> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let cross = |o: (f64, f64, usize), a: (f64, f64, usize), b: (f64, f64, usize)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64, usize)> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let order: Vec<(f64, f64, usize)> = if pass == 0 {
            pts.clone()
        } else {
            pts.iter().rev().copied().collect()
        };
        for p in order {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= tol
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull.into_iter().map(|p| p.2).collect()
}

fn bounds_extent(points: &[DVec3]) -> f64 {
    let (lo, hi) = points.iter().fold(
        (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
        |(a, b), p| (a.min(*p), b.max(*p)),
    );
    (hi - lo).max_element()
}

/// Every directed edge matched by its reverse exactly once, and a positive
/// enclosed volume.
fn is_closed_and_positive(points: &[DVec3], tris: &[[usize; 3]]) -> bool {
    let mut edges: Vec<(usize, usize)> = tris
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .collect();
    edges.sort_unstable();
    if edges.windows(2).any(|w| w[0] == w[1]) {
        return false;
    }
    if edges
        .iter()
        .any(|&(a, b)| edges.binary_search(&(b, a)).is_err())
    {
        return false;
    }
    let volume: f64 = tris
        .iter()
        .map(|t| points[t[0]].dot(points[t[1]].cross(points[t[2]])))
        .sum();
    volume > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn volume(points: &[DVec3], tris: &[[usize; 3]]) -> f64 {
        tris.iter()
            .map(|t| points[t[0]].dot(points[t[1]].cross(points[t[2]])) / 6.0)
            .sum()
    }

    #[test]
    fn a_translated_triangle_gives_its_prism() {
        let t = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        let up = DVec3::new(0.0, 0.0, 2.0);
        let pts: Vec<DVec3> = t.iter().copied().chain(t.iter().map(|p| *p + up)).collect();
        let h = convex_hull(&pts).unwrap();
        // Two triangles and three quads (two triangles each), coplanar
        // points sharing one face each.
        assert_eq!(h.len(), 8);
        assert!((volume(&pts, &h) - 1.0).abs() < 1e-12);
        let tets = tetrahedra(&pts.clone().try_into().unwrap());
        assert!((volume(&pts, &tets) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_twisted_triangle_is_held_and_flat_or_still_ones_are_none() {
        let t = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        let (s, c) = 0.7f64.sin_cos();
        let turned: Vec<DVec3> = t
            .iter()
            .map(|p| DVec3::new(c * p.x - s * p.y, s * p.x + c * p.y, 0.5 + p.x))
            .collect();
        let pts: Vec<DVec3> = t.iter().copied().chain(turned).collect();
        let h = convex_hull(&pts).unwrap();
        let v = volume(&pts, &h);
        assert!(v > 0.0);
        // The hull holds the triangle at every instant of a linear motion.
        for k in 1..10 {
            let u = f64::from(k) / 10.0;
            for (i, j, l) in [(0.2, 0.3, 0.5), (1.0, 0.0, 0.0), (0.0, 0.5, 0.5)] {
                let p = (0..3)
                    .map(|q| {
                        let w: f64 = [i, j, l][q];
                        w * (pts[q] * (1.0 - u) + pts[q + 3] * u)
                    })
                    .sum::<DVec3>();
                for f in &h {
                    let n = (pts[f[1]] - pts[f[0]]).cross(pts[f[2]] - pts[f[0]]);
                    assert!(n.dot(p - pts[f[0]]) <= 1e-9, "{p} outside the hull");
                }
            }
        }
        // Sliding within its own plane: flat.
        let slid: Vec<DVec3> = t
            .iter()
            .copied()
            .chain(t.iter().map(|p| *p + DVec3::new(0.3, 0.2, 0.0)))
            .collect();
        assert!(convex_hull(&slid).is_none());
        let still: Vec<DVec3> = t.iter().chain(t.iter()).copied().collect();
        assert!(convex_hull(&still).is_none());
    }

    #[test]
    fn random_point_sets_give_closed_hulls_holding_every_point() {
        let mut rng = crate::technique::exploded::Rng::new(3);
        for _ in 0..2000 {
            let pts: Vec<DVec3> = (0..6)
                .map(|_| {
                    DVec3::new(rng.unit().into(), rng.unit().into(), rng.unit().into()) * 10.0 - 5.0
                })
                .collect();
            let h = convex_hull(&pts).expect("random points are not flat");
            assert!(volume(&pts, &h) > 0.0);
            for p in &pts {
                for f in &h {
                    let n = (pts[f[1]] - pts[f[0]]).cross(pts[f[2]] - pts[f[0]]);
                    assert!(n.dot(*p - pts[f[0]]) <= 1e-9);
                }
            }
        }
    }
}
