//! A sparse sign/value field over a level set, for the mesher in
//! [`super::solid`].
//!
//! A dense grid of 8³ blocks (OpenVDB's leaf size, aligned the same way)
//! covers the bounding box of the level set's leaves plus one block of margin
//! on every side. Each block is either a leaf (512 values copied from
//! OpenVDB) or a constant tile, inside or outside. The margin is always
//! outside, and so is everything beyond the grid.
//!
//! Inside means `value < 0`, strictly: a value of exactly 0 (also -0.0, and a
//! NaN, which the export replaces by +background) is outside, everywhere in
//! the mesher. Infinities become ±background.
//!
//! Every change the mesher makes (repair flips, cleaning) is recorded, so that it can be
//! written back into the level set ([`Field::changes`]): a tile turned whole
//! as one change, a voxel of a leaf as one.

use crate::error::{Error, Result};
use rayon::prelude::*;

use crate::vdb::{Leaves, LevelSet};

/// Block code: an outside tile.
pub(crate) const OUT: u32 = u32::MAX;
/// Block code: an inside tile.
pub(crate) const IN: u32 = u32::MAX - 1;

/// Voxels per block edge.
pub const BLOCK: i32 = 8;
/// The local index of voxel (x, y, z) of a block (OpenVDB's leaf order).
#[inline]
pub(crate) fn local(x: usize, y: usize, z: usize) -> usize {
    (x << 6) | (y << 3) | z
}

/// Largest index coordinate the mesher accepts. Vertices of neighbouring
/// cells are at least 0.04 voxel apart (each clamped 0.02 inside its cell);
/// rounding `(ijk + f) × voxel` to f32 moves each by at most half an ulp,
/// 2^-24 of its magnitude, so they stay distinct while |ijk| < 0.04 × 2^23
/// (about 335 000): 2^17 leaves a margin of more than two.
pub const MAX_COORD: i32 = 1 << 17;

/// The sparse field. See the module documentation.
#[derive(Debug, Clone)]
pub struct Field {
    /// Index coordinates of voxel (0, 0, 0) of block (0, 0, 0).
    pub(crate) origin: [i32; 3],
    /// Blocks per axis.
    pub(crate) dims: [usize; 3],
    /// Per block: [`OUT`], [`IN`] or the index of its leaf in `values`.
    pub(crate) blocks: Vec<u32>,
    /// 512 values per leaf.
    pub(crate) values: Vec<f32>,
    /// Voxel edge length, world units.
    pub(crate) voxel: f64,
    /// The level set's background (outside value), world units.
    pub(crate) background: f32,
    /// Changes made since construction, in order.
    pub(crate) changes: Changes,
}

/// The changes made to a field, to be written back into its level set
/// ([`LevelSet::set_values`]). A block is a tile until a voxel of it is
/// written (then a leaf for good), so every tile change of a block comes
/// before its voxel changes, and writing the tiles first, then the voxels,
/// gives the field's values.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Changes {
    /// Tiles turned to the other sign, whole: (block origin, the value of
    /// its 512 voxels, inactive), in order.
    pub tiles: Vec<([i32; 3], f32)>,
    /// Voxels written: (voxel, value, active), in order.
    pub voxels: Vec<([i32; 3], f32, bool)>,
}

impl Changes {
    /// Whether nothing changed.
    pub fn is_empty(&self) -> bool {
        self.tiles.is_empty() && self.voxels.is_empty()
    }

    /// The voxels the changes write (a tile's 512 each).
    pub fn voxel_count(&self) -> usize {
        self.voxels.len() + 512 * self.tiles.len()
    }

    /// Writes them into `ls`, then prunes it (see [`LevelSet::set_values`]).
    ///
    /// # Errors
    /// A non-finite value, or an OpenVDB exception.
    pub fn write_into(&self, ls: &mut LevelSet) -> Result<()> {
        ls.set_values(&self.tiles, &self.voxels)
    }
}

impl Field {
    /// Copies the leaves and tile signs of `ls`.
    ///
    /// # Errors
    /// An OpenVDB exception, or a level set reaching beyond ±[`MAX_COORD`]
    /// voxels or needing more than 2^28 blocks.
    pub fn from_level_set(ls: &LevelSet) -> Result<Self> {
        let voxel = ls.voxel_size();
        let background = (f64::from(ls.half_width()) * voxel) as f32;
        let mut field = Self::from_leaves(&ls.leaves()?, voxel, background)?;
        // The sign of every non-leaf block inside the margin, from the tree.
        let mut query = Vec::new();
        let mut which = Vec::new();
        for (b, &code) in field.blocks.iter().enumerate() {
            let [bx, by, bz] = field.block_coords(b);
            let interior = (1..field.dims[0] - 1).contains(&bx)
                && (1..field.dims[1] - 1).contains(&by)
                && (1..field.dims[2] - 1).contains(&bz);
            if code == OUT && interior {
                query.push(field.block_origin([bx, by, bz]));
                which.push(b);
            }
        }
        for (b, inside) in which.into_iter().zip(ls.inside_at(&query)?) {
            if inside {
                field.blocks[b] = IN;
            }
        }
        Ok(field)
    }

    /// A field of the given leaves (every other block outside). A NaN
    /// becomes +`background`, an infinity ±`background`: the signs stay, and
    /// every interpolation is between finite values.
    ///
    /// # Errors
    /// Malformed leaves (see [`Leaves`]), coordinates beyond ±[`MAX_COORD`],
    /// more than 2^28 blocks, or a non-positive voxel size or background.
    pub fn from_leaves(leaves: &Leaves, voxel: f64, background: f32) -> Result<Self> {
        if !(voxel.is_finite() && voxel > 0.0 && background.is_finite() && background > 0.0) {
            return Err(Error::Invalid(format!(
                "field needs a positive voxel size and background, got {voxel} and {background}"
            )));
        }
        if !leaves.well_formed() {
            return Err(Error::Invalid(
                "leaves need 512 values and 8 mask words each, at multiples of 8".into(),
            ));
        }
        let mut lo = [i32::MAX; 3];
        let mut hi = [i32::MIN; 3];
        for o in &leaves.origins {
            if o.iter().any(|&c| !(-MAX_COORD..MAX_COORD).contains(&c)) {
                return Err(Error::Invalid(format!(
                    "leaf at {o:?} is beyond ±{MAX_COORD} voxels: too far for f32 vertices"
                )));
            }
            for k in 0..3 {
                lo[k] = lo[k].min(o[k]);
                hi[k] = hi[k].max(o[k]);
            }
        }
        if leaves.is_empty() {
            lo = [0; 3];
            hi = [0; 3];
        }
        let origin = lo.map(|c| c - BLOCK);
        let dims = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / BLOCK) as usize + 3);
        let count = dims[0] * dims[1] * dims[2];
        if count > 1 << 28 {
            return Err(Error::Invalid(format!(
                "the leaves span {dims:?} blocks: too sparse for a dense block grid"
            )));
        }
        let mut field = Self {
            origin,
            dims,
            blocks: vec![OUT; count],
            values: Vec::new(),
            voxel,
            background,
            changes: Changes::default(),
        };
        // Leaves in block order, the first of any two at one origin kept.
        let mut order: Vec<(usize, usize)> = (leaves.origins.iter())
            .map(|&o| field.block_index_of(o))
            .enumerate()
            .map(|(k, b)| (b, k))
            .collect();
        order.sort_unstable();
        order.dedup_by_key(|o| o.0);
        for (slot, &(b, _)) in order.iter().enumerate() {
            field.blocks[b] = slot as u32;
        }
        field.values = vec![0.0; order.len() * 512];
        field
            .values
            .par_chunks_mut(512)
            .zip(&order)
            .for_each(|(to, &(_, k))| {
                for (t, &v) in to.iter_mut().zip(leaves.values_of(k)) {
                    *t = sanitise(v, background);
                }
            });
        Ok(field)
    }

    /// A field holding `values` (x-major, `dims` voxels) with voxel
    /// (0, 0, 0) at index `origin`; everything else is outside. For tests
    /// and small experiments.
    ///
    /// # Errors
    /// As [`Field::from_leaves`], or `values` not `dims` long.
    pub fn from_dense(
        origin: [i32; 3],
        dims: [usize; 3],
        values: &[f32],
        voxel: f64,
        background: f32,
    ) -> Result<Self> {
        if values.len() != dims[0] * dims[1] * dims[2] {
            return Err(Error::Invalid(format!(
                "{} values for {dims:?} voxels",
                values.len()
            )));
        }
        let mut leaves: std::collections::BTreeMap<[i32; 3], Vec<f32>> = Default::default();
        let mut n = 0;
        for x in 0..dims[0] {
            for y in 0..dims[1] {
                for z in 0..dims[2] {
                    let ijk = [
                        origin[0] + x as i32,
                        origin[1] + y as i32,
                        origin[2] + z as i32,
                    ];
                    let o = ijk.map(|c| c.div_euclid(BLOCK) * BLOCK);
                    let leaf = leaves.entry(o).or_insert_with(|| vec![background; 512]);
                    let l = ijk.map(|c| c.rem_euclid(BLOCK) as usize);
                    leaf[local(l[0], l[1], l[2])] = values[n];
                    n += 1;
                }
            }
        }
        let mut flat = Leaves::default();
        for (o, v) in leaves {
            let k = flat.push(o, background);
            flat.values[k * 512..(k + 1) * 512].copy_from_slice(&v);
        }
        Self::from_leaves(&flat, voxel, background)
    }

    /// Voxel edge length, world units.
    pub fn voxel_size(&self) -> f64 {
        self.voxel
    }

    /// The outside value written by the cleaning (inside: its negative).
    pub fn background(&self) -> f32 {
        self.background
    }

    /// The changes made so far.
    pub fn changes(&self) -> &Changes {
        &self.changes
    }

    /// Blocks that are leaves, inside tiles and outside tiles.
    pub fn block_counts(&self) -> (usize, usize, usize) {
        let inside = self.blocks.iter().filter(|&&b| b == IN).count();
        let outside = self.blocks.iter().filter(|&&b| b == OUT).count();
        (self.blocks.len() - inside - outside, inside, outside)
    }

    /// Number of blocks in the grid.
    pub(crate) fn block_count(&self) -> usize {
        self.blocks.len()
    }

    /// Block grid coordinates of block `b`.
    #[inline]
    pub(crate) fn block_coords(&self, b: usize) -> [usize; 3] {
        let z = b % self.dims[2];
        let y = (b / self.dims[2]) % self.dims[1];
        let x = b / (self.dims[2] * self.dims[1]);
        [x, y, z]
    }

    /// Index of the block at grid coordinates `c`.
    #[inline]
    pub(crate) fn block_at(&self, c: [usize; 3]) -> usize {
        (c[0] * self.dims[1] + c[1]) * self.dims[2] + c[2]
    }

    /// Index coordinates of voxel (0, 0, 0) of block `c`.
    #[inline]
    pub(crate) fn block_origin(&self, c: [usize; 3]) -> [i32; 3] {
        [0, 1, 2].map(|k| self.origin[k] + BLOCK * c[k] as i32)
    }

    fn block_index_of(&self, ijk: [i32; 3]) -> usize {
        let c = [0, 1, 2].map(|k| ((ijk[k] - self.origin[k]) / BLOCK) as usize);
        self.block_at(c)
    }

    /// The block holding voxel `ijk` and the voxel's local index in it, or
    /// `None` beyond the grid.
    #[inline]
    pub(crate) fn locate(&self, ijk: [i32; 3]) -> Option<(usize, usize)> {
        let mut c = [0usize; 3];
        let mut l = [0usize; 3];
        for k in 0..3 {
            let d = ijk[k] - self.origin[k];
            if d < 0 {
                return None;
            }
            c[k] = (d / BLOCK) as usize;
            if c[k] >= self.dims[k] {
                return None;
            }
            l[k] = (d % BLOCK) as usize;
        }
        Some((self.block_at(c), local(l[0], l[1], l[2])))
    }

    /// The value at voxel `ijk` (±background in tiles, +background beyond
    /// the grid).
    #[inline]
    pub fn value(&self, ijk: [i32; 3]) -> f32 {
        match self.locate(ijk) {
            None => self.background,
            Some((b, l)) => self.value_in(b, l),
        }
    }

    #[inline]
    pub(crate) fn value_in(&self, b: usize, l: usize) -> f32 {
        match self.blocks[b] {
            OUT => self.background,
            IN => -self.background,
            leaf => self.values[leaf as usize * 512 + l],
        }
    }

    /// Whether voxel `ijk` is inside (value < 0).
    #[inline]
    pub fn inside(&self, ijk: [i32; 3]) -> bool {
        self.value(ijk) < 0.0
    }

    /// Sets voxel `ijk` to `value` (turning its tile into a leaf if need
    /// be) and records the change, to be written back `active` or not.
    ///
    /// # Panics
    /// On a voxel beyond the grid or in its margin (the mesher never writes
    /// there), or a non-finite value.
    pub(crate) fn set(&mut self, ijk: [i32; 3], value: f32, active: bool) {
        assert!(value.is_finite(), "non-finite value {value} at {ijk:?}");
        let (b, l) = self.locate(ijk).expect("a voxel inside the field");
        let leaf = self.materialise(b);
        self.values[leaf * 512 + l] = value;
        self.changes.voxels.push((ijk, value, active));
    }

    /// Makes block `b` a leaf (a tile becomes 512 equal values); returns its
    /// leaf index.
    pub(crate) fn materialise(&mut self, b: usize) -> usize {
        match self.blocks[b] {
            code @ (OUT | IN) => {
                let v = if code == IN {
                    -self.background
                } else {
                    self.background
                };
                let leaf = self.values.len() / 512;
                self.values.extend(std::iter::repeat_n(v, 512));
                self.blocks[b] = leaf as u32;
                leaf
            }
            leaf => leaf as usize,
        }
    }

    /// Whether cells (2×2×2 voxels) with their lowest voxel in block `c` can
    /// see a sign change: one of the blocks `c + {0,1}³` is a leaf, or they
    /// are tiles of different signs.
    pub(crate) fn block_may_cross(&self, c: [usize; 3]) -> bool {
        let mut seen_in = false;
        let mut seen_out = false;
        for d in 0..8 {
            let n = [c[0] + (d & 1), c[1] + ((d >> 1) & 1), c[2] + ((d >> 2) & 1)];
            if n[0] >= self.dims[0] || n[1] >= self.dims[1] || n[2] >= self.dims[2] {
                seen_out = true;
                continue;
            }
            match self.blocks[self.block_at(n)] {
                OUT => seen_out = true,
                IN => seen_in = true,
                _ => return true,
            }
        }
        seen_in && seen_out
    }

    /// Copies the 9×9×9 values at `block_origin(c) + [0, 9)³` into `out`
    /// (x-major, `x * 81 + y * 9 + z`).
    pub(crate) fn gather(&self, c: [usize; 3], out: &mut [f32; 729]) {
        for d in 0..8 {
            let dd = [d & 1, (d >> 1) & 1, (d >> 2) & 1];
            let n = [c[0] + dd[0], c[1] + dd[1], c[2] + dd[2]];
            let range = |k: usize| if dd[k] == 0 { 0..8usize } else { 0..1usize };
            let code = if (0..3).any(|k| n[k] >= self.dims[k]) {
                OUT
            } else {
                self.blocks[self.block_at(n)]
            };
            let off = dd.map(|v| v * 8);
            match code {
                OUT | IN => {
                    let v = if code == IN {
                        -self.background
                    } else {
                        self.background
                    };
                    for x in range(0) {
                        for y in range(1) {
                            for z in range(2) {
                                out[(x + off[0]) * 81 + (y + off[1]) * 9 + z + off[2]] = v;
                            }
                        }
                    }
                }
                leaf => {
                    let vals = &self.values[leaf as usize * 512..leaf as usize * 512 + 512];
                    for x in range(0) {
                        for y in range(1) {
                            for z in range(2) {
                                out[(x + off[0]) * 81 + (y + off[1]) * 9 + z + off[2]] =
                                    vals[local(x, y, z)];
                            }
                        }
                    }
                }
            }
        }
    }
}

fn sanitise(v: f32, background: f32) -> f32 {
    if v.is_nan() {
        background
    } else if v.is_infinite() {
        background.copysign(v)
    } else {
        v
    }
}

/// Whether the gathered values of [`Field::gather`] hold both signs.
pub(crate) fn mixed(vals: &[f32; 729]) -> bool {
    let first = vals[0] < 0.0;
    vals.iter().any(|&v| (v < 0.0) != first)
}

/// Per (x, y) of the gathered 9×9×9 values, bit z set when (x, y, z) is
/// inside.
pub(crate) fn sign_rows(vals: &[f32; 729]) -> [u16; 81] {
    let mut rows = [0u16; 81];
    for (r, row) in rows.iter_mut().zip(vals.chunks_exact(9)) {
        for (z, &v) in row.iter().enumerate() {
            *r |= u16::from(v < 0.0) << z;
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_values_read_back_and_outside_is_background() {
        let vals: Vec<f32> = (0..27).map(|i| i as f32 - 13.0).collect();
        let f = Field::from_dense([-1, 5, 7], [3, 3, 3], &vals, 0.5, 3.0).unwrap();
        let mut n = 0;
        for x in -1..2 {
            for y in 5..8 {
                for z in 7..10 {
                    assert_eq!(f.value([x, y, z]), vals[n]);
                    n += 1;
                }
            }
        }
        assert_eq!(f.value([100, 0, 0]), 3.0);
        assert_eq!(f.value([2, 5, 7]), 3.0);
        assert!(f.inside([-1, 5, 7]) && !f.inside([0, 6, 8]));
    }

    #[test]
    fn gather_matches_value() {
        let vals: Vec<f32> = (0..20 * 20 * 20).map(|i| (i % 7) as f32 - 3.0).collect();
        let f = Field::from_dense([-5, -5, -5], [20, 20, 20], &vals, 1.0, 4.0).unwrap();
        let mut g = [0.0; 729];
        for b in 0..f.block_count() {
            let c = f.block_coords(b);
            f.gather(c, &mut g);
            let o = f.block_origin(c);
            for x in 0..9 {
                for y in 0..9 {
                    for z in 0..9 {
                        let ijk = [o[0] + x as i32, o[1] + y as i32, o[2] + z as i32];
                        assert_eq!(g[x * 81 + y * 9 + z], f.value(ijk), "{ijk:?}");
                    }
                }
            }
        }
    }
}
