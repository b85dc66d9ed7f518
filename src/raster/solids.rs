//! Closed solids to a narrow-band level set, at a cost that follows the
//! surface that is kept: inside by winding number (so overlapping copies
//! are their union), exact distances within a voxel of the triangles, and
//! then distances carried out from the voxels next to a change of sign only
//! (the union's own surface), `half_width` voxels to each side. Triangles
//! buried inside other copies set no distances, so the band holds no
//! interior faces, and nothing deep inside the union is computed.
//!
//! Work goes in tiles of columns (full height) with a margin as wide as the
//! band, two at a time, each in parallel inside; a tile's dense arrays are
//! under 50 MB whatever the resolution. The band is handed to OpenVDB, which fills the
//! rest by sign.

use glam::DVec3;
use rayon::prelude::*;

use super::{Field, Grid, NONE, Only, Scratch, band_distances, propagate};
use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::vdb::{Leaves, LevelSet};

/// Memory for one tile's arrays (voxels; 8 bytes each, and 3 more for the
/// masks).
const TILE_VOXELS: usize = 4_000_000;

/// How the columns are cut into tiles.
#[derive(Clone, Copy)]
struct Tiling {
    /// Columns along x and y per tile.
    size: i64,
    /// Extra columns on every side, for the band's reach.
    margin: i64,
    /// Index z of the tiles' first layer, and their layers.
    z0: i64,
    nz: usize,
    /// The band's half width (voxels).
    half_width: f32,
    /// The dilation of the solids (voxels).
    dilation: f32,
    /// The voxel (world units): distances are stored in world units.
    scale: f32,
}

/// Voxels per leaf edge: tiles start on leaf boundaries and are whole
/// leaves wide, so each tile hands over whole leaves of its own.
const LEAF: i64 = 8;

/// The level set of the union of closed meshes `points` (world units, xyz
/// triples) / `triangles`, dilated by `dilation` (world units, 0 for none),
/// at `voxel`, with a band of `half_width` voxels.
///
/// A dilation is exact whatever the solids' thickness: the distances are
/// then measured from every voxel near a triangle, not only where the sign
/// changes, so a core thinner than a voxel (no voxel centre inside it)
/// still grows into a solid of `2 dilation`. Every point of the result lies
/// in a ball of radius `dilation` inside it.
///
/// # Errors
/// Cancellation, coordinates beyond the index range, a negative or
/// non-finite dilation, or an OpenVDB failure.
pub fn level_set(
    points: &[f32],
    triangles: &[u32],
    voxel: f64,
    half_width: f32,
    dilation: f64,
    progress: &Progress,
) -> Result<LevelSet> {
    let size = (voxel, half_width, dilation);
    level_set_in_tiles(points, triangles, size, progress, TILE_VOXELS)
}

/// As [`level_set`], in tiles of about `tile_voxels` voxels (at least two
/// leaves wide): the same level set whatever the tiles.
pub(super) fn level_set_in_tiles(
    points: &[f32],
    triangles: &[u32],
    (voxel, half_width, dilation): (f64, f32, f64),
    progress: &Progress,
    tile_voxels: usize,
) -> Result<LevelSet> {
    if !(dilation.is_finite() && dilation >= 0.0) {
        return Err(Error::Invalid(format!(
            "a dilation must be zero or positive, got {dilation}"
        )));
    }
    let dilation = (dilation / voxel) as f32;
    let global: Vec<DVec3> = points
        .chunks_exact(3)
        .map(|p| DVec3::new(p[0].into(), p[1].into(), p[2].into()) / voxel)
        .collect();
    let tris: Vec<[u32; 3]> = triangles
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect();
    let margin = (half_width + dilation).ceil() as i64 + 2;
    let (lo, hi) = global.iter().fold(
        (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
        |(a, b), p| (a.min(*p), b.max(*p)),
    );
    if global.is_empty() || lo.min_element() < -1.0e9 || hi.max_element() > 1.0e9 {
        return Err(Error::Invalid(
            "the solids lie beyond the voxel index range".into(),
        ));
    }
    let lo = (lo.floor().as_i64vec3() - margin).map(|c| c.div_euclid(LEAF) * LEAF);
    let hi = hi.ceil().as_i64vec3() + margin;
    let nz = (hi.z - lo.z + 1) as usize;
    let side = ((tile_voxels / nz) as f64).sqrt() as i64;
    let tile = (side - 2 * margin).max(2 * LEAF) / LEAF * LEAF;
    let tiles: Vec<[i64; 2]> = (lo.x..=hi.x)
        .step_by(tile as usize)
        .flat_map(|x| (lo.y..=hi.y).step_by(tile as usize).map(move |y| [x, y]))
        .collect();
    let lists = tile_lists(&global, &tris, &tiles, tile, margin, [lo.x, lo.y]);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tiling = Tiling {
        size: tile,
        margin,
        z0: lo.z,
        nz,
        half_width,
        dilation,
        scale: voxel as f32,
    };
    // Two tiles at a time (one per core), each in parallel inside: at most
    // two tiles' arrays alive, whatever the scheduling, each side's kept
    // for its next tile.
    let one = |(t, list): (&[i64; 2], &Vec<u32>), scratch: &mut Scratch| -> Result<Leaves> {
        progress.checkpoint()?;
        let band = tile_band(&global, &tris, list, *t, &tiling, scratch);
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress.within(k as f32 / tiles.len() as f32);
        Ok(band)
    };
    let mut bands: Vec<Result<Leaves>> = Vec::with_capacity(tiles.len());
    let pairs: Vec<(&[i64; 2], &Vec<u32>)> = tiles.iter().zip(lists.iter()).collect();
    let (mut left, mut right) = (Scratch::default(), Scratch::default());
    for pair in pairs.chunks(2) {
        if let [a, b] = pair {
            let (x, y) = rayon::join(|| one(*a, &mut left), || one(*b, &mut right));
            bands.extend([x, y]);
        } else {
            bands.extend(pair.iter().map(|a| one(*a, &mut left)));
        }
    }
    drop((left, right));
    let parts: Vec<Leaves> = bands.into_iter().collect::<Result<_>>()?;
    LevelSet::from_leaves(&parts, voxel, half_width)
}

impl Tiling {
    /// The tiling of one tile whose triangles are `list`: its layers cut to
    /// those within the margin of the triangles' z range (from a leaf
    /// boundary). Nothing is lost: the list holds every triangle over the
    /// tile's columns, so below the cut no crossing counts (outside), and
    /// above it a closed surface's crossings have summed to zero (outside);
    /// every voxel cut is farther than the band from every triangle. The
    /// work and the arrays then follow the tile's surface, not the box.
    fn layers_for(&self, global: &[DVec3], tris: &[[u32; 3]], list: &[u32]) -> Self {
        let (lo, hi) =
            list.iter()
                .flat_map(|&t| tris[t as usize])
                .fold((f64::MAX, f64::MIN), |(a, b), v| {
                    let z = global[v as usize].z;
                    (a.min(z), b.max(z))
                });
        let top = self.z0 + self.nz as i64 - 1;
        let first = (lo.floor() as i64 - self.margin).max(self.z0);
        let first = self.z0 + (first - self.z0) / LEAF * LEAF;
        let last = (hi.ceil() as i64 + self.margin).min(top);
        Self {
            z0: first,
            nz: (last - first + 1).max(1) as usize,
            ..*self
        }
    }
}

/// The triangles each tile (with its margin, and a voxel more for the band)
/// needs, by their boxes in x and y.
fn tile_lists(
    global: &[DVec3],
    tris: &[[u32; 3]],
    tiles: &[[i64; 2]],
    tile: i64,
    margin: i64,
    lo: [i64; 2],
) -> Vec<Vec<u32>> {
    let per_row = tiles.iter().filter(|t| t[0] == tiles[0][0]).count();
    let mut lists = vec![Vec::new(); tiles.len()];
    let reach = (margin + 1) as f64;
    for (ti, t) in tris.iter().enumerate() {
        let v = t.map(|i| global[i as usize]);
        let (a, b) = (v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2]));
        let first = |x: f64, l: i64| (((x - reach).floor() as i64 - l).max(0) / tile) as usize;
        let last = |x: f64, l: i64| (((x + reach).ceil() as i64 - l).max(0) / tile) as usize;
        let (x0, x1) = (first(a.x, lo[0]), last(b.x, lo[0]));
        let (y0, y1) = (first(a.y, lo[1]), last(b.y, lo[1]).min(per_row - 1));
        for tx in x0..=x1.min(tiles.len() / per_row - 1) {
            for ty in y0..=y1 {
                lists[tx * per_row + ty].push(ti as u32);
            }
        }
    }
    lists
}

/// One tile's band: the voxels of its own columns within `half_width` of
/// the union's surface, with their signed distances (world units), as the
/// leaves that hold them (in order of their first voxel's index).
fn tile_band(
    global: &[DVec3],
    tris: &[[u32; 3]],
    list: &[u32],
    t: [i64; 2],
    tl: &Tiling,
    scratch: &mut Scratch,
) -> Leaves {
    if list.is_empty() {
        return Leaves::default();
    }
    let tl = &tl.layers_for(global, tris, list);
    let (tile, margin) = (tl.size, tl.margin);
    let offset = DVec3::new((t[0] - margin) as f64, (t[1] - margin) as f64, tl.z0 as f64);
    let (local, own) = tile_triangles(global, tris, list, offset, &mut scratch.vertices);
    let side = (tile + 2 * margin) as usize;
    let grid = Grid {
        origin: DVec3::ZERO,
        h: 1.0,
        n: [side, side, tl.nz],
    };
    let mut field = Field::inside_in(grid, &local, &own, scratch);
    let measured = tile_distances(&mut field, &local, &own, tl, scratch);
    let hits = band_hits(&field, measured, tl);
    field.recycle(scratch);
    hits_to_leaves(hits, t, tl)
}

/// The tile's own triangles, over compact vertex numbers (in order of first
/// use), and those vertices less `offset`: through the worker's table
/// `remap` of every vertex's number in the tile, set back to none for the
/// next tile.
fn tile_triangles(
    global: &[DVec3],
    tris: &[[u32; 3]],
    list: &[u32],
    offset: DVec3,
    remap: &mut Vec<u32>,
) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    if remap.len() < global.len() {
        remap.resize(global.len(), NONE);
    }
    let mut used: Vec<u32> = Vec::new();
    let mut own = Vec::with_capacity(list.len());
    for &ti in list {
        own.push(tris[ti as usize].map(|v| {
            let slot = &mut remap[v as usize];
            if *slot == NONE {
                *slot = used.len() as u32;
                used.push(v);
            }
            *slot
        }));
    }
    let local: Vec<DVec3> = used.iter().map(|&v| global[v as usize] - offset).collect();
    for &v in &used {
        remap[v as usize] = NONE;
    }
    (local, own)
}

/// The tile's distances: measured near the surface, then carried out to
/// the band's half width (and the dilation). Returns the voxels with a
/// distance, in index order.
fn tile_distances(
    field: &mut Field,
    local: &[DVec3],
    own: &[[u32; 3]],
    tl: &Tiling,
    scratch: &mut Scratch,
) -> Vec<usize> {
    if tl.dilation > 0.0 {
        // The dilated solid's surface is `dilation` from any triangle that
        // no other copy buries: measure from every voxel near one (an
        // outside voxel's nearest triangle is on the union's surface). A
        // voxel within a voxel of its nearest triangle has measured it; one
        // farther may not have (the walk covers a triangle's box, not its
        // neighbourhood), so it is left to the propagation.
        band_distances(field, local, own, Only::default());
        field.forget_beyond(1.0);
    } else {
        union_surface_distances(field, local, own, scratch);
    }
    // Layers to the half width and no more. A voxel `v` within `half_width`
    // of a surface point `p` whose cell has a corner `c` on the other side
    // is at most `ceil(half_width)` king's moves from a voxel next to a
    // change of sign: a path from `v` to `c` one axis step at a time stays
    // within |v - p| + 1 < half_width + 1 of `v` along each axis, and
    // crosses the sign between two face neighbours, the first of which is
    // such a voxel. Only features finer than a cell (every corner on one
    // side), which the level set does not show, are farther. A dilation's
    // band starts from every voxel near a triangle instead, and keeps a
    // layer more.
    let reach = tl.half_width + tl.dilation;
    let layers = reach.ceil() as usize + usize::from(tl.dilation > 0.0);
    propagate(field, local, own, (layers, true, reach), None)
}

/// The `measured` voxels of the tile's own columns within the half width,
/// in index order, as (leaf of the tile's own columns, offset in the leaf,
/// value in world units).
fn band_hits(field: &Field, measured: Vec<usize>, tl: &Tiling) -> Vec<(u32, u16, f32)> {
    let (g, margin, half_width) = (&field.grid, tl.margin, tl.half_width);
    let own_columns = margin as usize..(margin + tl.size) as usize;
    let (across, layers) = ((tl.size / LEAF) as usize, tl.nz.div_ceil(LEAF as usize));
    measured
        .into_par_iter()
        .filter_map(|i| {
            let d = field.dist[i] - tl.dilation;
            if d.abs() >= half_width {
                return None;
            }
            let c = g.coords(i);
            if !(own_columns.contains(&c[0]) && own_columns.contains(&c[1])) {
                return None;
            }
            let [x, y, z] = [c[0] - margin as usize, c[1] - margin as usize, c[2]];
            let leaf = ((x / 8) * across + y / 8) * layers + z / 8;
            let offset = ((x % 8) << 6) | ((y % 8) << 3) | (z % 8);
            Some((leaf as u32, offset as u16, d * tl.scale))
        })
        .collect()
}

/// The band's `hits` as the leaves of tile `t` that hold them, each leaf
/// added at its first hit.
fn hits_to_leaves(hits: Vec<(u32, u16, f32)>, t: [i64; 2], tl: &Tiling) -> Leaves {
    let (across, layers) = ((tl.size / LEAF) as usize, tl.nz.div_ceil(LEAF as usize));
    let mut slot = vec![NONE; across * across * layers];
    let mut leaves = Leaves::default();
    let background = tl.half_width * tl.scale;
    for (leaf, offset, value) in hits {
        let s = &mut slot[leaf as usize];
        if *s == NONE {
            let l = leaf as i64;
            let (lx, ly, lz) = (
                l / (across * layers) as i64,
                (l / layers as i64) % across as i64,
                l % layers as i64,
            );
            let origin = [t[0] + LEAF * lx, t[1] + LEAF * ly, tl.z0 + LEAF * lz];
            *s = leaves.push(origin.map(|c| c as i32), background) as u32;
        }
        leaves.set_on(*s as usize, offset as usize, value);
    }
    leaves
}

/// Exact distances at the voxels next to a change of sign. Outside voxels'
/// nearest triangles are on the union's surface (a nearer buried face would
/// be behind it); inside ones measure to those triangles only, not to faces
/// buried inside other copies.
fn union_surface_distances(
    field: &mut Field,
    local: &[DVec3],
    own: &[[u32; 3]],
    scratch: &mut Scratch,
) {
    let (mut outer, mut inner) = (
        std::mem::take(&mut scratch.outer),
        std::mem::take(&mut scratch.inner),
    );
    field.surface_voxels(&mut outer, &mut inner);
    band_distances(
        field,
        local,
        own,
        Only {
            voxels: Some(&outer),
            ..Only::default()
        },
    );
    let mut surface = vec![false; own.len()];
    for (i, o) in outer.iter().enumerate() {
        if *o && field.near[i] != NONE {
            surface[field.near[i] as usize] = true;
        }
    }
    band_distances(
        field,
        local,
        own,
        Only {
            voxels: Some(&inner),
            triangles: Some(&surface),
            ..Only::default()
        },
    );
    (scratch.outer, scratch.inner) = (outer, inner);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two overlapping icospheres, big enough in voxels for several tiles.
    fn two_balls() -> (Vec<f32>, Vec<u32>) {
        let s = crate::synth::Shape::icosphere(1.0, 5);
        let (mut points, mut tris) = (Vec::new(), Vec::new());
        for dx in [0.0f32, 0.8] {
            let base = (points.len() / 3) as u32;
            for p in &s.positions {
                points.extend([p[0] + dx, p[1], p[2]]);
            }
            tris.extend(s.indices.iter().map(|i| i + base));
        }
        (points, tris)
    }

    #[test]
    fn across_tiles_the_union_matches_openvdb_and_the_analytic_volume() {
        let (points, tris) = two_balls();
        let voxel = 1.0 / 160.0; // 320 voxels across a ball: several tiles
        let p = Progress::new();
        let ours = level_set(&points, &tris, voxel, 3.0, 0.0, &p).unwrap();
        let theirs = LevelSet::from_mesh(
            &points,
            &tris,
            voxel,
            3.0,
            &crate::progress::Progress::new(),
        )
        .unwrap();
        let (a, b) = (ours.volume().unwrap(), theirs.volume().unwrap());
        // Two unit balls 0.8 apart (less the polyhedron's shortfall).
        let lens = std::f64::consts::PI / 12.0 * (4.0 + 0.8) * (2.0f64 - 0.8).powi(2);
        let analytic = 2.0 * 4.0 / 3.0 * std::f64::consts::PI - lens;
        assert!((a - b).abs() < 1e-3 * b, "{a} vs OpenVDB {b}");
        assert!((a - analytic).abs() < 5e-3 * analytic, "{a} vs {analytic}");
        let again = level_set(&points, &tris, voxel, 3.0, 0.0, &p).unwrap();
        assert_eq!(again.active_voxel_count(), ours.active_voxel_count());
        assert_eq!(again.volume().unwrap(), a);
    }

    /// The band's voxels, and those within `half - 0.05` voxels of the
    /// surface by `sdf` (world units) on the lattice `-n..=n`.
    fn band_and_near(
        points: &[f32],
        tris: &[u32],
        voxel: f64,
        half: f32,
        n: i32,
        sdf: impl Fn(glam::DVec3) -> f64,
    ) -> (LevelSet, Vec<([i32; 3], f32)>, usize) {
        let ls = level_set(points, tris, voxel, half, 0.0, &Progress::new()).unwrap();
        let active: std::collections::HashSet<[i32; 3]> =
            ls.active_voxels(0).unwrap().into_iter().collect();
        let mut near = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                for k in -n..=n {
                    let x = glam::DVec3::new(i as f64, j as f64, k as f64) * voxel;
                    let d = sdf(x) / voxel;
                    if d.abs() < f64::from(half) - 0.05 {
                        near.push(([i, j, k], d as f32));
                    }
                }
            }
        }
        let missing = near.iter().filter(|(c, _)| !active.contains(c)).count();
        (ls, near, missing)
    }

    /// Every voxel within the half width of a turned box's surface is in
    /// the band, at several turns and sub-voxel offsets (where the sign
    /// changes three king's moves away).
    #[test]
    fn the_band_reaches_its_half_width_around_turned_boxes() {
        let voxel = 1.0 / 16.0;
        for (k, (axis, angle, shift)) in [
            (glam::DVec3::Z, 45.0f64, 0.0),
            (glam::DVec3::new(1.0, 1.0, 0.0), 35.26, 0.31),
            (glam::DVec3::new(1.0, 2.0, 3.0), 27.0, 0.57),
            (glam::DVec3::new(3.0, 1.0, 1.0), 61.0, 0.83),
        ]
        .into_iter()
        .enumerate()
        {
            let turn = glam::DQuat::from_axis_angle(axis.normalize(), angle.to_radians());
            let offset = glam::DVec3::splat(shift * voxel);
            let cube = crate::mesh::TriMesh::cuboid([-1.0; 3], [1.0; 3]);
            let points: Vec<f32> = cube
                .positions
                .iter()
                .flat_map(|p| {
                    let q = turn * glam::Vec3::from(*p).as_dvec3() + offset;
                    [q.x as f32, q.y as f32, q.z as f32]
                })
                .collect();
            let tris: Vec<u32> = cube.triangles.iter().flatten().copied().collect();
            let (_, near, missing) = band_and_near(&points, &tris, voxel, 3.0, 34, |x| {
                let q = (turn.inverse() * (x - offset)).abs() - glam::DVec3::ONE;
                q.max(glam::DVec3::ZERO).length() + q.max_element().min(0.0)
            });
            assert_eq!(missing, 0, "turn {k}: {missing} of {} missing", near.len());
        }
    }

    /// Every voxel within the half width of a ball's surface is in the
    /// band, with about its distance (the layers reach the band's edge).
    #[test]
    fn the_band_holds_every_voxel_within_its_half_width() {
        let s = crate::synth::Shape::icosphere(1.0, 5);
        let points: Vec<f32> = s.positions.iter().flatten().copied().collect();
        let voxel = 1.0 / 40.0;
        let (ls, near, missing) =
            band_and_near(&points, &s.indices, voxel, 3.0, 45, |x| x.length() - 1.0);
        assert_eq!(missing, 0, "{missing} of {} voxels missing", near.len());
        let at: Vec<[f32; 3]> = near
            .iter()
            .map(|(c, _)| c.map(|v| (f64::from(v) * voxel) as f32))
            .collect();
        let values = ls.sample(&at).unwrap();
        let worst = near
            .iter()
            .zip(&values)
            .map(|((_, d), v)| (v / voxel as f32 - d).abs())
            .fold(0.0f32, f32::max);
        // Distances carried from neighbours' triangles are upper bounds,
        // off by up to about a triangle's size when the triangles are as
        // small as the voxels (about a voxel across here).
        assert!(worst < 0.5, "{worst} voxels off");
    }
}
#[cfg(test)]
mod dilation_tests {
    use super::*;
    use crate::mesh::TriMesh;

    fn flat(m: &TriMesh) -> (Vec<f32>, Vec<u32>) {
        (
            m.positions.iter().flatten().copied().collect(),
            m.triangles.iter().flatten().copied().collect(),
        )
    }

    /// A box (axis-aligned, or turned so its thin sides are diagonal
    /// slivers across the voxels) dilated by `r`: Steiner's formula.
    #[test]
    fn a_dilated_box_has_the_volume_of_its_minkowski_sum() {
        let p = Progress::new();
        for (lo, hi, r, turn) in [
            ([0.0, 0.0, 0.0], [3.0, 2.0, 0.2], 0.4, 0.0f32),
            ([0.1, 0.3, 0.05], [2.1, 1.3, 0.08], 0.4, 0.0),
            ([0.0, 0.0, 0.0], [3.0, 2.0, 0.03], 0.3, 0.6),
        ] {
            let mut m = TriMesh::cuboid(lo, hi);
            let (s, c) = turn.sin_cos();
            for q in &mut m.positions {
                let [x, y, z] = *q;
                let (x, z) = (c * x - s * z, s * x + c * z);
                let (y, z) = (c * y - s * z, s * y + c * z);
                *q = [x, y, z];
            }
            let (points, tris) = flat(&m);
            let ls = level_set(&points, &tris, 0.05, 3.0, r, &p).unwrap();
            let [a, b, c] = [0, 1, 2].map(|k| f64::from(hi[k] - lo[k]));
            let pi = std::f64::consts::PI;
            let expected = a * b * c
                + 2.0 * r * (a * b + b * c + c * a)
                + pi * r * r * (a + b + c)
                + 4.0 / 3.0 * pi * r.powi(3);
            let v = ls.volume().unwrap();
            assert!(
                (v - expected).abs() < 0.01 * expected,
                "{v} for {expected} (turned {turn})"
            );
            // Nothing but the dilated box: its bounds are the box's, r out.
            let (blo, bhi) = m.bounds();
            let mesh = ls.to_raw_mesh().unwrap();
            for q in mesh.points.chunks_exact(3) {
                for k in 0..3 {
                    let slack = r as f32 + 0.05;
                    assert!(q[k] > blo[k] - slack && q[k] < bhi[k] + slack, "{q:?}");
                }
            }
        }
    }

    #[test]
    fn a_negative_dilation_is_refused() {
        let m = TriMesh::cuboid([0.0; 3], [1.0; 3]);
        let (points, tris) = flat(&m);
        let p = Progress::new();
        assert!(level_set(&points, &tris, 0.1, 3.0, -0.1, &p).is_err());
        assert!(level_set(&points, &tris, 0.1, 3.0, f64::NAN, &p).is_err());
    }

    /// Many thin, overlapping, randomly turned plates (cores thinner than a
    /// voxel, sliver sides whose boxes cross other plates' surroundings),
    /// dilated: every point clearly inside or outside the true dilated
    /// union is on its side in the level set.
    #[test]
    fn dilated_thin_plates_are_on_the_right_side_everywhere() {
        let mut rng = crate::technique::exploded::Rng::new(7);
        let mut rnd = move || rng.unit();
        let (voxel, r) = (0.05f32, 0.08f32);
        let mut plates = Vec::new();
        let (mut points, mut tris) = (Vec::new(), Vec::new());
        for _ in 0..60 {
            let c = glam::Vec3::new(rnd(), rnd(), rnd()) * 2.0;
            let e = |rnd: &mut dyn FnMut() -> f32| {
                glam::Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 1.5
            };
            let t = [c, c + e(&mut rnd), c + e(&mut rnd)];
            let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
            let depth = 0.005 + 0.05 * rnd();
            let base = (points.len() / 3) as u32;
            for p in t.iter().chain(t.map(|p| p - n * depth).iter()) {
                points.extend(p.to_array());
            }
            let b = base;
            tris.extend([b, b + 1, b + 2, b + 5, b + 4, b + 3]);
            for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                tris.extend([b + j, b + i, b + i + 3, b + j, b + i + 3, b + j + 3]);
            }
            plates.push((t, n, depth));
        }
        let ls = level_set(
            &points,
            &tris,
            voxel.into(),
            3.0,
            r.into(),
            &Progress::new(),
        )
        .unwrap();
        let as_d = |v: glam::Vec3| DVec3::new(v.x.into(), v.y.into(), v.z.into());
        let truth = |q: glam::Vec3| -> f32 {
            let mut best = f32::MAX;
            for k in 0..plates.len() {
                for t in tris[k * 24..k * 24 + 24].chunks_exact(3) {
                    let v = [0, 1, 2].map(|i| {
                        let p = &points[t[i] as usize * 3..];
                        as_d(glam::Vec3::new(p[0], p[1], p[2]))
                    });
                    best = best.min(crate::raster::point_triangle_sq(as_d(q), v).sqrt() as f32);
                }
            }
            best
        };
        let mut wrong = 0;
        let mut tested = 0;
        for _ in 0..20000 {
            let q = glam::Vec3::new(rnd(), rnd(), rnd()) * 2.6 - glam::Vec3::splat(0.3);
            let d = truth(q);
            // Outside every core (they are thinner than the margin here, so
            // a point this far from their faces is outside them).
            if d > 0.1 * voxel && (d - r).abs() > 0.5 * voxel {
                tested += 1;
                let v = ls.sample(&[q.to_array()]).unwrap()[0];
                if (v < 0.0) != (d < r) {
                    wrong += 1;
                }
            }
        }
        assert!(tested > 5000, "{tested}");
        assert_eq!(wrong, 0, "{wrong} of {tested} points on the wrong side");
    }
}
