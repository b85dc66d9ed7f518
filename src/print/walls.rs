//! The wall probe: thin regions of a closed mesh found on a distance field of
//! the mesh itself, built in exact steps (`crate::raster`) and one search.
//!
//! 1. **Inside**, by winding number along z columns: exact for any closed
//!    mesh, whatever its tessellation (each column through an edge or a
//!    vertex is counted once).
//! 2. **Distance in a one-voxel band**: each voxel centre within a voxel of a
//!    triangle gets its exact distance to the nearest such triangle.
//! 3. **Distance inward**, layer by layer: each inside voxel takes the
//!    nearest of its neighbours' nearest triangles, for as many layers as
//!    `depth_layers` says (the closest-feature propagation of distance
//!    transforms); the voxels past them are core.
//! 4. **Middles**: grid centres rarely fall on a wall's middle plane, so a
//!    ridge voxel within a voxel of `r = min_wall / 2` takes half the
//!    thickness measured across it as its depth (see `Field::across`).
//! 5. **Opening**: the voxels at least `r` deep are the core; a voxel is thin
//!    when it is more than `2 r` from the core (measured to the balls the
//!    core's depths guarantee), so rounded edges and corners, which an
//!    opening also removes, are not walls. A solid with no core at all is
//!    thin everywhere.
//!
//! Thin voxels are grouped into regions (26-neighbours); a region is a wall
//! when it is more than noise (8 voxels, some voxel half a voxel deep) and
//! its thickness is under `min_wall` (less 5% for the grid's rounding): the
//! median of the thicknesses measured across its middle voxels (a plate's
//! thickness, a rod's diameter, a wedge's middle), or twice its deepest
//! voxel where none faces another side. Sheets thinner than a voxel hold no
//! voxel centre: the rays of [`crate::mesh::thickness`] see those, from the
//! triangles behind which the grid shows no solid ([`Probed::ray_from`]).
//!
//! Most of that is settled before a distance is measured (`settle`): the
//! cells the triangles' boxes touch bound every depth from below, which
//! proves a thick solid's voxels core or not thin, and a few exact
//! distances to the triangles of nearby cells settle most of the rest.
//! Steps 2 to 4 then run only on the voxels left open and those their
//! answers read; the answer is the one measuring everything gives, voxel
//! for voxel ([`Measuring::All`], `tests/walls.rs`). On a solid whose walls
//! are well over the limit few voxels are left open, so the probe's cost
//! follows its triangles and its grid's columns, not its inside voxels
//! (`cargo bench --bench temporal` times the default job against
//! `--min-wall 0`).
//!
//! What is thin at one limit is thin at every larger one on the test shapes
//! (`tests/walls.rs`); the "2 r from the core" rule could in principle drop
//! a fin whose length lies between two limits' `2 r`. Cost: linear in the
//! triangles, in the grid's columns (the settling's bit maps) and in the
//! voxels left open; memory is a dense grid of 8 bytes a voxel, at most
//! [`MAX_VOXELS`] of them (the voxel grows to fit), and a few bits a voxel.

use glam::DVec3;
use rayon::prelude::*;

use super::settle::{Behind, Bits, Measure, Plan, settle};
use crate::mesh::TriMesh;
use crate::raster::{
    Field, Grid, NONE, Only, band_distances, closest_on_triangle, neighbour_offsets, propagate,
    real,
};

/// The largest grid the probe allocates (voxels; 8 bytes each).
pub const MAX_VOXELS: usize = 24_000_000;

/// Padding around the mesh's bounds, in voxels.
const PAD: usize = 2;

/// The voxel the probe uses for a mesh of bounds `lo..hi` and surface `area`
/// at `min_wall`: a third of the wall (so a wall at the limit spans three
/// voxels), no finer than 1/400 of the longest side or than a band of about
/// 200 million voxels, no coarser than 1/48 of the longest side (a mesh
/// smaller than the limit is still sampled), and coarser if the grid would
/// pass [`MAX_VOXELS`].
pub fn voxel_for(lo: [f32; 3], hi: [f32; 3], area: f64, min_wall: f32) -> f64 {
    let ext = [0, 1, 2].map(|k| f64::from(hi[k] - lo[k]).max(0.0));
    let longest = ext.iter().copied().fold(0.0, f64::max).max(1e-6);
    let mut h = (f64::from(min_wall) / 3.0)
        .max(longest / 400.0)
        .max((area * 6.0 / 2.0e8).sqrt())
        .min(longest / 48.0);
    loop {
        let n: f64 = ext
            .iter()
            .map(|e| (e / h).ceil() + 1.0 + 2.0 * PAD as f64)
            .product();
        if n <= MAX_VOXELS as f64 {
            return h;
        }
        h *= (n / MAX_VOXELS as f64).cbrt() * 1.01;
    }
}

/// What the probe found.
#[derive(Debug, Clone, Default)]
pub struct Probed {
    /// The voxel used (mm).
    pub voxel: f64,
    /// The centres (mm) of the voxels of every thin wall.
    pub points: Vec<[f32; 3]>,
    /// The thinnest wall's thickness (mm).
    pub thinnest: Option<f32>,
    /// The triangles behind which the grid holds no voxel a voxel and a half
    /// inward (inside, and half a voxel from every triangle): a sheet
    /// thinner than the grid may be there, for the rays.
    pub ray_from: Vec<bool>,
}

impl Field {
    fn centre(&self, i: usize) -> DVec3 {
        let c = self.grid.coords(i);
        DVec3::new(real(c[0]), real(c[1]), real(c[2]))
    }

    /// The surface point nearest voxel `i` and the unit direction from it
    /// to the voxel (inward for an inside voxel).
    fn foot(&self, i: usize, local: &[DVec3], tris: &[[u32; 3]]) -> Option<(DVec3, DVec3)> {
        let t = self.near[i];
        if t == NONE {
            return None;
        }
        let x = self.centre(i);
        let q = closest_on_triangle(x, tris[t as usize].map(|v| local[v as usize]));
        let d = x - q;
        (d.length_squared() > 1e-12).then(|| (q, d.normalize()))
    }

    /// The wall's thickness across inside voxel `i` (voxels): how far along
    /// `i`'s inward direction lie the nearest surface points of the
    /// neighbours whose own directions face the other way (more than 120°
    /// apart: the far side of the wall, not the next face of an edge), the
    /// farthest of them. `None` away from a wall's middle.
    fn across(
        &self,
        i: usize,
        local: &[DVec3],
        tris: &[[u32; 3]],
        offsets: &[isize],
    ) -> Option<f32> {
        let (q, u) = self.foot(i, local, tris)?;
        let mut best: Option<f64> = None;
        for o in offsets {
            let j = i.wrapping_add_signed(*o);
            if self.dist[j] >= 0.0 {
                continue;
            }
            if let Some((qj, uj)) = self.foot(j, local, tris)
                && u.dot(uj) < -0.5
            {
                let t = (qj - q).dot(u);
                best = Some(best.map_or(t, |b: f64| b.max(t)));
            }
        }
        best.map(|b| b as f32)
    }
}

/// Finds the thin walls of `mesh` (closed and consistently oriented; the
/// caller checks that) at `min_wall`, on a grid of `voxel`. A mesh that
/// crosses itself or nests its shells is measured too (the band then walks
/// whole slabs, see `raster::band_distances`), its walls as its windings have it.
pub fn probe(mesh: &TriMesh, lo: [f32; 3], hi: [f32; 3], voxel: f64, min_wall: f32) -> Probed {
    probe_then(mesh, lo, hi, voxel, min_wall, |_| ()).0
}

/// Which voxels the probe measures. The answer is the same either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measuring {
    /// Only those the settling leaves open (see the module docs), and the
    /// voxels their answers read: what [`probe`] does.
    Open,
    /// Every voxel near the surface: the reference the settled probe is
    /// tested against.
    All,
}

/// [`probe`], measuring as `measuring` says.
pub fn probe_measuring(
    mesh: &TriMesh,
    lo: [f32; 3],
    hi: [f32; 3],
    voxel: f64,
    min_wall: f32,
    measuring: Measuring,
) -> Probed {
    probe_with(mesh, (lo, hi), voxel, min_wall, measuring, |_| ()).0
}

/// [`probe`], and then `after` with what it found, once the probe's grid
/// is freed (its memory is not held through `after`, and `after` does not
/// wait on the freeing: see `probe_with`).
pub fn probe_then<R>(
    mesh: &TriMesh,
    lo: [f32; 3],
    hi: [f32; 3],
    voxel: f64,
    min_wall: f32,
    after: impl FnOnce(&Probed) -> R,
) -> (Probed, R) {
    probe_with(mesh, (lo, hi), voxel, min_wall, Measuring::Open, after)
}

fn probe_with<R>(
    mesh: &TriMesh,
    (lo, hi): ([f32; 3], [f32; 3]),
    voxel: f64,
    min_wall: f32,
    measuring: Measuring,
    after: impl FnOnce(&Probed) -> R,
) -> (Probed, R) {
    let mut m = measure(mesh, (lo, hi), voxel, min_wall, measuring);
    let thin = thin_voxels(&m.field, &m.measured, m.r, m.deep, m.open.as_ref());
    let (points, thinnest) = walls(&m.field, &thin, min_wall, &m.local, &mesh.triangles);
    let probed = Probed {
        voxel,
        points,
        thinnest,
        ray_from: std::mem::take(&mut m.ray_from),
    };
    // The grid is freed first, then `after` runs: returning its pages to
    // the system holds the process's memory map, and the page faults of
    // work running beside it would wait on that.
    drop(m);
    let then = after(&probed);
    (probed, then)
}

/// The probe's field, its distances measured and its middles deepened
/// (steps 1 to 4 of the module docs), where the settling left them open.
struct Measured {
    field: Field,
    /// The mesh's corners in grid units.
    local: Vec<DVec3>,
    /// The inside voxels with a distance, in index order.
    measured: Vec<usize>,
    /// Half the wall (voxels).
    r: f64,
    /// The depth taken for the voxels no distance reached.
    deep: f32,
    /// When the settling settled some: the voxels that may be thin.
    open: Option<Bits>,
    /// [`Probed::ray_from`].
    ray_from: Vec<bool>,
}

fn measure(
    mesh: &TriMesh,
    (lo, hi): ([f32; 3], [f32; 3]),
    voxel: f64,
    min_wall: f32,
    measuring: Measuring,
) -> Measured {
    let grid = Grid::around(lo, hi, voxel, PAD);
    let local: Vec<DVec3> = mesh.positions.iter().map(|p| grid.local(*p)).collect();
    let tris = &mesh.triangles;
    let r = 0.5 * f64::from(min_wall) / voxel;
    // Distances are carried `layers` voxels past the band; the voxels no
    // layer reached are taken as `deep` deep, past `r`, so they are core.
    let (layers, deep) = depth_layers(r);
    let mut field = Field::inside(grid, &local, tris);
    let plan = match measuring {
        Measuring::All => Plan::All,
        Measuring::Open => settle(&field, &local, tris, (r as f32, deep, layers), |v| {
            behind_voxel(&field.grid, v)
        }),
    };
    let (measured, open, ray_from) = match plan {
        Plan::All => {
            let (measured, ray_from) = distances(&mut field, &local, tris, None, None, (r, layers));
            (measured, None, ray_from)
        }
        // Nothing left open: nothing to measure.
        Plan::Some {
            measure: None,
            open,
            behind,
        } => {
            let ray_from = unseen_behind(&field, &local, tris, Some(&behind));
            (Vec::new(), Some(open), ray_from)
        }
        Plan::Some {
            measure: Some(m),
            open,
            behind,
        } => {
            let spread = (r, layers);
            let (measured, ray_from) =
                distances(&mut field, &local, tris, Some(m), Some(&behind), spread);
            (measured, Some(open), ray_from)
        }
    };
    Measured {
        field,
        local,
        measured,
        r,
        deep,
        open,
        ray_from,
    }
}

/// Steps 2 to 4 on the voxels `measure` names (every voxel when it is
/// `None`), at half wall `r` with `layers` of propagation: the inside
/// voxels with a distance, in index order, and [`Probed::ray_from`] (the
/// answers in `behind` where the settling found them).
fn distances(
    field: &mut Field,
    local: &[DVec3],
    tris: &[[u32; 3]],
    measure: Option<Measure>,
    behind: Option<&[Option<bool>]>,
    (r, layers): (f64, usize),
) -> (Vec<usize>, Vec<bool>) {
    let mask = measure.as_ref().map(|m| &m.voxels[..]);
    // Walls are inside: the distances outside are never read.
    let inside = Only {
        inside: true,
        voxels: mask,
        triangles: measure.as_ref().map(|m| &m.triangles[..]),
    };
    band_distances(field, local, tris, inside);
    // Every inside voxel with a distance; the others are `deep` deep.
    let spread = (layers, false, f32::INFINITY);
    let measured = propagate(field, local, tris, spread, mask);
    drop(measure);
    // The depths behind the triangles are their distances, before a
    // middle deepens one.
    let ray_from = unseen_behind(field, local, tris, behind);
    middle_depths(field, &measured, local, tris, r);
    (measured, ray_from)
}

/// How many layers the distances are carried past the one-voxel band (one
/// at the usual `r` of 1.5 voxels), and the depth taken for the voxels none
/// reached: half a voxel past the layers, and at least `r`, so that they
/// are core; it is also the largest radius a core voxel's ball is taken
/// to have (see [`thin_voxels`]). That depth is a convention, not a bound:
/// such a voxel is mostly deeper, and so are some the layers measured
/// (their balls are then taken smaller than they are, which only makes
/// more of the solid thin, never less), and only voxels in the middle of
/// parts some `2 r + 1` voxels thick or more are unreached, where every
/// voxel near the surface already has a measured core voxel beside it.
fn depth_layers(r: f64) -> (usize, f32) {
    let layers = ((r - 0.5).ceil().max(1.0)) as usize;
    (layers, layers as f32 + 0.5)
}

/// For each triangle, whether the grid fails to show solid a voxel and a
/// half behind it (inside, at least half a voxel from every triangle, as
/// the distances have it before the middles): there the wall may be
/// thinner than the grid resolves. `settled` holds the answers the
/// settling found (the rest are read off the field).
fn unseen_behind(
    field: &Field,
    local: &[DVec3],
    tris: &[[u32; 3]],
    settled: Option<&[Option<bool>]>,
) -> Vec<bool> {
    (0..tris.len())
        .into_par_iter()
        .map(|t| {
            if let Some(known) = settled.and_then(|s| s[t]) {
                return known;
            }
            match behind_voxel(&field.grid, tris[t].map(|i| local[i as usize])) {
                Behind::Nothing => false,
                Behind::Off => true,
                Behind::At(i) => {
                    let i = i as usize;
                    let depth = if field.near[i] == NONE {
                        f32::INFINITY
                    } else {
                        -field.dist[i]
                    };
                    !(field.dist[i] < 0.0 && depth >= 0.5)
                }
            }
        })
        .collect()
}

/// The voxel a voxel and a half behind the centre of triangle `v` (grid
/// units).
fn behind_voxel(g: &Grid, v: [DVec3; 3]) -> Behind {
    let n = (v[1] - v[0]).cross(v[2] - v[0]);
    if n.length_squared() < 1e-24 {
        return Behind::Nothing;
    }
    let q = (v[0] + v[1] + v[2]) / 3.0 - n.normalize() * 1.5;
    let c = q.round();
    if (0..3).any(|k| !(c[k] >= 0.0 && c[k] < g.n[k] as f64)) {
        return Behind::Off;
    }
    Behind::At(g.index(c.x as usize, c.y as usize, c.z as usize) as u32)
}

/// Grid centres rarely fall on a wall's middle plane, so the deepest voxel
/// of a wall of exactly `2 r` is up to half a voxel short of `r`. Voxels
/// within a voxel of `r` take half the thickness across them (see
/// [`Field::across`]) as their depth when that is more: a wall's core is
/// found from its measured thickness, not from where the grid falls.
fn middle_depths(
    field: &mut Field,
    measured: &[usize],
    local: &[DVec3],
    tris: &[[u32; 3]],
    r: f64,
) {
    let offsets = neighbour_offsets(&field.grid);
    let g = &field.grid;
    let (sy, sx) = (g.n[2] as isize, (g.n[1] * g.n[2]) as isize);
    let faces = [sx, -sx, sy, -sy, 1, -1];
    let r = r as f32;
    let f = &*field;
    let deeper: Vec<(usize, f32)> = measured
        .par_iter()
        .copied()
        .filter(|&i| {
            f.near[i] != NONE && f.dist[i] < 0.0 && -f.dist[i] >= r - 1.0 && -f.dist[i] < r
        })
        // Only ridges: a voxel with a face neighbour most of a voxel deeper
        // is on the way into a thicker part, not in a wall's middle.
        .filter(|&i| {
            let d = -f.dist[i];
            !faces.iter().any(|o| {
                let j = i.wrapping_add_signed(*o);
                f.dist[j] < 0.0 && (f.near[j] == NONE || -f.dist[j] > d + 0.75)
            })
        })
        .filter_map(|i| {
            let half = 0.5 * f.across(i, local, tris, &offsets)?;
            (half > -f.dist[i]).then_some((i, half))
        })
        .collect();
    for (i, d) in deeper {
        field.dist[i] = -d;
    }
}

/// The inside voxels more than `2 r` (voxels) from the core (the voxels at
/// least `r` deep), measured to the balls the core's depths guarantee, each
/// taken at most `deep` in radius (so the search stops at `r + deep`);
/// voxels no distance reached are `deep` deep. All of them when there is no
/// core. `measured` lists the inside voxels with a distance, in index
/// order: the others are all core. With `open` (the settling's), only its
/// voxels may be thin, and there is a core.
fn thin_voxels(
    field: &Field,
    measured: &[usize],
    r: f64,
    deep: f32,
    open: Option<&Bits>,
) -> Vec<usize> {
    let (dist, near) = (&field.dist, &field.near);
    let depth = |i: usize| if near[i] == NONE { deep } else { -dist[i] };
    let r = r as f32;
    let candidates: Vec<usize> = measured
        .par_iter()
        .copied()
        .filter(|&i| dist[i] < 0.0 && depth(i) < r)
        .filter(|&i| open.is_none_or(|o| o.contains(&field.grid, i)))
        .collect();
    // A core: a measured voxel `r` deep, or an inside voxel beyond them all.
    let any_core = open.is_some()
        || measured.par_iter().any(|&i| dist[i] < 0.0 && depth(i) >= r)
        || dist.par_iter().filter(|d| **d < 0.0).count() > measured.len();
    if !any_core {
        return candidates;
    }
    // Offsets by increasing length, out to where no core voxel's ball,
    // at most `deep`, can reach.
    let reach = r + deep;
    let span = reach.ceil() as i64;
    let mut offs: Vec<(f32, [i64; 3])> = Vec::new();
    for dx in -span..=span {
        for dy in -span..=span {
            for dz in -span..=span {
                let l = ((dx * dx + dy * dy + dz * dz) as f32).sqrt();
                if l <= reach {
                    offs.push((l, [dx, dy, dz]));
                }
            }
        }
    }
    offs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let g = &field.grid;
    let n = g.n.map(|x| x as i64);
    // The same offsets as index steps, for the voxels `span` or more from
    // every face of the grid (nearly all): no coordinate is checked there.
    let stride = [(g.n[1] * g.n[2]) as isize, g.n[2] as isize, 1];
    let steps: Vec<(f32, isize)> = offs
        .iter()
        .map(|(l, o)| (*l, (0..3).map(|k| o[k] as isize * stride[k]).sum()))
        .collect();
    let core_within = |j: usize, l: f32| {
        dist[j] < 0.0 && {
            let dj = depth(j);
            dj >= r && l - dj.min(deep) <= r
        }
    };
    candidates
        .into_par_iter()
        .filter(|&i| {
            let c = g.coords(i).map(|x| x as i64);
            if (0..3).all(|k| c[k] >= span && c[k] + span < n[k]) {
                return !steps
                    .iter()
                    .any(|(l, o)| core_within(i.wrapping_add_signed(*o), *l));
            }
            !offs.iter().any(|(l, o)| {
                let p = [c[0] + o[0], c[1] + o[1], c[2] + o[2]];
                if (0..3).any(|k| p[k] < 0 || p[k] >= n[k]) {
                    return false;
                }
                core_within(g.index(p[0] as usize, p[1] as usize, p[2] as usize), *l)
            })
        })
        .collect()
}

/// Groups thin voxels into regions (26-neighbours) and keeps the walls (see
/// the module docs): their voxel centres (mm) and the thinnest (mm).
fn walls(
    field: &Field,
    thin: &[usize],
    min_wall: f32,
    local: &[DVec3],
    tris: &[[u32; 3]],
) -> (Vec<[f32; 3]>, Option<f32>) {
    use std::collections::HashMap;
    let g = &field.grid;
    let index: HashMap<usize, usize> = thin.iter().enumerate().map(|(k, &i)| (i, k)).collect();
    let offsets = neighbour_offsets(g);
    let depth = |i: usize| {
        if field.near[i] == NONE {
            f32::INFINITY
        } else {
            -field.dist[i]
        }
    };
    let h = g.h as f32;
    let mut seen = vec![false; thin.len()];
    let (mut points, mut thinnest): (Vec<[f32; 3]>, Option<f32>) = (Vec::new(), None);
    for start in 0..thin.len() {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        let (mut stack, mut members, mut deepest) = (vec![start], Vec::new(), 0.0f32);
        while let Some(k) = stack.pop() {
            let i = thin[k];
            members.push(i);
            deepest = deepest.max(depth(i));
            for o in &offsets {
                if let Some(&m) = index.get(&i.wrapping_add_signed(*o))
                    && !seen[m]
                {
                    seen[m] = true;
                    stack.push(m);
                }
            }
        }
        // The median thickness across the region's middle voxels (a plate's
        // thickness, a wedge's middle), or twice its deepest voxel.
        let mut across: Vec<f32> = members
            .iter()
            .filter_map(|&i| field.across(i, local, tris, &offsets))
            .collect();
        across.sort_by(f32::total_cmp);
        let thickness = h * across
            .get(across.len() / 2)
            .copied()
            .unwrap_or(2.0 * deepest);
        if members.len() >= 8 && deepest >= 0.5 && thickness < 0.95 * min_wall {
            thinnest = Some(thinnest.map_or(thickness, |t: f32| t.min(thickness)));
            members.sort_unstable();
            points.extend(members.iter().map(|&i| {
                let c = g.coords(i);
                [0, 1, 2].map(|k| (g.origin[k] + c[k] as f64 * g.h) as f32)
            }));
        }
    }
    (points, thinnest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plate_thinner_than_the_limit_is_one_wall_of_its_thickness() {
        let m = TriMesh::cuboid([0.0; 3], [20.0, 20.0, 0.6]);
        let p = probe(&m, [0.0; 3], [20.0, 20.0, 0.6], 0.05, 0.8);
        let t = p.thinnest.expect("thin");
        assert!((t - 0.6).abs() < 0.06, "{t}");
        let q = probe(&m, [0.0; 3], [20.0, 20.0, 0.6], 0.05, 0.5);
        assert!(q.thinnest.is_none(), "{:?}", q.thinnest);
    }

    #[test]
    fn voxels_past_the_layers_are_core() {
        for r in [0.2, 0.8, 1.0, 1.33, 1.5, 1.51, 2.5, 3.8, 7.0] {
            let (layers, deep) = depth_layers(r);
            assert!(layers >= 1, "{r}");
            assert!(f64::from(deep) >= r, "{r}: {deep}");
            assert!(f64::from(deep) < r + 1.5, "{r}: {deep}");
        }
        assert_eq!(depth_layers(1.5), (1, 1.5));
    }

    /// [`thin_voxels`] as it was before its steps by index: every offset's
    /// coordinates checked against the grid.
    fn thin_by_coordinates(field: &Field, measured: &[usize], r: f64, deep: f32) -> Vec<usize> {
        let (dist, near) = (&field.dist, &field.near);
        let depth = |i: usize| if near[i] == NONE { deep } else { -dist[i] };
        let r = r as f32;
        let span = (r + deep).ceil() as i64;
        let g = &field.grid;
        let n = g.n.map(|x| x as i64);
        let core = |j: usize| dist[j] < 0.0 && depth(j) >= r;
        measured
            .iter()
            .copied()
            .filter(|&i| dist[i] < 0.0 && depth(i) < r)
            .filter(|&i| {
                let c = g.coords(i).map(|x| x as i64);
                let mut any = false;
                for dx in -span..=span {
                    for dy in -span..=span {
                        for dz in -span..=span {
                            let l = ((dx * dx + dy * dy + dz * dz) as f32).sqrt();
                            let p = [c[0] + dx, c[1] + dy, c[2] + dz];
                            if l > r + deep || (0..3).any(|k| p[k] < 0 || p[k] >= n[k]) {
                                continue;
                            }
                            let j = g.index(p[0] as usize, p[1] as usize, p[2] as usize);
                            any |= core(j) && l - depth(j).min(deep) <= r;
                        }
                    }
                }
                !any
            })
            .collect()
    }

    /// Boxes `lo..hi` as one mesh.
    fn boxes(parts: &[([f32; 3], [f32; 3])]) -> TriMesh {
        let mut m = TriMesh::default();
        for (lo, hi) in parts {
            m.append(&TriMesh::cuboid(*lo, *hi));
        }
        m
    }

    #[test]
    fn thin_voxels_by_index_steps_are_those_found_by_coordinates() {
        // A plate, a rod and a block on the grid's faces (two voxels of
        // padding: the coordinates are checked there), and a plate under a
        // block with a fin and a sheet, well inside the grid (index steps
        // there).
        let scenes = [
            vec![([0.0, 0.0, 0.0], [6.0, 6.0, 0.6])],
            vec![([0.0, 0.0, 0.0], [0.5, 0.7, 6.0])],
            vec![([0.0, 0.0, 0.0], [3.0, 2.0, 2.5])],
            vec![
                ([0.0, 0.0, 0.0], [8.0, 8.0, 0.6]),
                ([1.5, 1.5, 2.0], [4.5, 4.5, 5.0]),
                ([6.0, 1.0, 1.5], [6.3, 7.0, 6.5]),
                // A fin into the block's side: near the block only some
                // directions reach its core.
                ([4.0, 2.0, 3.0], [7.5, 4.0, 3.3]),
            ],
        ];
        let (mut thin_seen, mut stepped) = (0, 0);
        for parts in &scenes {
            let m = boxes(parts);
            let (lo, hi) = m.bounds();
            for (voxel, min_wall) in [(0.8 / 3.0, 0.8), (0.1, 0.8), (0.2, 1.5)] {
                let got = measure(&m, (lo, hi), voxel, min_wall, Measuring::All);
                let thin = thin_voxels(&got.field, &got.measured, got.r, got.deep, None);
                let want = thin_by_coordinates(&got.field, &got.measured, got.r, got.deep);
                assert_eq!(thin, want, "{parts:?} at {voxel}");
                thin_seen += thin.len();
                // The candidates that took the index steps.
                let span = (got.r as f32 + got.deep).ceil() as usize;
                let g = &got.field.grid;
                stepped += got
                    .measured
                    .iter()
                    .filter(|&&i| {
                        let c = g.coords(i);
                        got.field.dist[i] > -(got.r as f32)
                            && (0..3).all(|k| c[k] >= span && c[k] + span < g.n[k])
                    })
                    .count();
            }
        }
        assert!(thin_seen > 1000, "{thin_seen}");
        assert!(stepped > 1000, "{stepped}");
    }

    #[test]
    fn a_block_is_not_thin_at_its_edges_and_corners() {
        let m = TriMesh::cuboid([0.0; 3], [10.0; 3]);
        let p = probe(&m, [0.0; 3], [10.0; 3], 0.8 / 3.0, 0.8);
        assert!(p.thinnest.is_none(), "{:?} {}", p.thinnest, p.points.len());
    }
}
