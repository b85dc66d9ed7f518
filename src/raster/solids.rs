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

use super::{Field, Grid, NONE, Only, band_distances, propagate};
use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::vdb::LevelSet;

/// Memory for one tile's arrays (voxels; 8 bytes each, and 3 more for the
/// masks).
const TILE_VOXELS: usize = 4_000_000;

/// Band voxels (index coordinates) and their signed distances (voxels).
type Band = Vec<([i32; 3], f32)>;

/// How the columns are cut into tiles.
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
}

/// The level set of the union of closed meshes `points` (world units, xyz
/// triples) / `triangles`, at `voxel`, with a band of `half_width` voxels.
///
/// # Errors
/// Cancellation, coordinates beyond the index range, or an OpenVDB failure.
pub fn level_set(
    points: &[f32],
    triangles: &[u32],
    voxel: f64,
    half_width: f32,
    progress: &Progress,
) -> Result<LevelSet> {
    let global: Vec<DVec3> = points
        .chunks_exact(3)
        .map(|p| DVec3::new(p[0].into(), p[1].into(), p[2].into()) / voxel)
        .collect();
    let tris: Vec<[u32; 3]> = triangles
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect();
    let margin = half_width.ceil() as i64 + 2;
    let (lo, hi) = global.iter().fold(
        (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
        |(a, b), p| (a.min(*p), b.max(*p)),
    );
    if global.is_empty() || lo.min_element() < -1.0e9 || hi.max_element() > 1.0e9 {
        return Err(Error::Invalid(
            "the solids lie beyond the voxel index range".into(),
        ));
    }
    let lo = lo.floor().as_i64vec3() - margin;
    let hi = hi.ceil().as_i64vec3() + margin;
    let nz = (hi.z - lo.z + 1) as usize;
    let side = ((TILE_VOXELS / nz) as f64).sqrt() as i64;
    let tile = (side - 2 * margin).max(16);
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
    };
    // Two tiles at a time (one per core), each in parallel inside: at most
    // two tiles' arrays alive, whatever the scheduling.
    let one = |(t, list): (&[i64; 2], &Vec<u32>)| -> Result<Band> {
        progress.checkpoint()?;
        let band = tile_band(&global, &tris, list, *t, &tiling);
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress.within(k as f32 / tiles.len() as f32);
        Ok(band)
    };
    let mut bands: Vec<Result<Band>> = Vec::with_capacity(tiles.len());
    let pairs: Vec<(&[i64; 2], &Vec<u32>)> = tiles.iter().zip(lists.iter()).collect();
    for pair in pairs.chunks(2) {
        if let [a, b] = pair {
            let (x, y) = rayon::join(|| one(*a), || one(*b));
            bands.extend([x, y]);
        } else {
            bands.extend(pair.iter().map(|a| one(*a)));
        }
    }
    let mut voxels = Vec::new();
    let mut values = Vec::new();
    for b in bands {
        for (c, v) in b? {
            voxels.push(c);
            values.push(v * voxel as f32);
        }
    }
    LevelSet::from_band(&voxels, &values, voxel, half_width)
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
/// the union's surface, with their signed distances (voxels).
fn tile_band(global: &[DVec3], tris: &[[u32; 3]], list: &[u32], t: [i64; 2], tl: &Tiling) -> Band {
    if list.is_empty() {
        return Vec::new();
    }
    let (tile, margin, half_width) = (tl.size, tl.margin, tl.half_width);
    let offset = DVec3::new((t[0] - margin) as f64, (t[1] - margin) as f64, tl.z0 as f64);
    // The tile's own triangles, over compact vertex numbers.
    let mut remap = std::collections::HashMap::new();
    let mut local = Vec::new();
    let mut own = Vec::with_capacity(list.len());
    for &ti in list {
        own.push(tris[ti as usize].map(|v| {
            *remap.entry(v).or_insert_with(|| {
                local.push(global[v as usize] - offset);
                local.len() as u32 - 1
            })
        }));
    }
    let side = (tile + 2 * margin) as usize;
    let grid = Grid {
        origin: DVec3::ZERO,
        h: 1.0,
        n: [side, side, tl.nz],
    };
    let mut field = Field::inside(grid, &local, &own);
    // Outside voxels' nearest triangles are on the union's surface (a
    // nearer buried face would be behind it); inside ones measure to those
    // triangles only, not to faces buried inside other copies.
    let (outer, inner) = field.surface_voxels();
    band_distances(
        &mut field,
        &local,
        &own,
        Only {
            voxels: Some(&outer),
            triangles: None,
        },
    );
    let mut surface = vec![false; own.len()];
    for (i, o) in outer.iter().enumerate() {
        if *o && field.near[i] != NONE {
            surface[field.near[i] as usize] = true;
        }
    }
    band_distances(
        &mut field,
        &local,
        &own,
        Only {
            voxels: Some(&inner),
            triangles: Some(&surface),
        },
    );
    propagate(
        &mut field,
        &local,
        &own,
        half_width.ceil() as usize + 1,
        true,
    );
    let g = &field.grid;
    let core = margin as usize..(margin + tile) as usize;
    (0..g.len())
        .filter_map(|i| {
            let c = g.coords(i);
            let d = field.dist[i];
            (core.contains(&c[0])
                && core.contains(&c[1])
                && field.near[i] != NONE
                && d.abs() < half_width)
                .then(|| {
                    let w = [0, 1, 2].map(|k| (offset[k] as i64 + c[k] as i64) as i32);
                    (w, d)
                })
        })
        .collect()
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
        let ours = level_set(&points, &tris, voxel, 3.0, &p).unwrap();
        let theirs = LevelSet::from_mesh(&points, &tris, voxel, 3.0).unwrap();
        let (a, b) = (ours.volume().unwrap(), theirs.volume().unwrap());
        // Two unit balls 0.8 apart (less the polyhedron's shortfall).
        let lens = std::f64::consts::PI / 12.0 * (4.0 + 0.8) * (2.0f64 - 0.8).powi(2);
        let analytic = 2.0 * 4.0 / 3.0 * std::f64::consts::PI - lens;
        assert!((a - b).abs() < 1e-3 * b, "{a} vs OpenVDB {b}");
        assert!((a - analytic).abs() < 5e-3 * analytic, "{a} vs {analytic}");
        let again = level_set(&points, &tris, voxel, 3.0, &p).unwrap();
        assert_eq!(again.active_voxel_count(), ours.active_voxel_count());
        assert_eq!(again.volume().unwrap(), a);
    }
}
