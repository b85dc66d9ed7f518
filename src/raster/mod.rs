//! Exact rasterisation of closed triangle meshes on a dense voxel grid,
//! shared by the wall probe ([`crate::print::walls`]) and the rasteriser of
//! snapshots ([`crate::compose`]):
//!
//! - **inside** by winding number along z columns: every triangle adds +1
//!   (facing down) or -1 (facing up) to the voxel centres above the point
//!   where it crosses a column; a centre is inside when the sum is positive,
//!   so overlapping closed shells give their union. Edge functions are
//!   evaluated the same way for the two triangles sharing an edge, with a
//!   top-left rule for ties, so a column through an edge or a vertex is
//!   counted once: exact for any closed mesh, whatever its tessellation;
//! - **distance in a one-voxel band**: each voxel centre within a voxel of a
//!   triangle gets its exact distance to the nearest such triangle;
//! - **distance outward from seeds**, layer by layer: a voxel takes the
//!   nearest of its neighbours' nearest triangles (closest-feature
//!   propagation, as distance transforms do).
//!
//! Grid units throughout: voxel centres at integer coordinates.

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

pub mod solids;
#[cfg(test)]
mod twins;

/// Voxel centres at `origin + h (i, j, k)`, `k` (z) fastest.
pub(crate) struct Grid {
    /// World position of voxel (0, 0, 0).
    pub origin: DVec3,
    /// Voxel size (world units).
    pub h: f64,
    /// Voxels along x, y, z.
    pub n: [usize; 3],
}

impl Grid {
    /// A grid over `lo..hi` with `pad` voxels to spare on every side.
    pub fn around(lo: [f32; 3], hi: [f32; 3], h: f64, pad: usize) -> Self {
        let lo = DVec3::from(lo.map(f64::from));
        let hi = DVec3::from(hi.map(f64::from));
        let origin = lo - DVec3::splat(pad as f64 * h);
        let n = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / h).ceil() as usize + 1 + 2 * pad);
        Self { origin, h, n }
    }
    pub fn len(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (i * self.n[1] + j) * self.n[2] + k
    }
    /// The voxel of index `idx`: in 32-bit divisions when the index fits
    /// (every grid the probe and the tiles make), which x86-64 does in
    /// fewer cycles than 64-bit ones.
    pub fn coords(&self, idx: usize) -> [usize; 3] {
        if let (Ok(i), Ok(n1), Ok(n2)) = (
            u32::try_from(idx),
            u32::try_from(self.n[1]),
            u32::try_from(self.n[2]),
        ) {
            let (k, ij) = (i % n2, i / n2);
            return [(ij / n1) as usize, (ij % n1) as usize, k as usize];
        }
        let k = idx % self.n[2];
        let ij = idx / self.n[2];
        [ij / self.n[1], ij % self.n[1], k]
    }
    /// A vertex in grid units (voxel centres at integers).
    pub fn local(&self, p: [f32; 3]) -> DVec3 {
        (DVec3::from(p.map(f64::from)) - self.origin) / self.h
    }
}

/// A signed distance field on a grid: negative inside, in voxels; `-inf`
/// inside and `+inf` outside where no distance was computed; `near`, the
/// triangle each distance is to.
pub(crate) struct Field {
    pub grid: Grid,
    pub dist: Vec<f32>,
    pub near: Vec<u32>,
    /// Every voxel centre's winding number is 0 or 1: the mesh bounds its
    /// solid once there (no crossing, no shell nested in another of the
    /// same side), as the inside band's walk needs (see [`band_distances`]).
    pub simple: bool,
}

/// No triangle.
pub(crate) const NONE: u32 = u32::MAX;

/// A grid's arrays kept from one grid to the next (the rasteriser's tiles):
/// their memory is faulted in once, not for every tile.
#[derive(Default)]
pub(crate) struct Scratch {
    dist: Vec<f32>,
    near: Vec<u32>,
    /// The masks of [`Field::surface_voxels`].
    pub outer: Vec<bool>,
    pub inner: Vec<bool>,
    /// A number per vertex of the whole mesh, [`NONE`] between uses.
    pub vertices: Vec<u32>,
}

/// `v` with `len` items, each `value`: in the memory it has when that is
/// enough, else in new memory written in parallel (its pages are touched
/// first by both cores, not faulted in one at a time by one).
fn refill<T: Copy + Send + Sync>(v: &mut Vec<T>, len: usize, value: T) {
    if v.len() < len {
        *v = Vec::new();
        *v = filled(len, value);
    } else {
        v.truncate(len);
        v.par_iter_mut().for_each(|x| *x = value);
    }
}

/// `len` items, each `value`, in new memory: in pieces of [`FILL_PIECE`]
/// bytes, each mapped in by the kernel in one call where it can
/// ([`populate`]; a page fault per 4 KB page otherwise) and then written,
/// the pieces spread over the threads.
fn filled<T: Copy + Send + Sync>(len: usize, value: T) -> Vec<T> {
    let mut v: Vec<T> = Vec::with_capacity(len);
    let each = (FILL_PIECE / std::mem::size_of::<T>().max(1)).max(1);
    let page = page_size();
    v.spare_capacity_mut()[..len]
        .par_chunks_mut(each)
        .for_each(|piece| {
            populate(piece, page);
            for x in piece {
                x.write(value);
            }
        });
    // SAFETY: the first `len` items were all written just above.
    unsafe { v.set_len(len) };
    v
}

/// Bytes of a piece of [`filled`].
const FILL_PIECE: usize = 4 << 20;

/// The system's memory page (bytes; 4096 where it cannot be read).
fn page_size() -> usize {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: sysconf reads a constant of the system.
        let p = unsafe { libc::sysconf(libc::_SC_PAGESIZE) };
        if p > 0 {
            return p as usize;
        }
    }
    4096
}

/// Asks the kernel to map in the whole pages (of `page` bytes) of `piece`
/// now, in one call (`MADV_POPULATE_WRITE`, Linux 5.14 and later): one
/// call into the kernel, not a fault per page. Nothing happens where
/// that is not available; the writes then fault the pages in as usual.
fn populate<T>(piece: &mut [std::mem::MaybeUninit<T>], page: usize) {
    #[cfg(target_os = "linux")]
    {
        let start = piece.as_mut_ptr() as usize;
        let end = start + std::mem::size_of_val(piece);
        let (a, b) = (start.next_multiple_of(page), end / page * page);
        if b > a {
            // SAFETY: `a..b` is whole pages inside `piece`, memory this
            // process owns and writes next. The advice never changes what
            // the memory holds (it maps in what is not yet mapped, as a
            // write would) and its failure is harmless.
            unsafe {
                libc::madvise(a as *mut libc::c_void, b - a, libc::MADV_POPULATE_WRITE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (piece, page);
}

/// Calls `f(lo, hi, inside)` for the stretches `lo..hi` of a column where
/// its side (runs `a`, see [`Field::surface_voxels`]) and another column's
/// (runs `b`) differ, with the first column's side there.
fn sides_differ(a: &[u32], b: &[u32], mut f: impl FnMut(usize, usize, bool)) {
    let (mut i, mut j) = (0, 0);
    let (mut in_a, mut in_b) = (false, false);
    let mut from = 0;
    loop {
        let at = match (a.get(i), b.get(j)) {
            (Some(&p), Some(&q)) => p.min(q),
            (Some(&p), None) => p,
            (None, Some(&q)) => q,
            (None, None) => return,
        };
        if in_a != in_b && at > from {
            f(from as usize, at as usize, in_a);
        }
        if a.get(i) == Some(&at) {
            in_a = !in_a;
            i += 1;
        }
        if b.get(j) == Some(&at) {
            in_b = !in_b;
            j += 1;
        }
        from = at;
    }
}

impl Field {
    /// The voxels' signs by winding number, no distances yet.
    pub fn inside(grid: Grid, local: &[DVec3], tris: &[[u32; 3]]) -> Self {
        Self::inside_in(grid, local, tris, &mut Scratch::default())
    }

    /// As [`Field::inside`], in the arrays of `scratch` (see
    /// [`Field::recycle`]).
    pub fn inside_in(
        grid: Grid,
        local: &[DVec3],
        tris: &[[u32; 3]],
        scratch: &mut Scratch,
    ) -> Self {
        let mut dist = std::mem::take(&mut scratch.dist);
        let simple = winding_inside(&grid, local, tris, &mut dist);
        let mut near = std::mem::take(&mut scratch.near);
        refill(&mut near, grid.len(), NONE);
        Self {
            dist,
            near,
            grid,
            simple,
        }
    }

    /// Gives the field's arrays back to `scratch` for the next grid.
    pub fn recycle(self, scratch: &mut Scratch) {
        scratch.dist = self.dist;
        scratch.near = self.near;
    }

    /// The voxels with a face neighbour of the other sign, outside and
    /// inside (`outer`, `inner`, refilled): the surface lies within a voxel
    /// of them.
    ///
    /// Found from each column's runs of inside centres, not voxel by voxel:
    /// along z they are the runs' ends and the centres just past them;
    /// across, the stretches where a neighbouring column's side differs.
    /// The work follows the runs and the voxels marked, not the grid.
    pub fn surface_voxels(&self, outer: &mut Vec<bool>, inner: &mut Vec<bool>) {
        let g = &self.grid;
        let (nx, ny, nz) = (g.n[0], g.n[1], g.n[2]);
        refill(outer, g.len(), false);
        refill(inner, g.len(), false);
        // Each column's runs of inside centres, as their bounds in order
        // (start, end past the last, ...).
        let runs: Vec<Vec<u32>> = self
            .dist
            .par_chunks(nz)
            .map(|column| {
                let mut bounds = Vec::new();
                let mut inside = false;
                for (z, d) in column.iter().enumerate() {
                    if (*d < 0.0) != inside {
                        bounds.push(z as u32);
                        inside = !inside;
                    }
                }
                if inside {
                    bounds.push(nz as u32);
                }
                bounds
            })
            .collect();
        outer
            .par_chunks_mut(ny * nz)
            .zip(inner.par_chunks_mut(ny * nz))
            .enumerate()
            .for_each(|(x, (outer, inner))| {
                for y in 0..ny {
                    let own = &runs[x * ny + y];
                    let across = [
                        (x > 0).then(|| &runs[(x - 1) * ny + y]),
                        (x + 1 < nx).then(|| &runs[(x + 1) * ny + y]),
                        (y > 0).then(|| &runs[x * ny + y - 1]),
                        (y + 1 < ny).then(|| &runs[x * ny + y + 1]),
                    ];
                    let (outer, inner) = (
                        &mut outer[y * nz..(y + 1) * nz],
                        &mut inner[y * nz..(y + 1) * nz],
                    );
                    for run in own.chunks_exact(2) {
                        let (s, e) = (run[0] as usize, run[1] as usize);
                        if s > 0 {
                            (inner[s], outer[s - 1]) = (true, true);
                        }
                        if e < nz {
                            (inner[e - 1], outer[e]) = (true, true);
                        }
                    }
                    for other in across.into_iter().flatten() {
                        sides_differ(own, other, |lo, hi, inside| {
                            let mask = if inside { &mut *inner } else { &mut *outer };
                            mask[lo..hi].fill(true);
                        });
                    }
                }
            });
    }

    /// Forgets the distances over `limit` (voxels): their voxels keep their
    /// side and have no nearest triangle again.
    pub fn forget_beyond(&mut self, limit: f32) {
        self.dist
            .par_iter_mut()
            .zip(self.near.par_iter_mut())
            .for_each(|(d, n)| {
                if d.abs() > limit && *n != NONE {
                    *d = if *d < 0.0 {
                        f32::NEG_INFINITY
                    } else {
                        f32::INFINITY
                    };
                    *n = NONE;
                }
            });
    }
}

/// The canonical edge function of `p -> q` at `s`: the same number, negated,
/// for `q -> p`, so two triangles sharing an edge agree exactly.
fn edge(p: DVec2, q: DVec2, s: DVec2) -> f64 {
    if (p.x, p.y) <= (q.x, q.y) {
        (q.x - p.x) * (s.y - p.y) - (q.y - p.y) * (s.x - p.x)
    } else {
        -((p.x - q.x) * (s.y - q.y) - (p.y - q.y) * (s.x - q.x))
    }
}

/// Whether a point on the edge of direction `d` (counter-clockwise order)
/// belongs to this triangle: the opposite direction answers the opposite.
fn owns(d: DVec2) -> bool {
    d.y > 0.0 || (d.y == 0.0 && d.x < 0.0)
}

/// Where triangle `t` crosses the z columns with x index in `xs`
/// (inclusive): `out(column, z, winding change)`.
pub(crate) fn column_crossings(
    grid: &Grid,
    v: [DVec3; 3],
    xs: (usize, usize),
    mut out: impl FnMut(usize, f64, i32),
) {
    let p = v.map(|q| q.truncate());
    let area = (p[1] - p[0]).perp_dot(p[2] - p[0]);
    if area == 0.0 || !area.is_finite() {
        return; // seen edge-on from z: crosses no column's interior
    }
    let sgn = area.signum();
    let dw: i32 = if area > 0.0 { -1 } else { 1 };
    let edges = [(1, 2), (2, 0), (0, 1)]; // opposite vertex 0, 1, 2
    let lo = p[0].min(p[1]).min(p[2]);
    let hi = p[0].max(p[1]).max(p[2]);
    let (i0, i1) = (
        (ceil_i(lo.x) as f64).max(xs.0 as f64),
        (floor_i(hi.x) as f64)
            .min(grid.n[0] as f64 - 1.0)
            .min(xs.1 as f64),
    );
    let (j0, j1) = (
        (ceil_i(lo.y) as f64).max(0.0),
        (floor_i(hi.y) as f64).min(grid.n[1] as f64 - 1.0),
    );
    if i0 > i1 || j0 > j1 {
        return;
    }
    for j in j0 as usize..=j1 as usize {
        let y = real(j);
        // The row's span, from the edges it crosses (widened; the edge
        // functions decide exactly).
        let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
        for (a, b) in edges {
            let (pa, pb) = (p[a], p[b]);
            if (pa.y - y) * (pb.y - y) <= 0.0 {
                let x = if pa.y == pb.y {
                    x0 = x0.min(pa.x.min(pb.x));
                    pa.x.max(pb.x)
                } else {
                    pa.x + (y - pa.y) / (pb.y - pa.y) * (pb.x - pa.x)
                };
                x0 = x0.min(x);
                x1 = x1.max(x);
            }
        }
        let from = (ceil_i(x0 - 1.0) as f64).max(i0) as usize;
        let to = (floor_i(x1 + 1.0) as f64).min(i1);
        if to < real(from) {
            continue;
        }
        for i in from..=to as usize {
            let s = DVec2::new(real(i), y);
            let mut lam = [0.0; 3];
            let mut covered = true;
            for (o, (a, b)) in edges.into_iter().enumerate() {
                let e = edge(p[a], p[b], s) * sgn;
                if e < 0.0 || (e == 0.0 && !owns((p[b] - p[a]) * sgn)) {
                    covered = false;
                    break;
                }
                lam[o] = e;
            }
            if covered {
                let z = (lam[0] * v[0].z + lam[1] * v[1].z + lam[2] * v[2].z) / (area * sgn);
                out(i * grid.n[1] + j, z, dw);
            }
        }
    }
}

/// The field's signs into `dist` (refilled): `-inf` at inside voxel
/// centres, `+inf` elsewhere. Returns whether every centre's winding number
/// is 0 or 1.
///
/// Each crossing is kept as its column and the first centre above it with
/// its winding change, in 8 bytes, sorted by column (a counting sort: the
/// order within a column does not matter), and a running sum up each
/// column that has any gives the winding number.
pub(crate) fn winding_inside(
    grid: &Grid,
    local: &[DVec3],
    tris: &[[u32; 3]],
    dist: &mut Vec<f32>,
) -> bool {
    let crossings = crossings_of(grid, local, tris);
    let (start, by_column) = sorted_by_column(&crossings, grid.n[0] * grid.n[1]);
    drop(crossings);
    sum_up_columns(grid, &start, &by_column, dist)
}

/// Every triangle's crossings of the columns, as (column, (first centre
/// above + 1) x winding change), in no particular order.
fn crossings_of(grid: &Grid, local: &[DVec3], tris: &[[u32; 3]]) -> Vec<(u32, i32)> {
    let (nx, nz) = (grid.n[0], grid.n[2]);
    tris.par_chunks(4096)
        .map(|chunk| {
            let mut out = Vec::new();
            for t in chunk {
                column_crossings(
                    grid,
                    t.map(|i| local[i as usize]),
                    (0, nx - 1),
                    |c, z, w| {
                        // The winding number at centre k counts the crossings
                        // below it (z < k): this one counts from floor(z) + 1 up.
                        let from = (floor_i(z) as f64 + 1.0).clamp(0.0, nz as f64) as i32;
                        if (from as usize) < nz {
                            out.push((c as u32, (from + 1) * w));
                        }
                    },
                );
            }
            out
        })
        .flatten_iter()
        .collect()
}

/// The crossings' values grouped by column (a counting sort): column `c`'s
/// are `by_column[start[c]..start[c + 1]]`.
fn sorted_by_column(crossings: &[(u32, i32)], columns: usize) -> (Vec<usize>, Vec<i32>) {
    let mut start = vec![0usize; columns + 1];
    for c in crossings {
        start[c.0 as usize + 1] += 1;
    }
    for c in 0..columns {
        start[c + 1] += start[c];
    }
    let mut by_column = vec![0i32; crossings.len()];
    let mut fill = start.clone();
    for &(c, v) in crossings {
        by_column[fill[c as usize]] = v;
        fill[c as usize] += 1;
    }
    (start, by_column)
}

/// Each column's running sum of its crossings' winding changes, as the
/// signs into `dist` (refilled). Returns whether every sum is 0 or 1.
fn sum_up_columns(grid: &Grid, start: &[usize], by_column: &[i32], dist: &mut Vec<f32>) -> bool {
    let nz = grid.n[2];
    // Every centre is written below: the buffer's old values do not matter,
    // and a buffer grown for this grid is already all outside.
    let fresh = dist.len() < grid.len();
    if fresh {
        refill(dist, grid.len(), f32::INFINITY);
    }
    dist.truncate(grid.len());
    let other = AtomicBool::new(false);
    dist.par_chunks_mut(nz).enumerate().for_each_init(
        Vec::new,
        |steps: &mut Vec<i32>, (c, column)| {
            if !fresh {
                column.fill(f32::INFINITY);
            }
            let list = &by_column[start[c]..start[c + 1]];
            if list.is_empty() {
                return;
            }
            steps.clear();
            steps.resize(nz, 0);
            for &v in list {
                steps[(v.unsigned_abs() - 1) as usize] += v.signum();
            }
            let (mut w, mut beyond) = (0, false);
            for (d, step) in column.iter_mut().zip(steps.iter()) {
                w += step;
                // Below 0 or above 1, as one comparison.
                beyond |= w as u32 > 1;
                if w > 0 {
                    *d = f32::NEG_INFINITY;
                }
            }
            if beyond {
                other.store(true, Ordering::Relaxed);
            }
        },
    );
    !other.into_inner()
}

/// The point of triangle `t` nearest `q` (Ericson's closest point).
pub(crate) fn closest_on_triangle(q: DVec3, t: [DVec3; 3]) -> DVec3 {
    let [a, b, c] = t;
    let (ab, ac, ap) = (b - a, c - a, q - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = q - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = q - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// Squared distance from `q` to triangle `t`.
pub(crate) fn point_triangle_sq(q: DVec3, t: [DVec3; 3]) -> f64 {
    (q - closest_on_triangle(q, t)).length_squared()
}

/// Keeps the nearer of (`d`, `t`) and what is stored, ties to the lower
/// triangle index (so the result does not depend on the order of work).
fn keep(dist: &mut f32, near: &mut u32, d: f32, t: u32) {
    let cur = dist.abs();
    if d < cur || (d == cur && t < *near) {
        *dist = if *dist < 0.0 { -d } else { d };
        *near = t;
    }
}

/// Slabs of this many x layers are filled in parallel.
const SLAB: usize = 4;

/// Triangles listed by one task of [`band_distances`].
const LIST_RUN: usize = 1 << 16;

/// Which voxels and triangles [`band_distances`] measures: all, or those
/// marked (and, with `inside`, only voxels inside the solid).
#[derive(Clone, Copy, Default)]
pub(crate) struct Only<'a> {
    /// The voxels to measure.
    pub voxels: Option<&'a [bool]>,
    /// The triangles to measure to.
    pub triangles: Option<&'a [bool]>,
    /// Only the voxels inside the solid (each triangle walked only on its
    /// inner side where the field's windings allow: see [`band_distances`]).
    pub inside: bool,
}

/// Exact distances at the voxel centres within a voxel of each triangle
/// (of those marked in `only`).
///
/// The walk covers each triangle's box and the slab about its plane, a
/// voxel wide: every voxel within a voxel of the surface is walked by its
/// nearest triangle, so its distance is exact; a voxel farther than that
/// may be walked by others only, and holds the least of their distances.
///
/// With `only.inside` on a [`Field::simple`] field (every centre's winding
/// 0 or 1: a closed, oriented mesh that bounds its solid once), a triangle
/// measures only the voxels behind its plane (or on it): an inside voxel's
/// nearest surface point is met by some triangle it lies behind (the sign of
/// the angle-weighted pseudo-normal, Bærentzen and Aanæs 2005), so the
/// distances within a voxel are those of the whole walk, to its rounding
/// (where several triangles meet a voxel's nearest point, an edge or a
/// vertex, the one kept is the lowest of those it lies behind); the voxels
/// farther than a voxel are left unmeasured, for [`propagate`]. Where the
/// windings say the mesh crosses itself or nests shells, the whole slab is
/// walked (a face buried in the solid is still measured to).
pub(crate) fn band_distances(field: &mut Field, local: &[DVec3], tris: &[[u32; 3]], only: Only) {
    let behind = only.inside && field.simple;
    let g = &field.grid;
    // Triangles with no marked voxel near them (buried in the union) are
    // not walked: a coarse map of the marked voxels answers for their box.
    let bricks = only.voxels.map(|m| Bricks::of(g, m));
    let lists = slab_lists(g, local, tris, only, bricks.as_ref());
    let slab_len = SLAB * g.n[1] * g.n[2];
    field
        .dist
        .par_chunks_mut(slab_len)
        .zip(field.near.par_chunks_mut(slab_len))
        .zip(lists.par_iter())
        .enumerate()
        .for_each(|(s, ((dist, near), list))| {
            let mut out = SlabOut {
                dist,
                near,
                first: s * slab_len,
                only,
            };
            let x_range = (s * SLAB, (s * SLAB + SLAB).min(g.n[0]) - 1);
            let walk = (x_range, bricks.as_ref(), behind);
            walk_slab(g, local, tris, list, walk, &mut out);
        });
}

/// Each slab's triangles (of those marked, near a marked voxel), in
/// increasing order: listed by runs of triangles in parallel, the runs'
/// lists joined in order.
fn slab_lists(
    g: &Grid,
    local: &[DVec3],
    tris: &[[u32; 3]],
    only: Only,
    bricks: Option<&Bricks>,
) -> Vec<Vec<u32>> {
    let slabs = g.n[0].div_ceil(SLAB);
    let runs: Vec<Vec<Vec<u32>>> = tris
        .par_chunks(LIST_RUN)
        .enumerate()
        .map(|(r, run)| {
            let mut lists: Vec<Vec<u32>> = vec![Vec::new(); slabs];
            for (k, t) in run.iter().enumerate() {
                let ti = r * LIST_RUN + k;
                if only.triangles.is_some_and(|m| !m[ti]) {
                    continue;
                }
                if let Some(b) = bricks {
                    let v = t.map(|i| local[i as usize]);
                    let lo = v[0].min(v[1]).min(v[2]) - DVec3::ONE;
                    let hi = v[0].max(v[1]).max(v[2]) + DVec3::ONE;
                    if !b.any_in(lo, hi) {
                        continue;
                    }
                }
                let xs = t.map(|i| local[i as usize].x);
                let lo = ceil_i(xs[0].min(xs[1]).min(xs[2]) - 1.0).max(0) as usize;
                let hi =
                    (floor_i(xs[0].max(xs[1]).max(xs[2]) + 1.0).max(0) as usize).min(g.n[0] - 1);
                for list in lists.iter_mut().take(hi / SLAB + 1).skip(lo / SLAB) {
                    list.push(ti as u32);
                }
            }
            lists
        })
        .collect();
    (0..slabs)
        .into_par_iter()
        .map(|s| runs.iter().flat_map(|r| r[s].iter().copied()).collect())
        .collect()
}

/// Measures the slab's triangles `list` into `out`, at the slab's x layers
/// `x_range` (see [`band_distances`]); with `behind`, forgets the inside
/// distances past a voxel after.
fn walk_slab(
    g: &Grid,
    local: &[DVec3],
    tris: &[[u32; 3]],
    list: &[u32],
    (x_range, bricks, behind): ((usize, usize), Option<&Bricks>, bool),
    out: &mut SlabOut,
) {
    for &ti in list {
        let tri = Walked::new(tris[ti as usize].map(|i| local[i as usize]), ti);
        for_each_near_column(g, x_range, bricks, behind, &tri, out);
    }
    if behind && !list.is_empty() {
        // Past a voxel the walk holds some triangles, not surely
        // the nearest: those voxels are left to the propagation.
        for (d, n) in out.dist.iter_mut().zip(out.near.iter_mut()) {
            if *d < -1.0 && *n != NONE {
                (*d, *n) = (f32::NEG_INFINITY, NONE);
            }
        }
    }
}

/// Which bricks of `BRICK`³ voxels hold a marked voxel.
struct Bricks {
    n: [usize; 3],
    marked: Vec<bool>,
}

/// Edge of a [`Bricks`] cell (voxels).
const BRICK: usize = 4;

impl Bricks {
    fn of(g: &Grid, mask: &[bool]) -> Self {
        let n = g.n.map(|k| k.div_ceil(BRICK));
        // One x layer of bricks per task; voxels walked in order (no
        // divisions per voxel).
        let layers: Vec<Vec<bool>> = (0..n[0])
            .into_par_iter()
            .map(|bx| {
                let mut marked = vec![false; n[1] * n[2]];
                for x in bx * BRICK..(bx * BRICK + BRICK).min(g.n[0]) {
                    for y in 0..g.n[1] {
                        let row = &mask[g.index(x, y, 0)..g.index(x, y, 0) + g.n[2]];
                        let b = (y / BRICK) * n[2];
                        for (z, m) in row.iter().enumerate() {
                            if *m {
                                marked[b + z / BRICK] = true;
                            }
                        }
                    }
                }
                marked
            })
            .collect();
        Self {
            n,
            marked: layers.concat(),
        }
    }

    /// Whether a marked voxel may lie in the box `lo..hi` (grid units).
    fn any_in(&self, lo: DVec3, hi: DVec3) -> bool {
        let r = |k: usize| {
            let a = (lo[k].ceil().max(0.0) as usize) / BRICK;
            let b = ((hi[k].floor().max(0.0) as usize) / BRICK).min(self.n[k] - 1);
            (a, b)
        };
        let (x, y, z) = (r(0), r(1), r(2));
        (x.0..=x.1).any(|i| {
            (y.0..=y.1)
                .any(|j| (z.0..=z.1).any(|k| self.marked[(i * self.n[1] + j) * self.n[2] + k]))
        })
    }
}

/// A triangle as its walk measures it (grid units): its corners, its
/// normal (the edges' cross product) and unit normal (zero for a degenerate
/// one), its plane offset, its box, its index.
struct Walked {
    v: [DVec3; 3],
    normal: DVec3,
    unit: DVec3,
    offset: f64,
    lo: DVec3,
    hi: DVec3,
    ti: u32,
}

impl Walked {
    /// Triangle `ti`, of corners `v`.
    ///
    /// The distance to the triangle's plane is a lower bound: a voxel
    /// already as near to another triangle as that (less rounding) would
    /// not change, since a slab's triangles come in increasing order and
    /// ties go to the lower (copies lying on one another cost one distance,
    /// not one each). So is the distance to the triangle's box, the better
    /// of the two for a triangle small beside a voxel.
    #[inline]
    fn new(v: [DVec3; 3], ti: u32) -> Self {
        let normal = (v[1] - v[0]).cross(v[2] - v[0]);
        let unit = normal.normalize_or_zero();
        let offset = unit.dot(v[0]);
        let (lo, hi) = (v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2]));
        Self {
            v,
            normal,
            unit,
            offset,
            lo,
            hi,
            ti,
        }
    }
}

/// The slab a walk measures in: its arrays, the grid index of its first
/// voxel, and which voxels are measured.
struct SlabOut<'a, 'b> {
    dist: &'a mut [f32],
    near: &'a mut [u32],
    first: usize,
    only: Only<'b>,
}

/// Measures triangle `t` at the voxels `start`, `start + step`, ... at
/// `along.0..=along.1` on axis `M`, at `across` off it (0 on it), keeping
/// each voxel's nearest (see [`band_distances`]). Generic in the axis and
/// inlined into the walk, so that the axis' terms are fixed when compiled
/// and a column costs no call.
#[inline(always)]
fn measure_column<const M: usize>(
    t: &Walked,
    out: &mut SlabOut,
    (start, step): (usize, usize),
    along: (usize, usize),
    across: [usize; 3],
) {
    let centre = DVec3::new(real(across[0]), real(across[1]), real(across[2]));
    // Along the column only the axis' own terms change: the plane's value is
    // linear in it, the box's distance has a fixed part across it (both
    // worked out at the first voxel measured: most columns of a masked walk
    // have none), summed over the other axes in increasing order. Bounds
    // are compared squared.
    let (k1, k2) = {
        let (u, w) = ((M + 1) % 3, (M + 2) % 3);
        (u.min(w), u.max(w))
    };
    let mut fixed: Option<(f64, f64)> = None;
    let mut idx = start;
    for cm in along.0..=along.1 {
        let here = idx;
        idx += step;
        let o = here - out.first;
        if out.only.voxels.is_some_and(|mk| !mk[here]) || (out.only.inside && out.dist[o] >= 0.0) {
            continue;
        }
        let (plane0, box_across) = *fixed.get_or_insert_with(|| {
            let mut sum = 0.0;
            for k in [k1, k2] {
                let c = centre[k];
                let e = (t.lo[k] - c).max(c - t.hi[k]).max(0.0);
                sum += e * e;
            }
            (t.unit.dot(centre) - t.offset, sum)
        });
        let cur = f64::from(out.dist[o].abs());
        let beaten = |bound_sq: f64| bound_sq * (1.0 - 1e-12) >= cur * cur;
        let c = real(cm);
        let plane = plane0 + t.unit[M] * c;
        let e = (t.lo[M] - c).max(c - t.hi[M]).max(0.0);
        if beaten(plane * plane) || beaten(box_across + e * e) {
            continue;
        }
        let mut q = centre;
        q[M] = c;
        let d = point_triangle_sq(q, t.v).sqrt() as f32;
        keep(&mut out.dist[o], &mut out.near[o], d, t.ti);
    }
}

/// Measures triangle `tri` ([`measure_column`]) at the columns of voxel
/// centres with x in `x_range` that lie within a voxel of its plane and box
/// (a superset of those within a voxel of the triangle), a column at a time
/// so that what does not change along a column is worked out once.
///
/// With `bricks`, blocks of `BRICK` x `BRICK` columns (across the plane)
/// whose bricks along the slab hold no marked voxel are passed over whole:
/// a large triangle buried in the union costs its area in bricks, not in
/// voxels. With `behind`, only the half of the slab behind the plane (and
/// the plane itself, less rounding) is walked.
fn for_each_near_column(
    g: &Grid,
    x_range: (usize, usize),
    bricks: Option<&Bricks>,
    behind: bool,
    tri: &Walked,
    out: &mut SlabOut,
) {
    let Some((r0, r1)) = near_box(g, x_range, tri) else {
        return;
    };
    let slab = Slab::of(tri, behind);
    let m = slab.m;
    let (u, w) = ((m + 1) % 3, (m + 2) % 3);
    // Blocks of columns: one for the whole range, or BRICK x BRICK ones
    // passed over when no brick along their slab is marked.
    let step = if bricks.is_some() {
        BRICK
    } else {
        usize::MAX / 4
    };
    let block = |k: usize, b: usize| ((b * step).max(r0[k]), (b * step + step - 1).min(r1[k]));
    for bu in r0[u] / step..=r1[u] / step {
        let us = block(u, bu);
        for bw in r0[w] / step..=r1[w] / step {
            let ws = block(w, bw);
            if let Some(bricks) = bricks
                && !slab.marked_in(bricks, us, ws, (r0[m], r1[m]))
            {
                continue;
            }
            let columns = (us, ws, (r0[m], r1[m]));
            let plane = (slab.n, slab.d0, slab.reach);
            match m {
                0 => walk_columns::<0>(g, columns, plane, tri, out),
                1 => walk_columns::<1>(g, columns, plane, tri, out),
                _ => walk_columns::<2>(g, columns, plane, tri, out),
            }
        }
    }
}

/// The voxels within a voxel of `tri`'s box, at the x layers `x_range`:
/// their least and greatest index along each axis, if any.
#[inline]
fn near_box(g: &Grid, x_range: (usize, usize), tri: &Walked) -> Option<([usize; 3], [usize; 3])> {
    let (lo, hi) = (tri.lo - DVec3::ONE, tri.hi + DVec3::ONE);
    let mut r0 = [0usize; 3];
    let mut r1 = [0usize; 3];
    for k in 0..3 {
        let cap = if k == 0 { x_range } else { (0, g.n[k] - 1) };
        let a = ceil_i(lo[k]).max(cap.0 as i64);
        let b = floor_i(hi[k]).min(cap.1 as i64);
        if a > b {
            return None;
        }
        // Both at least 0: the caps are.
        (r0[k], r1[k]) = (a as usize, b as usize);
    }
    Some((r0, r1))
}

/// The slab about a triangle's plane that its walk covers, along the axis
/// `m` its normal is most along: the plane `n . q = d0` and the slab's
/// reach below and above it along `m`.
struct Slab {
    n: DVec3,
    m: usize,
    d0: f64,
    reach: (f64, f64),
}

impl Slab {
    /// `tri`'s slab, a voxel wide each side of its plane, or with `behind`
    /// only the back half.
    #[inline]
    fn of(tri: &Walked, behind: bool) -> Self {
        let n = tri.normal;
        let m = if n.abs().max_element() > 0.0 {
            n.abs().to_array().iter().enumerate().fold(
                0,
                |best, (k, a)| {
                    if *a > n.abs()[best] { k } else { best }
                },
            )
        } else {
            2 // a degenerate triangle: walk its box
        };
        let d0 = n.dot(tri.v[0]);
        let half = if n[m] != 0.0 {
            n.length() / n[m].abs()
        } else {
            0.0
        };
        // The slab's extent below and above the plane along m: the back half
        // lies below it where the normal points up m, above where it points
        // down; the plane's own voxels are kept, whatever the rounding.
        let reach = match (behind, n[m] > 0.0) {
            (false, _) => (half, half),
            (true, true) => (half, ON_PLANE),
            (true, false) => (ON_PLANE, half),
        };
        Self { n, m, d0, reach }
    }

    /// The slab's extent along `m` over columns `cu`, `cw` (inclusive
    /// ranges), within `ms`.
    #[inline]
    fn span(
        &self,
        cu: (usize, usize),
        cw: (usize, usize),
        ms: (usize, usize),
    ) -> Option<(usize, usize)> {
        let (n, m, reach) = (self.n, self.m, self.reach);
        let (u, w) = ((m + 1) % 3, (m + 2) % 3);
        let (mut a, mut b) = ms;
        if n[m] != 0.0 {
            let at = |x: usize, y: usize| (self.d0 - n[u] * real(x) - n[w] * real(y)) / n[m];
            let ts = [
                at(cu.0, cw.0),
                at(cu.0, cw.1),
                at(cu.1, cw.0),
                at(cu.1, cw.1),
            ];
            let lo = ts.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = ts.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            a = a.max(ceil_i(lo - reach.0).max(0) as usize);
            b = b.min(floor_i(hi + reach.1).max(0) as usize);
        }
        (a <= b).then_some((a, b))
    }

    /// Whether a brick along the slab over columns `us` x `ws` (within
    /// `ms` along `m`) may hold a marked voxel.
    #[inline]
    fn marked_in(
        &self,
        bricks: &Bricks,
        us: (usize, usize),
        ws: (usize, usize),
        ms: (usize, usize),
    ) -> bool {
        let Some((a, b)) = self.span(us, ws, ms) else {
            return false;
        };
        let (m, u, w) = (self.m, (self.m + 1) % 3, (self.m + 2) % 3);
        let (mut lo, mut hi) = (DVec3::ZERO, DVec3::ZERO);
        (lo[u], hi[u]) = (real(us.0), real(us.1));
        (lo[w], hi[w]) = (real(ws.0), real(ws.1));
        (lo[m], hi[m]) = (real(a), real(b));
        bricks.any_in(lo, hi)
    }
}

/// How far past the plane (voxels along the walk's axis) a walk of the back
/// half of a slab goes: the voxels on the plane, whatever the rounding.
const ON_PLANE: f64 = 1e-7;

/// Measures `tri` at the columns `us` x `ws` (across axis `M`), each cut
/// to the slab that reaches `below` and `above` along `M` from the plane
/// `n . q = d0`, and to `ms` along `M`.
#[allow(clippy::type_complexity)]
fn walk_columns<const M: usize>(
    g: &Grid,
    (us, ws, ms): ((usize, usize), (usize, usize), (usize, usize)),
    (n, d0, (below, above)): (DVec3, f64, (f64, f64)),
    tri: &Walked,
    out: &mut SlabOut,
) {
    let (u, w) = ((M + 1) % 3, (M + 2) % 3);
    let stride = [g.n[1] * g.n[2], g.n[2], 1];
    for cu in us.0..=us.1 {
        for cw in ws.0..=ws.1 {
            let (mut a, mut b) = ms;
            if n[M] != 0.0 {
                let t = (d0 - n[u] * real(cu) - n[w] * real(cw)) / n[M];
                a = a.max(ceil_i(t - below).max(0) as usize);
                b = b.min(floor_i(t + above).max(0) as usize);
            }
            if a > b {
                continue;
            }
            let mut across = [0; 3];
            (across[u], across[w]) = (cu, cw);
            measure_column::<M>(
                tri,
                out,
                (cu * stride[u] + cw * stride[w] + a * stride[M], stride[M]),
                (a, b),
                across,
            );
        }
    }
}

/// A grid index or count as `f64`, by way of `i64`: one instruction, where
/// `usize as f64` is several on x86-64 (there is no unsigned conversion).
/// Exact for the grid's sizes (below 2^53).
#[inline(always)]
pub(crate) fn real(x: usize) -> f64 {
    x as i64 as f64
}

/// `x.floor()` as an integer: one rounding instruction on the x86-64-v2
/// this is built for (`.cargo/config.toml`), where `f64::floor` is a libm
/// call on baseline x86-64 (it runs per row and per column of every
/// triangle). Saturating beyond the range of `i64` (a NaN is 0).
#[cfg(any(not(target_arch = "x86_64"), target_feature = "sse4.1"))]
pub(crate) fn floor_i(x: f64) -> i64 {
    x.floor() as i64
}

/// `x.ceil()` as an integer, as [`floor_i`].
#[cfg(any(not(target_arch = "x86_64"), target_feature = "sse4.1"))]
pub(crate) fn ceil_i(x: f64) -> i64 {
    x.ceil() as i64
}

/// `x.floor()` as an integer, by truncation, on baseline x86-64 (no libm
/// call); the same values.
#[cfg(all(target_arch = "x86_64", not(target_feature = "sse4.1")))]
pub(crate) fn floor_i(x: f64) -> i64 {
    let t = x as i64;
    t.saturating_sub(i64::from((t as f64) > x))
}

/// `x.ceil()` as an integer, as [`floor_i`].
#[cfg(all(target_arch = "x86_64", not(target_feature = "sse4.1")))]
pub(crate) fn ceil_i(x: f64) -> i64 {
    let t = x as i64;
    t.saturating_add(i64::from((t as f64) < x))
}

/// The 26 neighbours' index offsets (valid for voxels off the border).
pub(crate) fn neighbour_offsets(g: &Grid) -> Vec<isize> {
    neighbour_steps(g).into_iter().map(|(o, _)| o).collect()
}

/// The 26 neighbours, each as its index offset and its step along x, y, z.
pub(crate) fn neighbour_steps(g: &Grid) -> Vec<(isize, [i64; 3])> {
    let (sy, sx) = (g.n[2] as isize, (g.n[1] * g.n[2]) as isize);
    let mut out = Vec::with_capacity(26);
    for dx in -1..=1i64 {
        for dy in -1..=1i64 {
            for dz in -1..=1i64 {
                if (dx, dy, dz) != (0, 0, 0) {
                    out.push((
                        dx as isize * sx + dy as isize * sy + dz as isize,
                        [dx, dy, dz],
                    ));
                }
            }
        }
    }
    out
}

/// Carries the nearest triangle `layers` voxels farther from the voxels
/// that have one: into the solid only, or to both sides when `outside`.
/// The grid's outer layer is left as it is. Returns every voxel of the
/// side(s) propagated that has a nearest triangle now, in index order (the
/// voxels a caller's later passes need, without a scan of the grid).
///
/// The last layer's voxels farther than `beyond` from every candidate
/// triangle get a distance past `beyond`, not their exact one: a caller
/// that keeps only the distances under it has its answer without them.
///
/// With `within` (the voxels a caller reads, whose band was all that was
/// measured), a piece of the grid holding none of them is passed over: it
/// has no seed, and nothing in it is claimed.
pub(crate) fn propagate(
    field: &mut Field,
    local: &[DVec3],
    tris: &[[u32; 3]],
    (layers, outside, beyond): (usize, bool, f32),
    within: Option<&[bool]>,
) -> Vec<usize> {
    let offsets = neighbour_offsets(&field.grid);
    let planes = Planes::of(&field.grid, local, tris);
    let (mut front, claims) = seeds_and_claims(field, outside, within);
    // A voxel's coordinates are divided out once, its neighbours' follow
    // from the steps.
    let steps = neighbour_steps(&field.grid);
    for layer in 0..layers {
        let cap = if layer + 1 == layers {
            beyond
        } else {
            f32::INFINITY
        };
        let next = claim_layer(&field.grid, &claims, &steps, &front);
        if next.is_empty() {
            break;
        }
        let measure = (local, tris, &planes, &offsets[..]);
        measure_layer(field, &claims.claimed, &next, measure, cap);
        front = next;
    }
    drop(front);
    claimed_voxels(&claims.claimed, &field.dist, outside)
}

/// The bit maps of [`propagate`]: `claimed`, one bit a voxel, set from the
/// start for those with a triangle; `side`, the side propagated (none when
/// both sides are).
struct Claims {
    claimed: Vec<AtomicU64>,
    side: Vec<u64>,
    outside: bool,
}

/// The seeds (the voxels of the side propagated with a nearest triangle)
/// in pieces, and the bit maps, from one pass over the grid.
///
/// Each voxel is claimed once, by whichever neighbour reaches it first:
/// which one does not matter, as a voxel's distance is the least over all
/// its neighbours' triangles, so the result does not depend on the order of
/// the work (the layer's order varies, its members and values do not). A
/// claim reads two bit maps that stay in cache, not the grid's arrays. A
/// layer is kept in pieces, as its parts of the work found it: no list of a
/// whole layer is gathered and copied.
fn seeds_and_claims(
    field: &Field,
    outside: bool,
    within: Option<&[bool]>,
) -> (Vec<Vec<usize>>, Claims) {
    let (dist, near) = (&field.dist, &field.near);
    let scanned: Vec<(Vec<usize>, Vec<u64>, Vec<u64>)> = dist
        .par_chunks(PIECE)
        .zip(near.par_chunks(PIECE))
        .enumerate()
        .map(|(k, (d, n))| {
            let (mut seeds, mut with, mut inside) = (Vec::new(), Vec::new(), Vec::new());
            if within.is_some_and(|w| !w[k * PIECE..k * PIECE + d.len()].contains(&true)) {
                let words = d.len().div_ceil(64);
                return (
                    seeds,
                    vec![0; words],
                    vec![0; if outside { 0 } else { words }],
                );
            }
            for (w, (d, n)) in d.chunks(64).zip(n.chunks(64)).enumerate() {
                // The words first, in loops without branches; the seeds
                // then from their bits.
                let (mut has, mut ins) = (0u64, 0u64);
                for (b, n) in n.iter().enumerate() {
                    has |= u64::from(*n != NONE) << b;
                }
                for (b, d) in d.iter().enumerate() {
                    ins |= u64::from(*d < 0.0) << b;
                }
                let mut bits = if outside { has } else { has & ins };
                while bits != 0 {
                    seeds.push(k * PIECE + w * 64 + bits.trailing_zeros() as usize);
                    bits &= bits - 1;
                }
                with.push(has);
                if !outside {
                    inside.push(ins);
                }
            }
            (seeds, with, inside)
        })
        .collect();
    let mut front: Vec<Vec<usize>> = Vec::new();
    let (mut claimed, mut side) = (Vec::new(), Vec::new());
    for (seeds, with, inside) in scanned {
        if !seeds.is_empty() {
            front.push(seeds);
        }
        claimed.extend(with.into_iter().map(AtomicU64::new));
        side.extend(inside);
    }
    let claims = Claims {
        claimed,
        side,
        outside,
    };
    (front, claims)
}

/// The next layer: the neighbours of the `front` (off the grid's outer
/// layer) on the side propagated that no voxel has claimed, each claimed
/// now, in pieces.
fn claim_layer(
    g: &Grid,
    claims: &Claims,
    steps: &[(isize, [i64; 3])],
    front: &[Vec<usize>],
) -> Vec<Vec<usize>> {
    let (claimed, side, outside) = (&claims.claimed, &claims.side, claims.outside);
    let on_side = |j: usize| outside || has_bit(side[j / 64], j);
    let n = g.n.map(|x| x as i64);
    let border = move |c: [i64; 3]| (0..3).any(|k| c[k] == 0 || c[k] + 1 == n[k]);
    let claim = |i: usize, out: &mut Vec<usize>| {
        let c = g.coords(i).map(|x| x as i64);
        if border(c) {
            return;
        }
        // Two voxels or more from the grid's faces, no neighbour is on
        // one.
        let inner = (0..3).all(|k| c[k] >= 2 && c[k] + 2 < n[k]);
        for (o, d) in steps {
            let j = i.wrapping_add_signed(*o);
            // A clear bit: no nearest triangle yet, nor claimed.
            let word = &claimed[j / 64];
            if !has_bit(word.load(Ordering::Relaxed), j)
                && on_side(j)
                && (inner || !border([c[0] + d[0], c[1] + d[1], c[2] + d[2]]))
                && !has_bit(word.fetch_or(1 << (j % 64), Ordering::Relaxed), j)
            {
                out.push(j);
            }
        }
    };
    front
        .par_iter()
        .flat_map(|p| p.par_chunks(PIECE))
        .map(|part| {
            let mut out = Vec::new();
            for &i in part {
                claim(i, &mut out);
            }
            out
        })
        .filter(|p| !p.is_empty())
        .collect()
}

/// Gives each voxel of the layer `next` the nearest of its neighbours'
/// nearest triangles ([`nearest_of`], capped at `cap`), keeping its side.
fn measure_layer(
    field: &mut Field,
    claimed: &[AtomicU64],
    next: &[Vec<usize>],
    (local, tris, planes, offsets): (&[DVec3], &[[u32; 3]], &Planes, &[isize]),
    cap: f32,
) {
    let (g, near) = (&field.grid, &field.near);
    let nearest = |j: usize| {
        let c = g.coords(j);
        let q = DVec3::new(real(c[0]), real(c[1]), real(c[2]));
        // Neighbours mostly share their nearest triangles: each
        // distinct one is a candidate, with its plane's distance as
        // a lower bound on its own.
        let mut cands = [(0.0f32, NONE); 26];
        let mut count = 0;
        for o in offsets {
            // Only a voxel with its bit set may have a triangle.
            let k = j.wrapping_add_signed(*o);
            if !has_bit(claimed[k / 64].load(Ordering::Relaxed), k) {
                continue;
            }
            let n = near[k];
            if n == NONE || cands[..count].iter().any(|c| c.1 == n) {
                continue;
            }
            cands[count] = (planes.below(n, q), n);
            count += 1;
        }
        nearest_of(&mut cands[..count], cap, |n| {
            let v = tris[n as usize].map(|i| local[i as usize]);
            point_triangle_sq(q, v).sqrt() as f32
        })
    };
    let found: Vec<Vec<(f32, u32)>> = next
        .par_iter()
        .map(|p| p.iter().map(|&j| nearest(j)).collect())
        .collect();
    for (p, f) in next.iter().zip(found) {
        for (&j, (d, t)) in p.iter().zip(f) {
            field.dist[j] = if field.dist[j] < 0.0 { -d } else { d };
            field.near[j] = t;
        }
    }
}

/// Every voxel with a nearest triangle now has its bit: the seeds (and any
/// voxel of a side not propagated) and every voxel a layer claimed. Read
/// off in index order, the seeds' side only.
fn claimed_voxels(claimed: &[AtomicU64], dist: &[f32], outside: bool) -> Vec<usize> {
    let words = PIECE / 64;
    let parts: Vec<Vec<usize>> = claimed
        .par_chunks(words)
        .enumerate()
        .map(|(k, ws)| {
            let mut out = Vec::new();
            for (w, word) in ws.iter().enumerate() {
                let mut bits = word.load(Ordering::Relaxed);
                while bits != 0 {
                    let i = (k * words + w) * 64 + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    if outside || dist[i] < 0.0 {
                        out.push(i);
                    }
                }
            }
            out
        })
        .collect();
    parts.concat()
}

/// Whether `word` (word `i / 64` of a bit map: bit `i % 64`) has `i`'s bit.
fn has_bit(word: u64, i: usize) -> bool {
    word & (1 << (i % 64)) != 0
}

/// Voxels a piece of a layer's work takes (see [`propagate`]).
const PIECE: usize = 4096;

/// Every triangle's plane (unit normal and offset, grid units, in `f32`):
/// the distance to a triangle is at least the distance to its plane, less
/// the planes' rounding.
struct Planes {
    planes: Vec<[f32; 4]>,
    /// Past the rounding of the stored planes and of the distances, for
    /// points and vertices within `scale` of the origin: a rounded normal
    /// is off by under 1e-7, an offset by under 1e-7 of `scale`, so a bound
    /// by under 5e-7 `scale`.
    margin: f64,
}

impl Planes {
    fn of(grid: &Grid, local: &[DVec3], tris: &[[u32; 3]]) -> Self {
        let far = local
            .par_iter()
            .map(|p| p.abs().max_element())
            .reduce(|| 0.0, f64::max);
        let scale = grid.n.iter().fold(far, |m, &n| m.max(n as f64));
        let planes = tris
            .par_iter()
            .map(|t| {
                let v = t.map(|i| local[i as usize]);
                let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
                let n = e1.cross(e2);
                // A sliver's normal is not known well enough to bound with:
                // a zero plane, whose bound is 0 (its distance, 0, less the
                // margin).
                let sliver = 1e-12 * e1.length_squared() * e2.length_squared();
                if n.length_squared().partial_cmp(&sliver) != Some(std::cmp::Ordering::Greater) {
                    return [0.0; 4];
                }
                let n = n.normalize().as_vec3();
                [n.x, n.y, n.z, n.as_dvec3().dot(v[0]) as f32]
            })
            .collect();
        Self {
            planes,
            margin: 1e-6 * (1.0 + scale),
        }
    }

    /// A lower bound on the distance from `q` to triangle `t`, as the `f32`
    /// its exact distance would round to or below (0 for a degenerate
    /// triangle or a sliver).
    fn below(&self, t: u32, q: DVec3) -> f32 {
        let [a, b, c, o] = self.planes[t as usize].map(f64::from);
        ((a * q.x + b * q.y + c * q.z - o).abs() - self.margin).max(0.0) as f32
    }
}

/// The nearest of the candidates `(lower bound, triangle)` by `exact`
/// distance, ties to the lower triangle: the same answer as measuring every
/// one, measuring in order of the bounds and stopping at the first bound
/// past the best (which neither it nor any later one can beat or tie).
/// Once neither the best nor any bound left is under `cap`, it stops with
/// a distance of at least `cap` (a bound, when nothing was measured).
fn nearest_of(cands: &mut [(f32, u32)], cap: f32, exact: impl Fn(u32) -> f32) -> (f32, u32) {
    // Insertion sort: at most 26, mostly a handful.
    for k in 1..cands.len() {
        let mut m = k;
        while m > 0 && cands[m - 1].0 > cands[m].0 {
            cands.swap(m - 1, m);
            m -= 1;
        }
    }
    let (mut d, mut t) = (f32::INFINITY, NONE);
    for &(bound, n) in cands.iter() {
        if bound > d {
            break;
        }
        if bound >= cap && d >= cap {
            if t == NONE {
                (d, t) = (bound, n);
            }
            break;
        }
        let e = exact(n);
        if e < d || (e == d && n < t) {
            (d, t) = (e, n);
        }
    }
    (d, t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::TriMesh;

    fn inside_count(m: &TriMesh, lo: [f32; 3], hi: [f32; 3], h: f64) -> usize {
        let grid = Grid::around(lo, hi, h, 2);
        let local: Vec<DVec3> = m.positions.iter().map(|p| grid.local(*p)).collect();
        let mut d = Vec::new();
        winding_inside(&grid, &local, &m.triangles, &mut d);
        d.iter().filter(|v| **v < 0.0).count()
    }

    #[test]
    fn filled_memory_holds_the_value_everywhere() {
        let piece = FILL_PIECE / 4;
        for len in [0, 1, 1023, piece - 1, piece, 3 * piece + 17] {
            let v = filled(len, 0xdead_beef_u32);
            assert_eq!(v.len(), len);
            assert!(v.iter().all(|x| *x == 0xdead_beef), "{len}");
            let w = filled(len, f32::NEG_INFINITY);
            assert!(w.iter().all(|x| *x == f32::NEG_INFINITY), "{len}");
        }
        // Refilled in place when long enough, in new memory when not.
        let mut v = vec![1u32; 10];
        refill(&mut v, 4, 7);
        assert_eq!(v, [7; 4]);
        refill(&mut v, 3 * piece, 9);
        assert_eq!(v.len(), 3 * piece);
        assert!(v.iter().all(|x| *x == 9));
    }

    #[test]
    fn nearest_of_is_the_least_exact_distance_and_a_cap_keeps_the_side() {
        let mut rng = crate::technique::exploded::Rng::new(11);
        let mut unit = move || (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        for round in 0..2000 {
            let count = 1 + round % 12;
            // Exact distances in 0..4, bounds at or under them; a few ties.
            // Triangle numbers (t * 7) % 13: distinct, not in order.
            let mut exact = [0.0f32; 13];
            let mut cands: Vec<(f32, u32)> = (0..count as u32)
                .map(|t| {
                    let n = (t * 7) % 13;
                    exact[n as usize] = (unit() * 8.0).round() / 2.0;
                    (exact[n as usize] * unit(), n)
                })
                .collect();
            let of = |n: u32| exact[n as usize];
            let truth = cands
                .iter()
                .map(|c| (of(c.1), c.1))
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                .unwrap();
            let mut work = cands.clone();
            assert_eq!(nearest_of(&mut work, f32::INFINITY, of), truth);
            let cap = unit() * 4.0;
            let (d, t) = nearest_of(&mut cands, cap, of);
            if truth.0 < cap {
                assert_eq!((d, t), truth, "under the cap {cap}");
            } else {
                assert!(d >= cap && t != NONE, "{d} for a cap of {cap}");
            }
        }
    }

    #[test]
    fn surface_voxels_are_those_with_a_face_neighbour_of_the_other_side() {
        let mut rng = crate::technique::exploded::Rng::new(5);
        for round in 0..300 {
            let n = [1 + round % 6, 1 + round % 5, 1 + round % 9];
            let grid = Grid {
                origin: DVec3::ZERO,
                h: 1.0,
                n,
            };
            // Sparse, dense and columns of runs.
            let p = [2, 5, 8][round % 3];
            let dist: Vec<f32> = (0..grid.len())
                .map(|_| {
                    if rng.next_u64() % 10 < p {
                        f32::NEG_INFINITY
                    } else {
                        f32::INFINITY
                    }
                })
                .collect();
            let field = Field {
                near: vec![NONE; grid.len()],
                dist,
                grid,
                simple: true,
            };
            let (mut outer, mut inner) = (vec![true; 3], Vec::new());
            field.surface_voxels(&mut outer, &mut inner);
            let g = &field.grid;
            for i in 0..g.len() {
                let c = g.coords(i).map(|v| v as i64);
                let side = field.dist[i] < 0.0;
                let differs = [[1, 0, 0], [0, 1, 0], [0, 0, 1]].iter().any(|d| {
                    [-1i64, 1].iter().any(|s| {
                        let q: Vec<i64> = (0..3).map(|k| c[k] + s * d[k]).collect();
                        (0..3).all(|k| q[k] >= 0 && q[k] < n[k] as i64) && {
                            let j = g.index(q[0] as usize, q[1] as usize, q[2] as usize);
                            (field.dist[j] < 0.0) != side
                        }
                    })
                });
                assert_eq!(inner[i], differs && side, "inner {c:?} in {n:?}");
                assert_eq!(outer[i], differs && !side, "outer {c:?} in {n:?}");
            }
        }
    }

    #[test]
    fn winding_counts_a_box_exactly() {
        // Faces, edges and corners exactly on voxel centres: each centre on
        // the surface is counted once (half-open along every axis).
        let m = TriMesh::cuboid([0.0; 3], [4.0; 3]);
        assert_eq!(inside_count(&m, [0.0; 3], [4.0; 3], 0.25), 16 * 16 * 16);
        // Faces between centres: the centres strictly inside.
        let m = TriMesh::cuboid([0.1, 0.2, 0.3], [3.1, 2.2, 1.3]);
        assert_eq!(inside_count(&m, [0.0; 3], [4.0; 3], 0.25), 12 * 8 * 4);
    }

    #[test]
    fn winding_counts_a_turned_box_by_its_volume() {
        let mut m = TriMesh::cuboid([-2.0, -1.5, -1.0], [2.0, 1.5, 1.0]);
        let (s, c) = 0.5f32.sin_cos();
        for p in &mut m.positions {
            let [x, y, z] = *p;
            let (x, y) = (c * x - s * y, s * x + c * y);
            let (y, z) = (c * y - s * z, s * y + c * z);
            *p = [x, y, z];
        }
        let (lo, hi) = m.bounds();
        let n = inside_count(&m, lo, hi, 0.05) as f64;
        let expected = 24.0 / 0.05f64.powi(3);
        assert!((n - expected).abs() < 0.01 * expected, "{n} for {expected}");
    }

    /// A bumpy ball: an icosphere's vertices pushed in along their own rays
    /// by seeded amounts, so it is closed, oriented and does not cross
    /// itself, yet concave in many places.
    fn bumpy_ball(seed: u64) -> TriMesh {
        let ball = crate::synth::Shape::icosphere(4.0, 3);
        let mut rng = crate::technique::exploded::Rng::new(seed);
        let positions = ball
            .positions
            .iter()
            .map(|p| {
                let k = 0.55 + 0.45 * (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
                p.map(|x| x * k)
            })
            .collect();
        let triangles = ball.indices.chunks(3).map(|t| [t[0], t[1], t[2]]).collect();
        TriMesh {
            positions,
            triangles,
        }
    }

    #[test]
    fn an_inside_band_walked_behind_each_triangle_measures_what_the_whole_walk_does() {
        let mut fronts = 0;
        for seed in 1..=6 {
            let m = bumpy_ball(seed);
            let (lo, hi) = m.bounds();
            let grid = Grid::around(lo, hi, 0.2, 2);
            let local: Vec<DVec3> = m.positions.iter().map(|p| grid.local(*p)).collect();
            let measured = |only: Only| {
                let g = Grid::around(lo, hi, 0.2, 2);
                let mut f = Field::inside(g, &local, &m.triangles);
                band_distances(&mut f, &local, &m.triangles, only);
                f
            };
            let half = measured(Only {
                inside: true,
                ..Only::default()
            });
            let whole = measured(Only::default());
            let mut inside = 0;
            for i in 0..grid.len() {
                if whole.dist[i] >= 0.0 {
                    continue;
                }
                // Within a voxel: measured by both, the same distance;
                // farther: left to the propagation.
                let near = whole.near[i] != NONE && whole.dist[i] >= -1.0;
                assert_eq!(half.near[i] != NONE, near, "seed {seed}: {}", whole.dist[i]);
                if !near {
                    continue;
                }
                inside += 1;
                let (a, b) = (half.dist[i], whole.dist[i]);
                assert!((a - b).abs() <= 1e-6, "{a} {b}");
                // The half walk's pick has the voxel behind it, or on it.
                let c = DVec3::from(grid.coords(i).map(real));
                let t = m.triangles[half.near[i] as usize].map(|v| local[v as usize]);
                let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
                assert!(n.dot(c - t[0]) <= 2e-7, "{}", n.dot(c - t[0]));
                // The whole walk's pick lies in front of its triangle where
                // a tie went to it: the case the half walk leaves out.
                let t = m.triangles[whole.near[i] as usize].map(|v| local[v as usize]);
                let n = (t[1] - t[0]).cross(t[2] - t[0]);
                fronts += usize::from(n.dot(c - t[0]) > 1e-9 * n.length());
            }
            assert!(inside > 1000, "seed {seed}: {inside}");
        }
        assert!(
            fronts > 0,
            "no inside voxel's pick lay in front of its triangle"
        );
    }

    #[test]
    fn crossing_bodies_are_not_simple_and_get_the_whole_walk() {
        let a = TriMesh::cuboid([0.0; 3], [2.0; 3]);
        let b = TriMesh::cuboid([1.0, 0.5, 0.5], [3.0, 1.5, 1.5]);
        let mut m = a.clone();
        let k = m.positions.len() as u32;
        m.append(&b);
        let (lo, hi) = m.bounds();
        let measured = |mesh: &TriMesh, only: Only| {
            let g = Grid::around(lo, hi, 0.1, 2);
            let local: Vec<DVec3> = mesh.positions.iter().map(|p| g.local(*p)).collect();
            let mut f = Field::inside(g, &local, &mesh.triangles);
            band_distances(&mut f, &local, &mesh.triangles, only);
            f
        };
        let inside = Only {
            inside: true,
            ..Only::default()
        };
        assert!(measured(&a, inside).simple);
        let (half, whole) = (measured(&m, inside), measured(&m, Only::default()));
        assert!(!half.simple);
        // Every inside voxel as the whole walk has it, b's faces buried in a
        // among the nearest.
        let mut buried = 0;
        for i in 0..whole.dist.len() {
            if whole.dist[i] < 0.0 {
                assert_eq!((half.dist[i], half.near[i]), (whole.dist[i], whole.near[i]));
                let x = whole.grid.origin.x + whole.grid.coords(i)[0] as f64 * whole.grid.h;
                buried += usize::from(whole.near[i] >= k && whole.near[i] != NONE && x < 1.9);
            }
        }
        assert!(buried > 0);
    }
}
