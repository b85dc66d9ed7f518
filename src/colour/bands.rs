//! Time bands: the sculpture partitioned by time into solids that do not
//! overlap and together make exactly the sculpture, for printers with
//! several materials (one part per extruder).
//!
//! The range is cut into `n` equal spans. Each of the plan's solids belongs
//! to the span of its time (a sweep samples at every boundary and starts a
//! new run there, so none of its solids straddles one). With `L_k` the union
//! of the solids of bands `k` and later, each dilated by a voxel so that it
//! covers what meshing and cleaning moved, and `S` the finished sculpture:
//!
//! ```text
//! band 0     = S − L_1
//! band k     = S ∩ L_k − L_(k+1)
//! band n − 1 = S ∩ L_(n−1)
//! ```
//!
//! Later copies win where copies overlap; on the surface this is the copy
//! whose surface it is, so the bands' boundaries on the outside are the
//! creases where copies meet. What no copy covers (a base, bridging tubes,
//! filled cavities, thickened walls beyond a voxel) is in band 0 unless it
//! is thin, below.
//!
//! # Guarantees
//! - The bands are cut from the sculpture's own level set: at every voxel
//!   exactly one band is inside where the sculpture is, so their volumes
//!   sum to the sculpture's, and adjacent bands share their boundary's
//!   samples (one is `φ`, the other `−φ`).
//! - No band keeps a piece too thin or too small to print alone: a
//!   connected piece of a band that holds no ball of `--min-wall`/2, or is
//!   under the dust floor, joins the neighbouring band (in time) nearest
//!   it. Every band is meshed by the guaranteed mesher (closed, 2-manifold,
//!   outward) with its cavities kept (another band fills them).
//!
//! # Limits
//! - Where the well-composed repair adds a voxel to one band at a critical
//!   configuration, the two bands overlap by that voxel.
//! - Motion elasticity has no copies to band (its one surface is stretched
//!   by advection): refused, use `--colour time`.
//! - Under surface differentiation the bands follow the copies, not the
//!   differentiated pieces: material of copy `i` that copy `i + 1` also
//!   covers is in `i + 1`'s band.

use crate::compose::{self, Solid};
use crate::error::Result;
use crate::mesh::TriMesh;
use crate::mesh::components;
use crate::mesh::field::Field;
use crate::mesh::solid::{CleanSettings, mesh_clean};
use crate::mesh::wellcomposed;
use crate::progress::Progress;
use crate::technique::{Plan, TimeRange};
use crate::vdb::LevelSet;

/// One band: its time span, solid and mesh.
pub struct Band {
    /// Start and end of its span (clip seconds).
    pub from: f32,
    /// End of its span.
    pub to: f32,
    /// Its level set.
    pub level_set: LevelSet,
    /// Its mesh (print frame, mm).
    pub mesh: TriMesh,
    /// Pieces it took from neighbouring bands (too thin or small alone).
    pub merged_in: usize,
    /// Its volume (mm³, voxels counted).
    pub volume_mm3: f64,
    /// Its separate pieces.
    pub bodies: usize,
    /// Dust the final meshing still removed (mm³).
    pub dust_mm3: f64,
    /// Voxels the mesher's repair added so that it is a 2-manifold (where
    /// it may overlap a neighbouring band by that voxel).
    pub repair_voxels: usize,
    /// Its own check: closed, 2-manifold, outward, no crossings (walls are
    /// the whole sculpture's, checked there: a band's edge where it meets
    /// another on the surface is a wedge, thin by nature).
    pub print: crate::print::PrintReport,
}

/// What the partition needs besides the plan and the sculpture.
pub struct BandSettings<'a> {
    /// How many bands.
    pub count: usize,
    /// The time range they divide.
    pub range: TimeRange,
    /// How the plan's solids are rasterised.
    pub compose: &'a compose::Settings,
    /// The thinnest wall (mm; 0: no limit).
    pub min_wall: f32,
    /// The smallest piece (mm³).
    pub floor_mm3: f64,
}

/// Which band each of `plan`'s solids is in (by the middle of its span).
fn band_of_solids(plan: &Plan, breaks: &[f32]) -> Vec<usize> {
    (0..plan.solids.len())
        .map(|i| {
            let (a, b) = plan.span_of(i);
            let mid = 0.5 * (a + b);
            breaks.iter().filter(|&&t| t <= mid).count()
        })
        .collect()
}

/// `L_k` for k = 1..n (index k - 1): the union of the solids of band `k`
/// and later, dilated by `grow` mm; `None` where there are none.
fn later_unions(
    plan: &Plan,
    band: &[usize],
    n: usize,
    s: &compose::Settings,
    grow: f32,
    progress: &Progress,
) -> Result<Vec<Option<LevelSet>>> {
    let mut out: Vec<Option<LevelSet>> = (1..n).map(|_| None).collect();
    let mut later: Option<LevelSet> = None;
    for k in (1..n).rev() {
        let solids: Vec<Solid> = plan
            .solids
            .iter()
            .zip(band)
            .filter(|(x, b)| **b == k && !x.triangles.is_empty())
            .map(|(x, _)| x.clone())
            .collect();
        if !solids.is_empty() {
            let mut g = compose::union_all(&solids, s, progress)?;
            progress.checkpoint()?;
            g.dilate(grow)?;
            later = Some(match later.take() {
                Some(mut l) => {
                    l.csg_union(g)?;
                    l
                }
                None => g,
            });
        }
        out[k - 1] = match &later {
            Some(l) => Some(l.try_clone()?),
            None => None,
        };
    }
    Ok(out)
}

/// `S ∩ inside − outside` (either may be absent: everything, nothing).
fn cut(
    sculpture: &LevelSet,
    inside: Option<&LevelSet>,
    outside: Option<&LevelSet>,
    first: bool,
) -> Result<Option<LevelSet>> {
    let mut b = sculpture.try_clone()?;
    match inside {
        Some(i) => b.csg_intersection(i.try_clone()?)?,
        None if !first => return Ok(None),
        None => {}
    }
    if let Some(o) = outside {
        b.csg_difference(o.try_clone()?)?;
    }
    Ok(Some(b))
}

/// Partitions `sculpture` by the times of `plan`'s solids (see the module's
/// doc), meshing every band.
///
/// # Errors
/// A technique with no copies (elasticity), fewer than two bands, an
/// OpenVDB failure or cancellation.
pub fn partition(
    sculpture: &LevelSet,
    plan: &Plan,
    s: &BandSettings,
    progress: &Progress,
) -> Result<Vec<Band>> {
    let n = s.count;
    let colouring = crate::colour::Colouring::Bands(n);
    colouring.check_bands_of(plan.advection.is_some())?;
    let breaks = colouring.breaks(s.range);
    let band = band_of_solids(plan, &breaks);
    let voxel = sculpture.voxel_size() as f32;
    let later = later_unions(plan, &band, n, s.compose, voxel, progress)?;
    let mut sets: Vec<Option<LevelSet>> = Vec::with_capacity(n);
    for k in 0..n {
        let inside = k.checked_sub(1).and_then(|i| later[i].as_ref());
        let outside = later.get(k).and_then(Option::as_ref);
        sets.push(cut(sculpture, inside, outside, k == 0)?);
    }
    drop(later);
    let merged = merge_thin_pieces(&mut sets, s)?;
    progress.checkpoint()?;
    let clean = CleanSettings {
        floor_mm3: s.floor_mm3,
        keep_cavities: true,
    };
    let mut bands = Vec::new();
    for (k, set) in sets.into_iter().enumerate() {
        let Some(mut ls) = set else { continue };
        let (mesh, report) = mesh_clean(&mut ls, &clean)?;
        if mesh.triangles.is_empty() {
            continue;
        }
        let own = crate::print::PrintSettings {
            min_wall: 0.0,
            bed: None,
            probe_voxel: None,
        };
        let print = crate::print::print_check(&mesh, &own, progress)?;
        bands.push(Band {
            from: k.checked_sub(1).map_or(s.range.from, |i| breaks[i]),
            to: breaks.get(k).copied().unwrap_or(s.range.to),
            level_set: ls,
            mesh,
            merged_in: merged[k],
            volume_mm3: report.body_volumes.iter().sum::<f64>()
                - report.cavity_volumes.iter().sum::<f64>(),
            bodies: report.bodies,
            dust_mm3: report.dust_volume,
            repair_voxels: report.flips,
            print,
        });
        progress.checkpoint()?;
    }
    Ok(bands)
}

/// Moves every piece of a band that is too thin (holds no ball of
/// `min_wall / 2`) or too small to print alone into the neighbouring band
/// whose solid is nearest it, band by band in time order; returns how many
/// pieces each band took in.
fn merge_thin_pieces(sets: &mut [Option<LevelSet>], s: &BandSettings) -> Result<Vec<usize>> {
    let n = sets.len();
    let mut taken = vec![0; n];
    for k in 0..n {
        let Some(ls) = sets[k].take() else { continue };
        let mut field = Field::from_level_set(&ls)?;
        wellcomposed::repair(&mut field);
        let labels = components::label(&field);
        let cell = ls.voxel_size().powi(3);
        let deepest = components::deepest(&field, &labels);
        let thin: Vec<bool> = labels
            .components
            .iter()
            .zip(&deepest)
            .map(|(c, d)| {
                c.inside
                    && ((c.voxels as f64 * cell) < s.floor_mm3
                        || (s.min_wall > 0.0 && d.0 > -0.5 * s.min_wall))
            })
            .collect();
        if !thin.iter().any(|&t| t) {
            sets[k] = Some(ls);
            continue;
        }
        // Each thin piece goes to the neighbour whose solid is nearest its
        // deepest voxel.
        let voxel = ls.voxel_size() as f32;
        let at: Vec<[f32; 3]> = deepest
            .iter()
            .map(|d| d.1.map(|c| c as f32 * voxel))
            .collect();
        let near = |j: Option<usize>| -> Result<Vec<f32>> {
            match j.and_then(|j| sets.get(j)).and_then(Option::as_ref) {
                Some(nb) => nb.sample(&at),
                None => Ok(vec![f32::INFINITY; at.len()]),
            }
        };
        let (before, after) = (near(k.checked_sub(1))?, near(Some(k + 1))?);
        let dest: Vec<Option<usize>> = (0..thin.len())
            .map(
                |c| match (thin[c], before[c].is_finite(), after[c].is_finite()) {
                    (false, _, _) | (true, false, false) => None,
                    (true, true, false) => Some(k - 1),
                    (true, false, true) => Some(k + 1),
                    (true, true, true) if before[c] <= after[c] => Some(k - 1),
                    _ => Some(k + 1),
                },
            )
            .collect();
        let mut keep = field.clone();
        let moving: Vec<bool> = dest.iter().map(Option::is_some).collect();
        components::flip_components(&mut keep, &labels, &moving);
        for j in [k.checked_sub(1), Some(k + 1)].into_iter().flatten() {
            let going: Vec<bool> = dest.iter().map(|d| *d == Some(j)).collect();
            if !going.iter().any(|&g| g) {
                continue;
            }
            let stay: Vec<bool> = labels
                .components
                .iter()
                .zip(&going)
                .map(|(c, g)| c.inside && !g)
                .collect();
            let mut pieces = field.clone();
            components::flip_components(&mut pieces, &labels, &stay);
            let mut moved = ls.try_clone()?;
            pieces.changes().write_into(&mut moved)?;
            if let Some(target) = sets[j].as_mut() {
                target.csg_union(moved)?;
                taken[j] += going.iter().filter(|&&g| g).count();
            }
        }
        let mut rest = ls.try_clone()?;
        keep.changes().write_into(&mut rest)?;
        sets[k] = Some(rest);
    }
    Ok(taken)
}
