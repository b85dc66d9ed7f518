//! What the wall probe ([`super::walls`]) can settle before it measures a
//! distance on its grid.
//!
//! Every triangle lies in the voxel cells its bounding box touches (a cell
//! is the unit cube about a voxel centre), so the distance from a voxel
//! centre to the mesh is at least its distance to the nearest such cell: a
//! lower bound on every depth the probe would measure, from one bit a voxel.
//! It settles most of a solid:
//!
//! - an inside voxel whose bound reaches `r` (half the wall) is **surely
//!   core**: whatever the probe would measure there is at least `r`;
//! - an inside voxel within `r + t` of one whose bound reaches `t` (`r`, or
//!   `deep`, the largest radius the probe gives a core voxel's ball) is
//!   **surely not thin**: that core voxel's ball comes within `r` of it
//!   (the probe's opening);
//! - a triangle whose voxel a voxel and a half behind it is outside the
//!   solid, or inside with a bound of half a voxel, has its
//!   [`super::walls::Probed::ray_from`] answer.
//!
//! A second look measures a few exact distances, to the triangles of the
//! cells that could be nearer than the bound asks: the voxels that could
//! prove an open one core (those within `2 r` of it whose own cell is
//! free), and the voxels behind the triangles left, whose depth is then the
//! distance measured (the band's own, to the nearest triangle).
//!
//! What is left (the **open** voxels: inside and not surely not thin, and
//! the voxels behind triangles whose depth is in doubt) is measured as
//! before, on the voxels its answers read: an open voxel's neighbours
//! within the opening's reach, a voxel more for the middles' neighbours and
//! the propagation's layers, from the triangles whose boxes come within a
//! voxel of them (the band of the others writes none). So the probe's
//! answer is the one it gives measuring everything, voxel for voxel (the
//! tests compare the two), at a cost that follows the open voxels, which on
//! a solid with walls well over the limit are a small share of its inside
//! (`cargo bench --bench temporal` times the default job, whose probe this
//! is, against `--min-wall 0`, which runs none).
//! Where more than one voxel in [`OPEN_SHARE`] of the surface's cells is
//! still open after the first step (thin parts everywhere, or a grid so
//! fine beside the wall that the bound is too loose), measuring everything
//! is cheaper, and the probe does that.
//!
//! The comparisons are the probe's own, in `f32` as it makes them: a bound
//! settles a voxel only when the smallest distance it allows, less a margin
//! for the rounding of measured distances ([`ROUNDING`], where theirs is
//! some 1e-13 voxel), still passes the probe's test in `f32`. Half walls of
//! more than [`MAX_HALF_WALL`] voxels (meshes a few limits across, whose
//! grids are small) and meshes with a corner that is not a finite number are
//! measured whole.

use glam::DVec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crate::raster::{Field, Grid, point_triangle_sq};

/// One bit per voxel, column by column: column `x ny + y` holds z in
/// `words` 64-bit words.
#[derive(Clone)]
pub(crate) struct Bits {
    n: [usize; 3],
    words: usize,
    bits: Vec<u64>,
}

impl Bits {
    fn new(n: [usize; 3]) -> Self {
        let words = n[2].div_ceil(64).max(1);
        Self {
            n,
            words,
            bits: vec![0; n[0] * n[1] * words],
        }
    }

    fn column(&self, c: usize) -> &[u64] {
        &self.bits[c * self.words..(c + 1) * self.words]
    }

    /// Whether voxel (column `c`, `z`) is set.
    fn has(&self, c: usize, z: usize) -> bool {
        self.bits[c * self.words + z / 64] >> (z % 64) & 1 != 0
    }

    /// Whether grid voxel `i` is set.
    pub fn contains(&self, g: &Grid, i: usize) -> bool {
        let [x, y, z] = g.coords(i);
        self.has(x * self.n[1] + y, z)
    }

    fn count(&self) -> usize {
        self.bits.par_iter().map(|w| w.count_ones() as usize).sum()
    }

    fn any(&self) -> bool {
        self.bits.par_iter().any(|w| *w != 0)
    }

    /// The voxels set in `self` and not in `other`.
    fn and_not(mut self, other: &Bits) -> Bits {
        self.bits
            .par_iter_mut()
            .zip(&other.bits)
            .for_each(|(a, b)| *a &= !b);
        self
    }

    /// Each column dilated along z by `e`: bit `z` set when any of `z - e
    /// ..= z + e` is.
    fn along_z(&self, e: usize) -> Vec<u64> {
        let w = self.words;
        let mut out = self.bits.clone();
        if e == 0 {
            return out;
        }
        let tail = self.n[2] % 64;
        out.par_chunks_mut(w)
            .zip(self.bits.par_chunks(w))
            .for_each(|(dst, src)| {
                let word = |j: Option<usize>| j.and_then(|j| src.get(j)).copied().unwrap_or(0);
                for s in 1..=e.min(self.n[2]) {
                    let (q, b) = (s / 64, s % 64);
                    for (k, d) in dst.iter_mut().enumerate() {
                        // Up (bit z - s to z), and down (bit z + s to z).
                        let (lo, lo2) = (word(k.checked_sub(q)), word(k.checked_sub(q + 1)));
                        let (hi, hi2) = (word(Some(k + q)), word(Some(k + q + 1)));
                        *d |= if b == 0 {
                            lo | hi
                        } else {
                            (lo << b) | (lo2 >> (64 - b)) | (hi >> b) | (hi2 << (64 - b))
                        };
                    }
                }
                if tail != 0 {
                    dst[w - 1] &= (1u64 << tail) - 1;
                }
            });
        out
    }

    /// The dilation of the set by `shape`: each `(dx, dy, e)` spreads a set
    /// voxel to column `(x + dx, y + dy)` from `z - e` to `z + e`. A few
    /// voxels are spread one by one, a cost that follows the voxels set;
    /// more, word by word over the grid, a cost that follows the grid (a
    /// voxel spread costs about what a few words swept do, per shape
    /// column, hence the share at which the two change places).
    fn dilated(&self, shape: &[(i64, i64, usize)]) -> Bits {
        if self.count() * 4 <= self.bits.len() {
            self.spread(shape)
        } else {
            self.swept(shape)
        }
    }

    /// [`Bits::dilated`] voxel by voxel: the work follows the voxels set.
    fn spread(&self, shape: &[(i64, i64, usize)]) -> Bits {
        let (nx, ny, nz, w) = (self.n[0] as i64, self.n[1] as i64, self.n[2], self.words);
        let mut out = Bits::new(self.n);
        for (c, column) in self.bits.chunks(w).enumerate() {
            let (x, y) = ((c as i64) / ny, (c as i64) % ny);
            for (k, word) in column.iter().enumerate() {
                let mut bits = *word;
                while bits != 0 {
                    let z = k * 64 + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    for &(dx, dy, e) in shape {
                        let (tx, ty) = (x + dx, y + dy);
                        if !(0..nx).contains(&tx) || !(0..ny).contains(&ty) {
                            continue;
                        }
                        let t = (tx * ny + ty) as usize;
                        let words = ZWords {
                            z: z.saturating_sub(e),
                            last: (z + e).min(nz - 1),
                        };
                        for (j, m) in words {
                            out.bits[t * w + j] |= m;
                        }
                    }
                }
            }
        }
        out
    }

    /// [`Bits::dilated`] word by word over the grid: the work follows the
    /// grid and the shape.
    fn swept(&self, shape: &[(i64, i64, usize)]) -> Bits {
        let (nx, ny, w) = (self.n[0] as i64, self.n[1] as i64, self.words);
        let mut es: Vec<usize> = shape.iter().map(|s| s.2).collect();
        es.sort_unstable();
        es.dedup();
        let along: Vec<(usize, Vec<u64>)> = es.iter().map(|&e| (e, self.along_z(e))).collect();
        let of = |e: usize| &along.iter().find(|a| a.0 == e).expect("listed").1;
        let mut out = Bits::new(self.n);
        out.bits
            .par_chunks_mut(ny as usize * w)
            .enumerate()
            .for_each(|(x, layer)| {
                for &(dx, dy, e) in shape {
                    let sx = x as i64 - dx;
                    if !(0..nx).contains(&sx) {
                        continue;
                    }
                    // The columns `y` whose source `y - dy` is on the
                    // grid are one run of words, in the source as here.
                    let (y0, y1) = (dy.max(0), (ny + dy).min(ny));
                    if y0 >= y1 {
                        continue;
                    }
                    let len = (y1 - y0) as usize * w;
                    let from = &of(e)[(sx * ny + y0 - dy) as usize * w..][..len];
                    let to = &mut layer[y0 as usize * w..][..len];
                    for (t, f) in to.iter_mut().zip(from) {
                        *t |= f;
                    }
                }
            });
        out
    }

    /// The dilation of the set by the box `-g..=g` along every axis, one
    /// axis at a time.
    fn boxed(&self, g: usize) -> Bits {
        let (nx, ny, w) = (self.n[0], self.n[1], self.words);
        let z = Bits {
            n: self.n,
            words: w,
            bits: self.along_z(g),
        };
        // Across y, within each x layer.
        let mut y = Bits::new(self.n);
        y.bits
            .par_chunks_mut(ny * w)
            .zip(z.bits.par_chunks(ny * w))
            .for_each(|(dst, src)| {
                for c in 0..ny {
                    let to = &mut dst[c * w..(c + 1) * w];
                    for s in c.saturating_sub(g)..=(c + g).min(ny - 1) {
                        for (t, f) in to.iter_mut().zip(&src[s * w..(s + 1) * w]) {
                            *t |= f;
                        }
                    }
                }
            });
        // Across x, layer by layer.
        let mut out = Bits::new(self.n);
        let layer = ny * w;
        out.bits
            .par_chunks_mut(layer)
            .enumerate()
            .for_each(|(x, dst)| {
                for s in x.saturating_sub(g)..=(x + g).min(nx - 1) {
                    for (t, f) in dst.iter_mut().zip(&y.bits[s * layer..(s + 1) * layer]) {
                        *t |= f;
                    }
                }
            });
        out
    }

    /// The voxels set in either.
    fn or(mut self, other: &Bits) -> Bits {
        self.bits
            .par_iter_mut()
            .zip(&other.bits)
            .for_each(|(a, b)| *a |= b);
        self
    }

    /// The voxels set in both.
    fn and(mut self, other: &Bits) -> Bits {
        self.bits
            .par_iter_mut()
            .zip(&other.bits)
            .for_each(|(a, b)| *a &= b);
        self
    }

    /// The grid indices of the voxels set, in order.
    fn voxels(&self, g: &Grid) -> Vec<u32> {
        let (ny, w) = (self.n[1], self.words);
        self.bits
            .par_chunks(w)
            .enumerate()
            .flat_map_iter(|(c, col)| {
                let (x, y) = (c / ny, c % ny);
                col.iter().enumerate().flat_map(move |(k, word)| {
                    let mut bits = *word;
                    std::iter::from_fn(move || {
                        (bits != 0).then(|| {
                            let z = k * 64 + bits.trailing_zeros() as usize;
                            bits &= bits - 1;
                            g.index(x, y, z) as u32
                        })
                    })
                })
            })
            .collect()
    }

    /// Sets voxel (column `c`, `z`).
    fn set(&mut self, c: usize, z: usize) {
        self.bits[c * self.words + z / 64] |= 1 << (z % 64);
    }

    /// The voxels set, as a mask over the grid's indices.
    fn mask(&self) -> Vec<bool> {
        let (ny, nz) = (self.n[1], self.n[2]);
        let mut mask = vec![false; self.n[0] * ny * nz];
        mask.par_chunks_mut(ny * nz)
            .enumerate()
            .for_each(|(x, layer)| {
                for y in 0..ny {
                    let col = self.column(x * ny + y);
                    for (k, word) in col.iter().enumerate() {
                        let mut bits = *word;
                        while bits != 0 {
                            let z = k * 64 + bits.trailing_zeros() as usize;
                            bits &= bits - 1;
                            layer[y * nz + z] = true;
                        }
                    }
                }
            });
        mask
    }
}

/// A shape of offsets symmetric in z and widest at `dz = 0` (a ball, a
/// box) as its columns `(dx, dy, e)`: the offsets `(dx, dy, -e..=e)`.
fn columns_of(offsets: &[[i64; 3]]) -> Vec<(i64, i64, usize)> {
    let mut cols: Vec<(i64, i64, usize)> = Vec::new();
    for o in offsets {
        let e = o[2].unsigned_abs() as usize;
        match cols.iter_mut().find(|c| (c.0, c.1) == (o[0], o[1])) {
            Some(c) => c.2 = c.2.max(e),
            None => cols.push((o[0], o[1], e)),
        }
    }
    cols.sort_unstable();
    cols
}

/// The largest half wall (voxels) the settling takes on: its shapes grow
/// as its cube, and a wall that many voxels thick is a mesh a few limits
/// across (the probe's voxel is at most 1/48 of the longest side), whose
/// grid is small enough to measure whole.
const MAX_HALF_WALL: f64 = 4.0;

/// The settling measures what it leaves open only when that is at most
/// one voxel in this many of the cells the surface touches (on a thick
/// solid it is far less); past it, everything is measured.
const OPEN_SHARE: usize = 8;

/// The second look measures the voxels that could prove an open one core
/// only when they are at most one in this many of the surface's cells.
const COULD_SHARE: usize = 4;

/// The margin for the rounding of measured distances (voxels).
const ROUNDING: f64 = 1e-9;

/// The offsets of the cells that could hold a surface point whose distance
/// the probe would measure under `depth` (in `f32`, as it compares): those
/// whose nearest point, less [`ROUNDING`], rounds to a distance under it.
fn nearer_than(depth: f32) -> Vec<[i64; 3]> {
    let span = f64::from(depth).ceil() as i64 + 1;
    let mut out = Vec::new();
    for dx in -span..=span {
        for dy in -span..=span {
            for dz in -span..=span {
                let gap = |d: i64| (d.unsigned_abs() as f64 - 0.5).max(0.0);
                let d = (gap(dx).powi(2) + gap(dy).powi(2) + gap(dz).powi(2)).sqrt();
                if (((d - ROUNDING).max(0.0)) as f32) < depth {
                    out.push([dx, dy, dz]);
                }
            }
        }
    }
    out
}

/// The offsets `o` at which a voxel at least `t` deep (`t` at least `r`)
/// proves a voxel not thin, by the probe's own test (`|o| - min(depth, deep)
/// <= r`, `|o|` at most `r + deep`, in `f32`) with its depth taken as `t`.
fn proving(t: f32, r: f32, deep: f32) -> Vec<[i64; 3]> {
    let reach = r + deep;
    let span = reach.ceil() as i64;
    let mut out = Vec::new();
    for dx in -span..=span {
        for dy in -span..=span {
            for dz in -span..=span {
                let l = ((dx * dx + dy * dy + dz * dz) as f32).sqrt();
                if l <= reach && l - t.min(deep) <= r {
                    out.push([dx, dy, dz]);
                }
            }
        }
    }
    out
}

/// Where each triangle lies on the grid, found in one pass over its
/// corners: the cells its bounding box touches and the voxel behind it.
struct Footprints {
    /// Per triangle, the cells its box touches, per axis inclusive: the
    /// least cell's x, y, z, then the greatest's (clamped to the grid).
    boxes: Vec<[u16; 6]>,
    /// Per triangle, where it asks for solid behind it.
    behind: Vec<Behind>,
}

impl Footprints {
    /// `None` when a corner is not a finite number (no bound holds for such
    /// a triangle) or the grid is too long for 16-bit cells.
    fn of(
        g: &Grid,
        local: &[DVec3],
        tris: &[[u32; 3]],
        behind: &(impl Fn([DVec3; 3]) -> Behind + Sync),
    ) -> Option<Self> {
        if g.n.iter().any(|&n| n == 0 || n > 1 << 16) {
            return None;
        }
        // Each corner's cell, once: rounding and clamping are monotonic, so
        // a box's cells are the least and greatest of its corners' cells.
        let cell = |v: f64, k: usize| (v.round().max(0.0) as usize).min(g.n[k] - 1) as u16;
        let corners: Vec<[u16; 3]> = local
            .par_iter()
            .map(|p| [cell(p.x, 0), cell(p.y, 1), cell(p.z, 2)])
            .collect();
        let finite = AtomicBool::new(true);
        let (boxes, behind) = tris
            .par_iter()
            .map(|t| {
                let v = t.map(|i| local[i as usize]);
                if !v.iter().all(|p| p.is_finite()) {
                    finite.store(false, Ordering::Relaxed);
                    return ([0; 6], Behind::Nothing);
                }
                let [a, b, c] = t.map(|i| corners[i as usize]);
                let boxed = [
                    a[0].min(b[0]).min(c[0]),
                    a[1].min(b[1]).min(c[1]),
                    a[2].min(b[2]).min(c[2]),
                    a[0].max(b[0]).max(c[0]),
                    a[1].max(b[1]).max(c[1]),
                    a[2].max(b[2]).max(c[2]),
                ];
                (boxed, behind(v))
            })
            .unzip();
        finite.into_inner().then_some(Self { boxes, behind })
    }

    /// The cells the triangles' boxes touch.
    fn touched(&self, g: &Grid) -> Bits {
        let mut cells = Bits::new(g.n);
        let w = cells.words;
        let atoms: Vec<AtomicU64> = std::mem::take(&mut cells.bits)
            .into_iter()
            .map(AtomicU64::new)
            .collect();
        self.boxes.par_iter().for_each(|b| {
            for_columns(g, b, |c, words| {
                for (k, m) in words {
                    atoms[c * w + k].fetch_or(m, Ordering::Relaxed);
                }
            });
        });
        cells.bits = atoms.into_iter().map(AtomicU64::into_inner).collect();
        cells
    }

    /// Per triangle, whether its box of cells, one cell wider each way
    /// (within the grid), holds a voxel of `set`.
    fn near(&self, g: &Grid, set: &Bits) -> Vec<bool> {
        let w = set.words;
        self.boxes
            .par_iter()
            .map(|b| {
                let wider: [u16; 6] = std::array::from_fn(|k| {
                    let c = usize::from(b[k]);
                    (if k < 3 {
                        c.saturating_sub(1)
                    } else {
                        (c + 1).min(g.n[k - 3] - 1)
                    }) as u16
                });
                let mut hit = false;
                for_columns(g, &wider, |c, words| {
                    for (k, m) in words {
                        hit |= set.bits[c * w + k] & m != 0;
                    }
                });
                hit
            })
            .collect()
    }
}

/// Calls `f` with each column of box `b` (cells, per axis inclusive) and
/// the column's words and bits the box's z range covers.
fn for_columns(g: &Grid, b: &[u16; 6], mut f: impl FnMut(usize, ZWords)) {
    let [x0, y0, z0, x1, y1, z1] = b.map(usize::from);
    for x in x0..=x1 {
        for y in y0..=y1 {
            f(x * g.n[1] + y, ZWords { z: z0, last: z1 });
        }
    }
}

/// The words of a column covering `z..=last`, each with its bits in range.
#[derive(Clone, Copy)]
struct ZWords {
    z: usize,
    last: usize,
}

impl Iterator for ZWords {
    type Item = (usize, u64);
    fn next(&mut self) -> Option<(usize, u64)> {
        if self.z > self.last {
            return None;
        }
        let (k, a) = (self.z / 64, self.z % 64);
        let b = if self.last / 64 == k {
            self.last % 64
        } else {
            63
        };
        self.z = k * 64 + b + 1;
        Some((k, (!0u64 >> (63 - (b - a))) << a))
    }
}

/// The field's inside voxels.
fn inside_of(field: &Field) -> Bits {
    let mut inside = Bits::new(field.grid.n);
    let (nz, w) = (field.grid.n[2], inside.words);
    inside
        .bits
        .par_chunks_mut(w)
        .zip(field.dist.par_chunks(nz))
        .for_each(|(words, column)| {
            for (k, part) in column.chunks(64).enumerate() {
                let mut word = 0u64;
                for (b, d) in part.iter().enumerate() {
                    word |= u64::from(*d < 0.0) << b;
                }
                words[k] = word;
            }
        });
    inside
}

/// What the settling left to measure.
pub(crate) enum Plan {
    /// Nothing settled (no voxel is surely core): measure every voxel.
    All,
    /// Measure what `measure` says (nothing when it is `None`); the thin
    /// voxels are among `open`; `behind` answers, per triangle, what the
    /// settling could of [`super::walls::Probed::ray_from`].
    Some {
        measure: Option<Measure>,
        open: Bits,
        behind: Vec<Option<bool>>,
    },
}

/// What is left to measure.
pub(crate) struct Measure {
    /// The voxels, as a mask over the grid's indices.
    pub voxels: Vec<bool>,
    /// Per triangle, whether its box, a voxel wider each way, holds one of
    /// them: the others are farther than a voxel from every one, so their
    /// band writes none of them.
    pub triangles: Vec<bool>,
}

/// Where a triangle asks for solid behind it.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Behind {
    /// A degenerate triangle asks nothing.
    Nothing,
    /// Off the grid.
    Off,
    /// The voxel of this grid index.
    At(u32),
}

/// Settles what it can of the probe of `field` (its inside voxels known,
/// nothing measured yet) at half-wall `r`, core depth `deep` and `layers`
/// of propagation (see [`super::walls`]); `behind` gives, for a
/// triangle's corners (grid units), the voxel at which its
/// [`super::walls::Probed::ray_from`] asks for solid half a voxel deep.
pub(crate) fn settle(
    field: &Field,
    local: &[DVec3],
    tris: &[[u32; 3]],
    (r, deep, layers): (f32, f32, usize),
    behind: impl Fn([DVec3; 3]) -> Behind + Sync,
) -> Plan {
    if f64::from(r) > MAX_HALF_WALL {
        return Plan::All;
    }
    let g = &field.grid;
    let inside = inside_of(field);
    if thin_everywhere(local, tris, &inside) {
        return Plan::All;
    }
    // The triangles' boxes and voxels behind, in one pass over their
    // corners.
    let Some(feet) = Footprints::of(g, local, tris, &behind) else {
        return Plan::All;
    };
    let cells = feet.touched(g);
    let depths = Depths::new(r, deep);
    let Some((open, could)) = first_look(&inside, &cells, &depths) else {
        return Plan::All;
    };
    let behind = &feet.behind[..];
    let mut answers = bounded_answers(g, behind, &inside, &cells);
    // A second look, measured: the voxels that could prove an open one
    // core, each measured to the triangles whose cells could be nearer
    // than the deepest level, and the voxels behind the triangles left,
    // measured to those touching their own cell (the only ones nearer than
    // half a voxel).
    let pending = pending_of(g, behind, &answers);
    // Nearest cells first: a voxel that proves nothing is mostly told by
    // its first triangles.
    let mut near_top = nearer_than(depths.top());
    near_top.sort_by_key(|o| o.map(|d| d * d).iter().sum::<i64>());
    let index = CellIndex::of(
        g,
        &feet.boxes,
        &could.dilated(&columns_of(&near_top)).or(&pending),
    );
    let surface = Surface { g, local, tris };
    let could = could.voxels(g);
    let open = proved_by_measure(&surface, &index, &near_top, &depths, &could, open);
    let shallow = settle_behind(&surface, &index, &pending, behind, &mut answers);
    // What the answers left open read: an open voxel, the depths within the
    // opening's reach, their middles' neighbours and the layers before
    // them; a voxel behind a triangle, its own distance (the layers').
    let mut wanted = shallow.boxed(layers);
    if open.any() {
        wanted = wanted.or(&open.boxed((r + deep).ceil() as usize + 1 + layers));
    }
    let measured = wanted.any().then(|| Measure {
        voxels: wanted.mask(),
        triangles: feet.near(g, &wanted),
    });
    Plan::Some {
        measure: measured,
        open,
        behind: answers,
    }
}

/// Whether the solid has more than a voxel of surface to every two inside
/// it: then it is thin or thinnish everywhere (a field of exploded blocks),
/// little would settle, and it is measured whole, before the settling's
/// work. A surface whose area is not a number is too.
fn thin_everywhere(local: &[DVec3], tris: &[[u32; 3]], inside: &Bits) -> bool {
    let area: f64 = tris
        .par_iter()
        .map(|t| {
            let v = t.map(|i| local[i as usize]);
            0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length()
        })
        .sum();
    area.is_nan() || 2.0 * area > inside.count() as f64
}

/// The depths that prove: `r` (the core) and, when deeper, `deep` (the
/// most a core voxel's ball is taken to be), which proves from farther;
/// with, per level, the shape of the voxels a voxel that deep proves not
/// thin.
struct Depths {
    r: f32,
    levels: Vec<f32>,
    proofs: Vec<Vec<(i64, i64, usize)>>,
}

impl Depths {
    fn new(r: f32, deep: f32) -> Self {
        let levels: Vec<f32> = if deep > r { vec![r, deep] } else { vec![r] };
        let proofs = levels
            .iter()
            .map(|&t| columns_of(&proving(t, r, deep)))
            .collect();
        Self { r, levels, proofs }
    }

    /// The deepest level.
    fn top(&self) -> f32 {
        *self.levels.last().expect("a level")
    }
}

/// The first look, from the bound alone: the open voxels (inside and not
/// surely not thin) and the voxels that could prove an open one core (their
/// own cell free: the others are mostly shallow), for the second look.
/// `None` where measuring everything is the cheaper: no voxel is surely
/// core, or much is left open (thin or thinnish parts everywhere).
fn first_look(inside: &Bits, cells: &Bits, depths: &Depths) -> Option<(Bits, Bits)> {
    let levels = &depths.levels;
    // The bound's cores, deepest first; a level whose cells are the next
    // one's has the same core, which the deeper proves from farther.
    let mut cores: Vec<Bits> = Vec::new();
    let mut open = inside.clone();
    for k in (0..levels.len()).rev() {
        let shape = nearer_than(levels[k]);
        if k + 1 < levels.len() && shape == nearer_than(levels[k + 1]) {
            continue;
        }
        let core = inside.clone().and_not(&cells.dilated(&columns_of(&shape)));
        open = open.and_not(&core.dilated(&depths.proofs[k]));
        cores.push(core);
    }
    // The shallowest level's core holds every other.
    if !cores.last().expect("a core").any() {
        return None;
    }
    // Where much is left open, the measuring would cost more than
    // measuring everything.
    if open.count() * OPEN_SHARE > cells.count() {
        return None;
    }
    let could = inside
        .clone()
        .and_not(&cores[0])
        .and_not(cells)
        .and(&open.dilated(&depths.proofs[depths.proofs.len() - 1]));
    // Past a share of the surface's cells, the second look would cost more
    // than measuring.
    (could.count() * COULD_SHARE <= cells.count()).then_some((open, could))
}

/// Column and z of grid voxel `i`.
#[inline]
fn column(g: &Grid, i: u32) -> (usize, usize) {
    let [x, y, z] = g.coords(i as usize);
    (x * g.n[1] + y, z)
}

/// Whether measured distance `d`, less [`ROUNDING`], still reaches `depth`
/// in `f32`, as the probe compares.
#[inline]
fn at_least(d: f32, depth: f32) -> bool {
    (((f64::from(d) - ROUNDING).max(0.0)) as f32) >= depth
}

/// Per triangle, what the bound answers behind it: outside, or inside with
/// no cell nearer than half a voxel (only its own cell could be), or else
/// `None`, measured in the second look.
fn bounded_answers(g: &Grid, behind: &[Behind], inside: &Bits, cells: &Bits) -> Vec<Option<bool>> {
    behind
        .par_iter()
        .map(|b| match *b {
            Behind::Nothing => Some(false),
            Behind::Off => Some(true),
            Behind::At(i) => {
                let (c, z) = column(g, i);
                if !inside.has(c, z) {
                    Some(true)
                } else if !cells.has(c, z) {
                    Some(false)
                } else {
                    None
                }
            }
        })
        .collect()
}

/// The voxels behind the triangles the bound left unanswered.
fn pending_of(g: &Grid, behind: &[Behind], answers: &[Option<bool>]) -> Bits {
    let mut pending = Bits::new(g.n);
    for (b, a) in behind.iter().zip(answers) {
        if let (Behind::At(i), None) = (b, a) {
            let (c, z) = column(g, *i);
            pending.set(c, z);
        }
    }
    pending
}

/// The mesh in grid units, to measure exact distances from voxel centres.
struct Surface<'a> {
    g: &'a Grid,
    local: &'a [DVec3],
    tris: &'a [[u32; 3]],
}

impl Surface<'_> {
    /// The distance from voxel `i`'s centre to triangle `t`.
    #[inline]
    fn distance(&self, i: u32, t: u32) -> f32 {
        let [x, y, z] = self.g.coords(i as usize);
        let q = DVec3::new(x as f64, y as f64, z as f64);
        point_triangle_sq(q, self.tris[t as usize].map(|v| self.local[v as usize])).sqrt() as f32
    }
}

/// The second look's cores: each voxel of `could` measured to the
/// triangles whose cells could be nearer than the deepest level (`near`,
/// nearest first), and `open` less what the deepest level each reaches
/// proves not thin.
fn proved_by_measure(
    s: &Surface,
    index: &CellIndex,
    near: &[[i64; 3]],
    depths: &Depths,
    could: &[u32],
    mut open: Bits,
) -> Bits {
    let (g, r, levels) = (s.g, depths.r, &depths.levels);
    // Each one's distance to the triangles whose cells could be nearer than
    // the deepest level, or a distance under `r` (the first found: such a
    // voxel proves nothing).
    let least: Vec<f32> = could
        .par_iter()
        .map(|&i| {
            let c = g.coords(i as usize).map(|k| k as i64);
            let mut least = f32::INFINITY;
            for o in near {
                let p = [c[0] + o[0], c[1] + o[1], c[2] + o[2]];
                if !(0..3).all(|k| (0..g.n[k] as i64).contains(&p[k])) {
                    continue;
                }
                let cell = g.index(p[0] as usize, p[1] as usize, p[2] as usize);
                for &t in index.triangles(cell) {
                    least = least.min(s.distance(i, t));
                    if !at_least(least, r) {
                        return least;
                    }
                }
            }
            least
        })
        .collect();
    for (k, (&t, proof)) in levels.iter().zip(&depths.proofs).enumerate() {
        let mut core_too = Bits::new(g.n);
        for (&i, &d) in could.iter().zip(&least) {
            // The deepest level this voxel reaches.
            if at_least(d, t) && levels.get(k + 1).is_none_or(|&next| !at_least(d, next)) {
                let (c, z) = column(g, i);
                core_too.set(c, z);
            }
        }
        if core_too.any() {
            open = open.and_not(&core_too.dilated(proof));
        }
    }
    open
}

/// The second look behind the triangles left: a voxel behind a triangle is
/// half a voxel from every triangle, or nearer: then its depth is the
/// distance measured (the band's, to its nearest triangle), unless that is
/// too near half a voxel to tell. Fills in the `answers` it settles and
/// returns the voxels too near to tell (the shallow ones, measured after).
fn settle_behind(
    s: &Surface,
    index: &CellIndex,
    pending: &Bits,
    behind: &[Behind],
    answers: &mut [Option<bool>],
) -> Bits {
    let g = s.g;
    let pending = pending.voxels(g);
    let least: Vec<f32> = pending
        .par_iter()
        .map(|&i| {
            index
                .triangles(i as usize)
                .iter()
                .map(|&t| s.distance(i, t))
                .fold(f32::INFINITY, f32::min)
        })
        .collect();
    let mut shallow = Bits::new(g.n);
    let mut clearly = Bits::new(g.n);
    for (&i, &d) in pending.iter().zip(&least) {
        let (c, z) = column(g, i);
        if at_least(d, 0.5) {
            continue;
        }
        if ((f64::from(d) + ROUNDING) as f32) < 0.5 {
            clearly.set(c, z);
        } else {
            shallow.set(c, z);
        }
    }
    answers.par_iter_mut().zip(behind).for_each(|(a, b)| {
        if let (None, Behind::At(i)) = (*a, *b) {
            let (c, z) = column(g, i);
            if clearly.has(c, z) {
                *a = Some(true);
            } else if !shallow.has(c, z) {
                *a = Some(false);
            }
        }
    });
    shallow
}

/// The triangles whose bounding boxes touch each cell of a region.
struct CellIndex {
    /// The region's cells touched (grid indices), in order.
    cells: Vec<u32>,
    /// Where each cell's triangles start in `triangles` (one more at the end).
    starts: Vec<u32>,
    triangles: Vec<u32>,
}

impl CellIndex {
    fn of(g: &Grid, boxes: &[[u16; 6]], region: &Bits) -> Self {
        // (cell, triangle) pairs, sorted: the same order however the work
        // was split.
        let w = region.words;
        let mut pairs: Vec<u64> = boxes
            .par_chunks(4096)
            .enumerate()
            .flat_map_iter(|(k, chunk)| {
                let mut out = Vec::new();
                for (j, b) in chunk.iter().enumerate() {
                    let ti = (k * 4096 + j) as u64;
                    for_columns(g, b, |c, words| {
                        for (wi, m) in words {
                            let mut hit = region.bits[c * w + wi] & m;
                            while hit != 0 {
                                let z = wi * 64 + hit.trailing_zeros() as usize;
                                hit &= hit - 1;
                                out.push(((c * g.n[2] + z) as u64) << 32 | ti);
                            }
                        }
                    });
                }
                out
            })
            .collect();
        pairs.par_sort_unstable();
        let (mut cells, mut starts) = (Vec::new(), Vec::new());
        for (k, p) in pairs.iter().enumerate() {
            let c = (p >> 32) as u32;
            if cells.last() != Some(&c) {
                cells.push(c);
                starts.push(k as u32);
            }
        }
        starts.push(pairs.len() as u32);
        let triangles = pairs.into_iter().map(|p| p as u32).collect();
        Self {
            cells,
            starts,
            triangles,
        }
    }

    /// The triangles touching cell `i` (a grid index).
    fn triangles(&self, i: usize) -> &[u32] {
        match self.cells.binary_search(&(i as u32)) {
            Ok(k) => &self.triangles[self.starts[k] as usize..self.starts[k + 1] as usize],
            Err(_) => &[],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_bits(n: [usize; 3], seed: u64, per_mille: u64) -> Bits {
        let mut rng = crate::technique::exploded::Rng::new(seed);
        let mut b = Bits::new(n);
        for x in 0..n[0] {
            for y in 0..n[1] {
                for z in 0..n[2] {
                    if rng.next_u64() % 1000 < per_mille {
                        let c = x * n[1] + y;
                        b.bits[c * b.words + z / 64] |= 1 << (z % 64);
                    }
                }
            }
        }
        b
    }

    #[test]
    fn a_dilation_is_the_union_of_the_shifted_sets() {
        for (round, n) in [[5, 4, 70], [3, 6, 64], [7, 3, 130], [2, 2, 1], [4, 5, 9]]
            .into_iter()
            .enumerate()
        {
            let b = random_bits(n, round as u64 + 3, 20);
            for offsets in [
                nearer_than(1.5),
                nearer_than(0.5),
                proving(1.5, 1.5, 1.5),
                proving(0.9, 0.9, 1.5),
                vec![[0, 0, -2], [0, 0, 2], [1, -1, 0], [0, 0, 0]],
            ] {
                let cols = columns_of(&offsets);
                // The columns' shape holds the offsets (and is what it says).
                for o in &offsets {
                    assert!(
                        cols.iter()
                            .any(|c| (c.0, c.1) == (o[0], o[1])
                                && o[2].unsigned_abs() as usize <= c.2)
                    );
                }
                let d = b.dilated(&cols);
                // Both ways of dilating give the same set.
                assert_eq!(d.bits, b.spread(&cols).bits, "{n:?}");
                assert_eq!(d.bits, b.swept(&cols).bits, "{n:?}");
                for x in 0..n[0] as i64 {
                    for y in 0..n[1] as i64 {
                        for z in 0..n[2] as i64 {
                            let want = cols.iter().any(|&(dx, dy, e)| {
                                let (sx, sy) = (x - dx, y - dy);
                                (0..n[0] as i64).contains(&sx)
                                    && (0..n[1] as i64).contains(&sy)
                                    && (-(e as i64)..=e as i64).any(|dz| {
                                        let sz = z - dz;
                                        (0..n[2] as i64).contains(&sz)
                                            && b.has((sx * n[1] as i64 + sy) as usize, sz as usize)
                                    })
                            });
                            let c = (x * n[1] as i64 + y) as usize;
                            assert_eq!(d.has(c, z as usize), want, "{n:?} {x} {y} {z}");
                        }
                    }
                }
                // No bit past the column's end.
                let tail = n[2] % 64;
                if tail != 0 {
                    for c in 0..n[0] * n[1] {
                        assert_eq!(d.column(c)[d.words - 1] >> tail, 0);
                    }
                }
            }
        }
    }

    #[test]
    fn the_shapes_follow_the_probe_s_comparisons() {
        // At r = 1.5 a cell two voxels off along an axis is 1.5 away:
        // it cannot hold a nearer point; every cell of the 3 x 3 x 3 can.
        let near = nearer_than(1.5);
        assert_eq!(near.len(), 27);
        assert!(!near.contains(&[2, 0, 0]));
        assert_eq!(nearer_than(0.5), vec![[0, 0, 0]]);
        // The proof reaches 2 r = 3 voxels at r = deep = 1.5.
        let p = proving(1.5, 1.5, 1.5);
        assert!(p.contains(&[3, 0, 0]) && p.contains(&[2, 2, 1]));
        assert!(!p.contains(&[3, 1, 0]) && !p.contains(&[2, 2, 2]));
        assert_eq!(p.len(), 123);
    }
}
