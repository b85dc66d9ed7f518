//! Wall thickness measured on the mesh itself: from the centre of each
//! triangle a ray goes inward along its normal, and the first surface it
//! leaves through is the other side of the wall (a one-ray shape-diameter
//! test). Exact at any thickness, so it finds the sheets too thin for a voxel
//! probe to see (a 0.2 mm plate vanishes from a 0.27 mm grid).
//!
//! Limits: one ray per triangle, so a wall is seen only where some triangle
//! faces across it; a ray whose first hit faces it (the mesh crosses itself,
//! or two shells overlap) says nothing.
//!
//! Only sheets are reported: thin triangles are joined into regions through
//! shared vertices, and a region under `2 limit²` in area is a point, not a
//! wall. The tip of any cone is thinner than the limit somewhere, but one of
//! half-angle 20° or more is thin only over about `limit²` and prints (the
//! slicer blunts it); a plate, a fin, a knife edge or a long spike is kept.

use glam::DVec3;
use rayon::prelude::*;

use super::TriMesh;
use super::bins::Bins;
use crate::raster::floor_i;

/// Where a ray crossed a wall thinner than the limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThinSpan {
    /// The triangle the ray started from.
    pub triangle: u32,
    /// Wall thickness along the ray (mesh units).
    pub thickness: f32,
    /// The middle of the span, inside the wall.
    pub middle: [f32; 3],
}

/// Möller–Trumbore: the distance along `dir` (unit) from `o` to triangle
/// `t`, and the triangle's unnormalised normal, if the ray hits it.
pub(crate) fn ray_hit(o: DVec3, dir: DVec3, t: [DVec3; 3]) -> Option<(f64, DVec3)> {
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let pv = dir.cross(e2);
    let det = e1.dot(pv);
    if det.abs() < 1e-18 * e1.length_squared().max(e2.length_squared()) {
        return None; // parallel to the plane
    }
    let inv = 1.0 / det;
    let s = o - t[0];
    let u = s.dot(pv) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some((e2.dot(q) * inv, e1.cross(e2)))
}

/// The thin walls of a mesh.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ThinWalls {
    /// Every span under the limit, in the regions kept.
    pub spans: Vec<ThinSpan>,
    /// The thinnest region's median thickness: a plate's thickness, the
    /// middle of a wedge's (whose edge itself tends to zero).
    pub thinnest: Option<f32>,
}

/// Every wall thinner than `limit` that an inward ray from a triangle's
/// centre crosses, grouped as described in the module docs.
pub fn thin_walls(mesh: &TriMesh, limit: f32) -> ThinWalls {
    thin_walls_from(mesh, limit, &vec![true; mesh.triangles.len()])
}

/// [`thin_walls`] with rays from the triangles marked in `from` only (the
/// ones another test could not judge); only the triangles such a ray can
/// reach are searched, so the cost follows the marked ones.
pub fn thin_walls_from(mesh: &TriMesh, limit: f32, from: &[bool]) -> ThinWalls {
    if limit.is_nan() || limit <= 0.0 || !from.contains(&true) {
        return ThinWalls::default();
    }
    if from.iter().all(|f| *f) {
        return rays(mesh, f64::from(limit), from);
    }
    let reach = reachable(mesh, f64::from(limit), from);
    if reach.len() == mesh.triangles.len() {
        return rays(mesh, f64::from(limit), from);
    }
    let sub = TriMesh {
        positions: mesh.positions.clone(),
        triangles: reach.iter().map(|&t| mesh.triangles[t as usize]).collect(),
    };
    let sub_from: Vec<bool> = reach.iter().map(|&t| from[t as usize]).collect();
    rays(&sub, f64::from(limit), &sub_from)
}

/// The triangles whose boxes come within about `limit` of a marked one's.
fn reachable(mesh: &TriMesh, limit: f64, from: &[bool]) -> Vec<u32> {
    // Each vertex's cell, once: a cell is monotonic in each coordinate, so
    // a box's cells are the least and greatest of its corners' cells.
    let cells: Vec<glam::I64Vec3> = mesh
        .positions
        .par_iter()
        .map(|p| {
            let c = DVec3::from(p.map(f64::from)) / limit;
            glam::I64Vec3::new(floor_i(c.x), floor_i(c.y), floor_i(c.z))
        })
        .collect();
    let boxes = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| cells[i as usize]);
        (a.min(b).min(c), a.max(b).max(c))
    };
    let marked_boxes: Vec<(glam::I64Vec3, glam::I64Vec3)> = mesh
        .triangles
        .iter()
        .zip(from)
        .filter(|(_, f)| **f)
        .map(|(t, _)| {
            let (lo, hi) = boxes(t);
            (lo - glam::I64Vec3::ONE, hi + glam::I64Vec3::ONE)
        })
        .collect();
    let marked = Cells::of(&marked_boxes);
    (0..mesh.triangles.len() as u32)
        .into_par_iter()
        .filter(|&t| {
            let (lo, hi) = boxes(&mesh.triangles[t as usize]);
            let span = hi - lo + glam::I64Vec3::ONE;
            span.x * span.y * span.z > 64 || marked.any_in(lo, hi)
        })
        .collect()
}

/// A set of cells: one bit a cell over the marked cells' range when that is
/// small (the usual case: a lookup is a load, not a hash), a hash set
/// otherwise.
enum Cells {
    Dense {
        lo: glam::I64Vec3,
        n: glam::I64Vec3,
        bits: Vec<u64>,
    },
    Sparse(std::collections::HashSet<glam::I64Vec3, super::bins::BuildKeyHasher>),
}

/// The most cells [`Cells::Dense`] covers (8 MB of bits).
const DENSE_CELLS: i64 = 1 << 26;

impl Cells {
    /// The union of the boxes of cells `lo..=hi`.
    fn of(boxes: &[(glam::I64Vec3, glam::I64Vec3)]) -> Self {
        Self::of_at_most(boxes, DENSE_CELLS)
    }

    /// [`Cells::of`], dense only up to `dense_cells` cells.
    fn of_at_most(boxes: &[(glam::I64Vec3, glam::I64Vec3)], dense_cells: i64) -> Self {
        if boxes.is_empty() {
            return Cells::Sparse(Default::default());
        }
        let lo = boxes.iter().fold(glam::I64Vec3::MAX, |m, b| m.min(b.0));
        let hi = boxes.iter().fold(glam::I64Vec3::MIN, |m, b| m.max(b.1));
        let n = (hi - lo + glam::I64Vec3::ONE).max(glam::I64Vec3::ZERO);
        let dense =
            n.x.checked_mul(n.y)
                .and_then(|a| a.checked_mul(n.z))
                .is_some_and(|c| c <= dense_cells);
        let each = |f: &mut dyn FnMut(glam::I64Vec3)| {
            for (a, b) in boxes {
                for z in a.z..=b.z {
                    for y in a.y..=b.y {
                        for x in a.x..=b.x {
                            f(glam::I64Vec3::new(x, y, z));
                        }
                    }
                }
            }
        };
        if dense {
            let mut bits = vec![0u64; ((n.x * n.y * n.z) as usize).div_ceil(64)];
            each(&mut |c| {
                let k = Self::dense_index(lo, n, c);
                bits[k / 64] |= 1 << (k % 64);
            });
            Cells::Dense { lo, n, bits }
        } else {
            let mut set = std::collections::HashSet::default();
            each(&mut |c| {
                set.insert(c);
            });
            Cells::Sparse(set)
        }
    }

    fn dense_index(lo: glam::I64Vec3, n: glam::I64Vec3, c: glam::I64Vec3) -> usize {
        let d = c - lo;
        ((d.z * n.y + d.y) * n.x + d.x) as usize
    }

    /// Whether any cell of the box `lo..=hi` is in the set: for the dense
    /// set, the box clipped to its range and walked row by row.
    fn any_in(&self, lo: glam::I64Vec3, hi: glam::I64Vec3) -> bool {
        match self {
            Cells::Dense { lo: first, n, bits } => {
                let a = (lo - *first).max(glam::I64Vec3::ZERO);
                let b = (hi - *first).min(*n - glam::I64Vec3::ONE);
                if a.cmpgt(b).any() {
                    return false;
                }
                (a.z..=b.z).any(|z| {
                    (a.y..=b.y).any(|y| {
                        let row = ((z * n.y + y) * n.x) as usize;
                        (a.x..=b.x).any(|x| {
                            let k = row + x as usize;
                            bits[k / 64] >> (k % 64) & 1 != 0
                        })
                    })
                })
            }
            Cells::Sparse(_) => (lo.z..=hi.z).any(|z| {
                (lo.y..=hi.y)
                    .any(|y| (lo.x..=hi.x).any(|x| self.contains(glam::I64Vec3::new(x, y, z))))
            }),
        }
    }

    fn contains(&self, c: glam::I64Vec3) -> bool {
        match self {
            Cells::Dense { lo, n, bits } => {
                let d = c - *lo;
                d.cmpge(glam::I64Vec3::ZERO).all() && d.cmplt(*n).all() && {
                    let k = Self::dense_index(*lo, *n, c);
                    bits[k / 64] & (1 << (k % 64)) != 0
                }
            }
            Cells::Sparse(set) => set.contains(&c),
        }
    }
}

/// One inward ray from each marked triangle's centre (see the module docs).
fn rays(mesh: &TriMesh, limit: f64, from: &[bool]) -> ThinWalls {
    // Cells of about two triangles: a ray walks the cells it crosses and
    // stops at its first hit, so the cost follows the wall, not the limit.
    let bins = Bins::new(mesh, 0.0, 2.0);
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    let spans: Vec<ThinSpan> = (0..mesh.triangles.len() as u32)
        .into_par_iter()
        .filter_map(|ti| {
            if !from[ti as usize] {
                return None;
            }
            let tri = mesh.triangles[ti as usize].map(p);
            let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
            if n.length_squared() < 1e-30 {
                return None;
            }
            let (o, dir) = ((tri[0] + tri[1] + tri[2]) / 3.0, -n.normalize());
            let mut nearest: Option<(f64, DVec3)> = None;
            bins.march(o, dir, limit, |other| {
                if other != ti {
                    let t = mesh.triangles[other as usize].map(p);
                    if let Some((d, nh)) = ray_hit(o, dir, t)
                        && d > 1e-9 * limit
                        && d < limit
                        && nearest.is_none_or(|(m, _)| d < m)
                    {
                        nearest = Some((d, nh));
                    }
                }
                nearest.map_or(f64::INFINITY, |(d, _)| d)
            });
            // The wall ends where the ray leaves through a surface facing
            // along it; a surface facing back means the mesh is not a clean
            // solid there.
            let (d, nh) = nearest?;
            (nh.dot(dir) > 0.0).then(|| ThinSpan {
                triangle: ti,
                thickness: d as f32,
                middle: (o + dir * (0.5 * d)).as_vec3().to_array(),
            })
        })
        .collect();
    significant(mesh, spans, 2.0 * limit * limit)
}

/// Keeps the spans whose triangles, joined through shared vertices, cover at
/// least `min_area`.
fn significant(mesh: &TriMesh, spans: Vec<ThinSpan>, min_area: f64) -> ThinWalls {
    use super::check::{find, union_triangles};
    use std::collections::HashMap;
    if spans.is_empty() {
        return ThinWalls::default();
    }
    let mut thin = vec![false; mesh.triangles.len()];
    for s in &spans {
        thin[s.triangle as usize] = true;
    }
    let mut parent: Vec<u32> = (0..mesh.positions.len() as u32).collect();
    union_triangles(mesh, &thin, &mut parent);
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    let roots: Vec<u32> = spans
        .iter()
        .map(|s| find(&mut parent, mesh.triangles[s.triangle as usize][0]))
        .collect();
    // Each region's area and thicknesses.
    let mut regions: HashMap<u32, (f64, Vec<f32>)> = HashMap::new();
    for (s, r) in spans.iter().zip(&roots) {
        let [a, b, c] = mesh.triangles[s.triangle as usize].map(p);
        let region = regions.entry(*r).or_default();
        region.0 += 0.5 * (b - a).cross(c - a).length();
        region.1.push(s.thickness);
    }
    regions.retain(|_, (area, _)| *area >= min_area);
    let thinnest = regions
        .values_mut()
        .map(|(_, t)| {
            t.sort_by(f32::total_cmp);
            t[t.len() / 2]
        })
        .reduce(f32::min);
    let spans = spans
        .into_iter()
        .zip(roots)
        .filter_map(|(s, r)| regions.contains_key(&r).then_some(s))
        .collect();
    ThinWalls { spans, thinnest }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plate_is_as_thin_as_it_is() {
        let plate = TriMesh::cuboid([0.0; 3], [20.0, 20.0, 0.2]);
        assert!(super::super::check::check(&plate).printable());
        let walls = thin_walls(&plate, 0.8);
        assert_eq!(walls.thinnest, Some(0.2));
        // The four big faces see across 0.2 mm; the rims see across 20 mm.
        let spans = walls.spans;
        assert_eq!(spans.len(), 4, "{spans:?}");
        for s in &spans {
            assert!((s.thickness - 0.2).abs() < 1e-5, "{s:?}");
            assert!((s.middle[2] - 0.1).abs() < 1e-5, "{s:?}");
        }
        assert_eq!(
            thin_walls(&TriMesh::cuboid([0.0; 3], [20.0, 20.0, 1.0]), 0.8),
            ThinWalls::default()
        );
    }

    #[test]
    fn dense_and_hashed_cells_hold_the_same_cells() {
        use glam::I64Vec3 as C;
        let boxes = [
            (C::new(-3, 0, 2), C::new(-1, 1, 4)),
            (C::new(5, 5, 5), C::new(5, 5, 5)),
            (C::new(0, -2, 3), C::new(2, 0, 3)),
        ];
        let dense = Cells::of(&boxes);
        let hashed = Cells::of_at_most(&boxes, 0);
        assert!(matches!(dense, Cells::Dense { .. }));
        assert!(matches!(hashed, Cells::Sparse(_)));
        let mut inside = 0;
        for z in -1..8 {
            for y in -4..8 {
                for x in -5..8 {
                    let c = C::new(x, y, z);
                    let expected = boxes
                        .iter()
                        .any(|(lo, hi)| c.cmpge(*lo).all() && c.cmple(*hi).all());
                    assert_eq!(dense.contains(c), expected, "{c}");
                    assert_eq!(hashed.contains(c), expected, "{c}");
                    inside += usize::from(expected);
                }
            }
        }
        assert_eq!(inside, 18 + 1 + 9);
        assert!(!Cells::of(&[]).contains(C::ZERO));
        // A box holds a cell of the set when one of its cells is one,
        // whether the box lies in the dense range, across it or outside.
        for (lo, hi) in [
            (C::new(-9, -9, -9), C::new(9, 9, 9)),
            (C::new(-9, -9, -9), C::new(-4, 9, 9)),
            (C::new(6, 6, 6), C::new(9, 9, 9)),
            (C::new(-1, 1, 4), C::new(0, 3, 6)),
            (C::new(-1, 2, 4), C::new(0, 3, 6)),
            (C::new(3, 4, 5), C::new(4, 6, 7)),
            (C::new(2, 0, 3), C::new(2, 0, 3)),
            (C::new(3, 0, 3), C::new(3, 0, 3)),
        ] {
            let expected = (lo.z..=hi.z).any(|z| {
                (lo.y..=hi.y).any(|y| (lo.x..=hi.x).any(|x| dense.contains(C::new(x, y, z))))
            });
            assert_eq!(dense.any_in(lo, hi), expected, "{lo} {hi}");
            assert_eq!(hashed.any_in(lo, hi), expected, "{lo} {hi}");
        }
        assert!(!Cells::of(&[]).any_in(C::splat(-5), C::splat(5)));
    }

    #[test]
    fn a_flipped_solid_says_nothing() {
        let mut plate = TriMesh::cuboid([0.0; 3], [20.0, 20.0, 0.2]);
        plate.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        assert_eq!(thin_walls(&plate, 0.8), ThinWalls::default());
    }

    #[test]
    fn a_speck_is_a_point_and_a_tile_is_a_sheet() {
        // 0.3 x 0.3 x 0.2 mm: thin all round, but 0.42 mm² in all, under 2 x 0.8².
        assert_eq!(
            thin_walls(&TriMesh::cuboid([0.0; 3], [0.3, 0.3, 0.2]), 0.8),
            ThinWalls::default()
        );
        // A 1.2 x 1.2 mm tile of the same thickness is a sheet (2.88 mm² a side).
        assert_eq!(
            thin_walls(&TriMesh::cuboid([0.0; 3], [1.2, 1.2, 0.2]), 0.8)
                .spans
                .len(),
            4
        );
    }
}
