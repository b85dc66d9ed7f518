//! Stamps to one level set.
//!
//! Each stamp is one part's closed solid posed at one time, already in the
//! print frame. Closed solids are rasterised together, so overlapping,
//! touching and separate closed shells all come out as their union in one
//! pass: by default ([`Strategy::Winding`], `raster::solids`)
//! inside by winding number and distances only near the union's surface, so
//! the cost follows what is kept, not the stamps' overlapping triangles.
//! OpenVDB's `meshToVolume` over the same triangles
//! ([`Strategy::Combined`]), and [`Strategy::PerCopy`], which rasterises each
//! stamp alone and CSG-unions, are slower on overlapping stamps and kept for
//! comparison (`cargo bench --bench temporal` times the three). Parts left
//! open after repair are rasterised as shells of thickness `shell` by
//! OpenVDB and unioned in.
//!
//! Fillets (`blend`, [`smooth_union_into`], [`union_smooth`]): the groups
//! are fused by the polynomial smooth minimum of radius R, which never
//! exceeds the minimum and never falls more than R below it, so the result
//! contains the sharp union and lies within R of it, whatever the number of
//! groups. The band it needs is computed once from R
//! ([`vdb::fillet_band`]): up to 8 voxels of R it is computed at the
//! sculpture's voxel on a band of R and four voxels; past that, on a grid
//! whose voxel is R / 8 (so any R up to the sculpture's size has a band,
//! and the cost does not grow with R), resampled to the sculpture's voxel
//! by a quadratic B-spline and unioned with the sharp union rasterised at
//! the sculpture's voxel: the detail of the copies is kept, the fillets are
//! as smooth as the coarse grid's B-spline, and containment is exact by the
//! union. The groups of a fillet are rasterised by OpenVDB's `meshToVolume`
//! (its distances hold far from the surface, where a fillet reads them).

use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::technique::Plan;
use crate::vdb::{self, LevelSet};

/// How stamps are turned into one level set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// Inside by winding number, exact distances near the union's surface
    /// only (`raster::solids`): the cost follows what is kept.
    #[default]
    Winding,
    /// One `meshToVolume` over all stamps' triangles.
    Combined,
    /// One `meshToVolume` per stamp, then `csgUnion`.
    PerCopy,
}

impl Strategy {
    /// The strategy for a group rasterised in one pass (per copy is
    /// combined).
    fn one_pass(self) -> Self {
        match self {
            Self::PerCopy => Self::Combined,
            other => other,
        }
    }
}

/// One posed solid, in print-frame millimetres.
#[derive(Debug, Clone, Default)]
pub struct Solid {
    /// x, y, z per point.
    pub points: Vec<f32>,
    /// Triangle indices into `points`.
    pub triangles: Vec<u32>,
    /// True when the part is closed; false means rasterise as a shell.
    pub closed: bool,
    /// The solid is this closed mesh dilated by `rounding` mm (0: the mesh
    /// itself): every point of it lies in a ball of that radius inside it,
    /// so no wall of it, or of its union with others, is thinner than twice
    /// that. Rasterised by winding number whatever the strategy.
    pub rounding: f32,
    /// A sweep's interval ([`crate::technique::sweep`]): a closed mesh that
    /// may overlap itself but whose winding number is never negative.
    /// Rasterised by winding number whatever the strategy, and never taken
    /// for a sheet however thin.
    pub swept: bool,
}

/// Settings of the compositor.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Settings {
    /// Voxel edge in millimetres.
    pub voxel: f64,
    /// Narrow-band half width in voxels.
    pub half_width: f32,
    /// Wall thickness (mm) for parts that are open.
    pub shell: f32,
    /// Rasterisation strategy.
    pub strategy: Strategy,
    /// Fillet radius (mm) between the plan's blend groups; 0 is the sharp union.
    pub blend: f32,
    /// Surface differentiation of the plan's sequences, if wanted.
    pub differentiate: Option<Differentiate>,
}

/// The plan's solids as one level set: differentiated along the plan's
/// sequences, or its blend groups fused smoothly, or all unioned.
///
/// # Errors
/// Differentiation asked of a technique without sequences, bands too wide
/// for the blend or gap, no triangles, or an OpenVDB failure.
pub fn compose(plan: &Plan, s: &Settings, progress: &Progress) -> Result<LevelSet> {
    match (&s.differentiate, &plan.sequences) {
        (Some(_), None) => Err(Error::setting(
            "differentiate",
            crate::error::Rule::Techniques {
                allowed: "temporal or spatial",
                chosen: "a plan without sequences",
            },
            "",
        )),
        (Some(d), Some(seq)) => differentiate(&plan.solids, seq, d, s, progress),
        (None, _) if s.blend > 0.0 => {
            union_smooth(&plan.solids, &plan.blend_groups, s.blend, s, progress)
        }
        (None, _) => union_all(&plan.solids, s, progress),
    }
}

/// Estimated narrow-band voxels for composing `plan`: see [`estimate_voxels`];
/// differentiation holds each copy twice, on its cutters' wider band.
///
/// # Errors
/// A gap too wide for the band.
pub fn estimate(plan: &Plan, s: &Settings) -> Result<u64> {
    let mut estimated = match plan.band_area {
        Some(area) => band_voxels(area, &plan.solids, s),
        None => estimate_voxels(&plan.solids, s),
    };
    if let Some(d) = &s.differentiate {
        let hw = cutter_half_width(d, s)?;
        estimated = (estimated as f64 * f64::from(hw / s.half_width) * 2.0) as u64;
    } else if s.blend > 0.0 {
        estimated = fillet_voxels(estimated, &plan.solids, s);
    }
    Ok(estimated)
}

/// The voxels a fillet holds beside `sharp`, the sharp union's estimate on
/// `s`'s band: at the sculpture's voxel, the union of the groups' bands
/// widened to the fillet's and one group's more (twice the widened
/// estimate); on a coarser grid, twice the sharp union's (it and the
/// resampled fillet) and twice the coarse bands' (their voxels fewer by the
/// square of the voxels' ratio). Either way, and the band around the
/// surface a fillet may add, at most that of the solids' box widened by the
/// radius.
fn fillet_voxels(sharp: u64, solids: &[Solid], s: &Settings) -> u64 {
    let band = vdb::fillet_band(s.blend, s.voxel);
    let widen = f64::from(band.half_width.max(s.half_width) / s.half_width);
    let factor = if band.at(s.voxel) {
        2.0 * widen
    } else {
        2.0 + 2.0 * widen * (s.voxel / band.voxel).powi(2)
    };
    let (lo, hi) = bounds(solids);
    let side: Vec<f64> = (0..3)
        .map(|k| f64::from(hi[k] - lo[k]).max(0.0) + 2.0 * f64::from(s.blend))
        .collect();
    let added = 2.0 * (side[0] * side[1] + side[1] * side[2] + side[2] * side[0]);
    (sharp as f64 * factor + by_area(added, solids, s) as f64).min(u64::MAX as f64) as u64
}

/// The box around every solid's points (empty: `lo` above `hi`).
fn bounds(solids: &[Solid]) -> ([f32; 3], [f32; 3]) {
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for p in solids.iter().flat_map(|x| x.points.chunks_exact(3)) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// `acc = acc ∪ other` with a fillet of `radius` (polynomial smooth minimum),
/// the one smooth union of the pipeline, on the band [`vdb::fillet_band`]
/// gives, computed once from the radius: at `acc`'s voxel, both bands are
/// widened to it first when narrower and the result keeps the wide band
/// (call [`LevelSet::rebuild`] to narrow it); past it, the smooth minimum
/// is taken of coarse copies of both and fused with their sharp union
/// (`fuse_coarse`), on `acc`'s own band. Either way the result contains
/// the sharp union and lies within `radius` of it.
///
/// # Errors
/// An OpenVDB failure.
pub fn smooth_union_into(acc: &mut LevelSet, other: &LevelSet, radius: f32) -> Result<()> {
    let band = vdb::fillet_band(radius, acc.voxel_size());
    let hw = band.half_width;
    if !band.at(acc.voxel_size()) {
        let mut coarse = acc.rebuild_at(band.voxel, hw)?;
        coarse.smooth_union(&other.rebuild_at(band.voxel, hw)?, radius)?;
        acc.csg_union(other.try_clone()?)?;
        return fuse_coarse(acc, &coarse);
    }
    if acc.half_width() < hw {
        *acc = acc.rebuild(0.0, hw)?;
    }
    if other.half_width() < hw {
        acc.smooth_union(&other.rebuild(0.0, hw)?, radius)
    } else {
        acc.smooth_union(other, radius)
    }
}

/// `sharp = sharp ∪ smooth`, `smooth` a smooth union computed on a coarser
/// grid: renormalised there, then resampled to `sharp`'s voxel and band
/// (trilinear, so the fillet stays smooth) and unioned sharply. `sharp`
/// keeps every detail of the sharp union; where the coarse copy reaches
/// past it (the fillets) the coarse surface shows.
///
/// # Errors
/// An OpenVDB failure.
fn fuse_coarse(sharp: &mut LevelSet, smooth: &LevelSet) -> Result<()> {
    let (voxel, hw) = (sharp.voxel_size(), sharp.half_width());
    // Renormalised on the band the resampling reads (`LevelSet::resample`):
    // the fine band and two coarse voxels' diagonals more.
    let coarse = smooth.voxel_size();
    let reach = (f64::from(hw) * voxel / coarse + 2.0 * 3f64.sqrt()).ceil() as f32 + 1.0;
    let smooth = smooth.rebuild(0.0, reach.min(smooth.half_width()))?;
    let most = (f64::from(smooth.half_width()) - 2.0 * 3f64.sqrt()) * coarse / voxel;
    let fine = smooth.resample(voxel, hw.min(most.floor() as f32))?;
    sharp.csg_union(fine)
}

/// `acc = acc ∪ ls`, starting from nothing.
fn union_into(acc: &mut Option<LevelSet>, ls: LevelSet) -> Result<()> {
    match acc.as_mut() {
        Some(r) => r.csg_union(ls),
        None => {
            *acc = Some(ls);
            Ok(())
        }
    }
}

impl Solid {
    /// A closed mesh that encloses almost nothing (a strip whose hole was
    /// filled: two faces back to back, thinner than half a voxel on
    /// average) has no inside to rasterise: it is a sheet, given the
    /// `shell` thickness like an open part.
    pub fn is_sheet(&self, voxel: f64) -> bool {
        let volume: f64 = self
            .triangles
            .chunks_exact(3)
            .map(|t| {
                let [a, b, c] = [0, 1, 2].map(|k| self.point(t[k]));
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        let area = self.area();
        area > 0.0 && volume.abs() < 0.25 * area * voxel
    }

    /// Point `i`.
    pub fn point(&self, i: u32) -> glam::DVec3 {
        glam::Vec3::from_slice(&self.points[i as usize * 3..]).as_dvec3()
    }

    /// Surface area (mm²).
    pub fn area(&self) -> f64 {
        self.triangles
            .chunks_exact(3)
            .map(|t| {
                let [a, b, c] = [0, 1, 2].map(|k| self.point(t[k]));
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// The solid as a triangle mesh.
    pub fn to_mesh(&self) -> crate::mesh::TriMesh {
        crate::mesh::TriMesh {
            positions: self
                .points
                .chunks_exact(3)
                .map(|q| [q[0], q[1], q[2]])
                .collect(),
            triangles: self
                .triangles
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect(),
        }
    }
}

fn append(dst: &mut Solid, src: &Solid) {
    let base = (dst.points.len() / 3) as u32;
    dst.points.extend_from_slice(&src.points);
    dst.triangles.extend(src.triangles.iter().map(|i| i + base));
}

/// Unions all solids into one level set, reporting into `progress` (OpenVDB's
/// own percentage when combined; copy by copy when per copy).
///
/// # Errors
/// No solids, or an OpenVDB failure.
pub fn union_all(solids: &[Solid], s: &Settings, progress: &Progress) -> Result<LevelSet> {
    if solids.iter().all(|x| x.triangles.is_empty()) {
        return Err(Error::Invalid(
            "nothing to sculpt: no triangles in the chosen parts and times".into(),
        ));
    }
    let mut result: Option<LevelSet> = None;
    match s.strategy {
        Strategy::Winding | Strategy::Combined => {
            let groups = Groups::of(solids, s);
            for r in groups.rounded.values() {
                union_into(&mut result, rounded_level_set(r, s, progress)?)?;
            }
            if !groups.closed.triangles.is_empty() {
                let closed = &groups.closed;
                union_into(&mut result, closed_level_set(closed, s, progress)?)?;
            }
            if !groups.open.triangles.is_empty() {
                union_into(&mut result, shell_level_set(&groups.open, s, progress)?)?;
            }
        }
        Strategy::PerCopy => {
            let copies: Vec<&Solid> = solids.iter().filter(|x| !x.triangles.is_empty()).collect();
            for (k, x) in copies.iter().enumerate() {
                progress.checkpoint()?;
                progress.part(k, copies.len());
                union_into(
                    &mut result,
                    if x.closed && (x.rounding > 0.0 || x.swept) {
                        rounded_level_set(x, s, progress)?
                    } else if x.closed {
                        // Per copy is combined: OpenVDB's `meshToVolume`.
                        closed_level_set(x, s, progress)?
                    } else {
                        shell_level_set(x, s, progress)?
                    },
                )?;
            }
        }
    }
    result.ok_or_else(|| Error::Invalid("nothing to sculpt".into()))
}

/// The solids of a one-pass union ([`Strategy::Winding`] or
/// [`Strategy::Combined`]), appended by how each is rasterised.
#[derive(Default)]
struct Groups {
    /// The closed solids rasterised together, by the strategy's way.
    closed: Solid,
    /// Open parts and sheets, rasterised as shells.
    open: Solid,
    /// The solids rasterised by winding for a rounding (or, combined, a
    /// sweep), one group per rounding.
    rounded: std::collections::BTreeMap<u32, Solid>,
}

impl Groups {
    fn of(solids: &[Solid], s: &Settings) -> Self {
        let mut groups = Self::default();
        // Which of the closed solids the loop tests are sheets (those not
        // rasterised by winding for a rounding or a sweep), in parallel.
        let sheets: Vec<bool> = {
            use rayon::prelude::*;
            solids
                .par_iter()
                .map(|x| x.closed && x.rounding == 0.0 && !x.swept && x.is_sheet(s.voxel))
                .collect()
        };
        for (x, &sheet) in solids.iter().zip(&sheets) {
            let by_winding = x.closed && (x.rounding > 0.0 || x.swept);
            if by_winding && x.rounding == 0.0 && s.strategy == Strategy::Winding {
                append(&mut groups.closed, x);
                continue;
            }
            if by_winding {
                let group = groups.rounded.entry(x.rounding.to_bits()).or_insert(Solid {
                    closed: true,
                    rounding: x.rounding,
                    ..Solid::default()
                });
                append(group, x);
                continue;
            }
            let solid = x.closed && !sheet;
            append(
                if solid {
                    &mut groups.closed
                } else {
                    &mut groups.open
                },
                x,
            );
        }
        groups
    }
}

/// Closed solids in one pass: by winding number for [`Strategy::Winding`],
/// else by OpenVDB's `meshToVolume`.
fn closed_level_set(x: &Solid, s: &Settings, progress: &Progress) -> Result<LevelSet> {
    let (points, triangles) = (&x.points, &x.triangles);
    if s.strategy == Strategy::Winding {
        crate::raster::solids::level_set(points, triangles, s.voxel, s.half_width, 0.0, progress)
    } else {
        LevelSet::from_mesh(points, triangles, s.voxel, s.half_width, progress)
    }
}

/// Open parts (or sheets) as shells of thickness [`Settings::shell`], and
/// at least two voxels, by OpenVDB.
fn shell_level_set(x: &Solid, s: &Settings, progress: &Progress) -> Result<LevelSet> {
    let radius = (s.shell * 0.5).max(s.voxel as f32);
    LevelSet::shell_from_mesh(
        &x.points,
        &x.triangles,
        s.voxel,
        s.half_width,
        radius,
        progress,
    )
}

/// A closed solid (or several appended, sharing one rounding) dilated by
/// its [`Solid::rounding`], by winding number.
fn rounded_level_set(x: &Solid, s: &Settings, progress: &Progress) -> Result<LevelSet> {
    crate::raster::solids::level_set(
        &x.points,
        &x.triangles,
        s.voxel,
        s.half_width,
        x.rounding.into(),
        progress,
    )
}

/// Estimated narrow-band voxels for rasterising `solids`: surface area over
/// voxel area, times the band's thickness in voxels (both sides), plus 20%.
pub fn estimate_voxels(solids: &[Solid], s: &Settings) -> u64 {
    let area = solids.iter().map(Solid::area).sum();
    band_voxels(area, solids, s)
}

/// Band voxels for a surface of `area` mm² (see [`estimate_voxels`]), and
/// never more than the voxels of the solids' box with the band around it
/// (a band cannot hold more voxels than there are).
fn band_voxels(area: f64, solids: &[Solid], s: &Settings) -> u64 {
    by_area(area, solids, s).min(box_voxels(solids, s))
}

/// The voxels of the box around all solids, widened by the band, the
/// shells' thickness and the largest rounding.
fn box_voxels(solids: &[Solid], s: &Settings) -> u64 {
    let (lo, hi) = bounds(solids);
    if lo[0] > hi[0] {
        return 0;
    }
    let rounding = solids.iter().map(|x| x.rounding).fold(0.0f32, f32::max);
    let pad = f64::from(s.half_width) + f64::from(s.shell.max(rounding)) / s.voxel + 2.0;
    (0..3)
        .map(|k| (f64::from(hi[k] - lo[k]) / s.voxel + 2.0 * pad + 1.0).ceil())
        .product::<f64>()
        .min(u64::MAX as f64) as u64
}

fn by_area(area: f64, solids: &[Solid], s: &Settings) -> u64 {
    let band = 2.0 * f64::from(s.half_width)
        + if solids.iter().any(|x| !x.closed) {
            f64::from(s.shell) / s.voxel
        } else {
            0.0
        };
    (area / (s.voxel * s.voxel) * band * 1.2) as u64
}

/// Which copy of a sequence stays whole in surface differentiation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KeepWhole {
    /// The first copy stays whole; each later copy has the one before it cut out.
    #[default]
    First,
    /// The last copy stays whole; each earlier copy has the one after it cut out.
    Last,
}

/// Surface differentiation settings.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Differentiate {
    /// Direction.
    pub keep_whole: KeepWhole,
    /// The cutter is the neighbouring copy dilated by this many millimetres,
    /// so the negative-space lines survive printing as real gaps.
    pub gap: f32,
}

/// Narrow-band half width (voxels) the cutters need for a dilation of `gap`.
///
/// # Errors
/// A gap so wide for the voxel size that the band would pass 64 voxels.
pub fn cutter_half_width(d: &Differentiate, s: &Settings) -> Result<f32> {
    crate::sculpt::schema::check("gap", d.gap)?;
    vdb::widened_half_width(s.half_width, d.gap, s.voxel, "gap")
}

/// Surface differentiation: in every sequence (copies in time order, each
/// copy a list of solids), each copy minus its predecessor dilated by `gap`
/// (or successor, for [`KeepWhole::Last`]); the pieces and the whole copy are
/// unioned. Without a gap the pieces tile the union of the copies exactly;
/// with one, a gap-wide slit repeats each copy's form inside the next.
///
/// # Errors
/// An empty sequence list, a gap too wide for the band, or an OpenVDB failure.
pub fn differentiate(
    solids: &[Solid],
    sequences: &[Vec<Vec<usize>>],
    d: &Differentiate,
    s: &Settings,
    progress: &Progress,
) -> Result<LevelSet> {
    let wide = Settings {
        half_width: cutter_half_width(d, s)?,
        strategy: s.strategy.one_pass(),
        ..*s
    };
    let mut result: Option<LevelSet> = None;
    let total: usize = sequences.iter().flatten().filter(|c| !c.is_empty()).count();
    let mut done = 0;
    for seq in sequences {
        let mut order: Vec<&Vec<usize>> = seq.iter().filter(|c| !c.is_empty()).collect();
        if d.keep_whole == KeepWhole::Last {
            order.reverse();
        }
        let mut prev: Option<LevelSet> = None;
        for copy in order {
            let members: Vec<Solid> = copy.iter().map(|&i| solids[i].clone()).collect();
            progress.checkpoint()?;
            progress.part(done, total);
            done += 1;
            let current = union_all(&members, &wide, progress)?;
            match prev.take() {
                None => union_into(&mut result, current.try_clone()?)?,
                Some(mut cutter) => {
                    if d.gap > 0.0 {
                        cutter.dilate(d.gap)?;
                    }
                    let mut piece = current.try_clone()?;
                    piece.csg_difference(cutter)?;
                    union_into(&mut result, piece)?;
                }
            }
            prev = Some(current);
        }
    }
    result.ok_or_else(|| Error::Invalid("nothing to differentiate".into()))
}

/// Smooth union of groups of solids: each group is rasterised (its members
/// unioned sharply), and the groups are fused one after another with a
/// fillet of `radius` by [`smooth_union_into`], on the band
/// [`vdb::fillet_band`] gives, computed once from the radius. At the
/// sculpture's voxel, the groups are rasterised on that band and the
/// result renormalised to a signed distance; past it, the groups are
/// rasterised and fused on the coarser grid and the result fused with the
/// sharp union of every solid at the sculpture's voxel (`fuse_coarse`).
///
/// # Errors
/// No solids, or an OpenVDB failure.
pub fn union_smooth(
    solids: &[Solid],
    groups: &[Vec<usize>],
    radius: f32,
    s: &Settings,
    progress: &Progress,
) -> Result<LevelSet> {
    let band = vdb::fillet_band(radius, s.voxel);
    let direct = band.at(s.voxel);
    let wide = Settings {
        voxel: band.voxel,
        half_width: if direct {
            band.half_width.max(s.half_width)
        } else {
            band.half_width
        },
        // OpenVDB's distances hold far from the surface, where a fillet
        // reads them; the winding rasteriser's are exact near it only.
        strategy: Strategy::Combined,
        ..*s
    };
    let mut acc: Option<LevelSet> = None;
    let groups: Vec<&Vec<usize>> = groups.iter().filter(|g| !g.is_empty()).collect();
    for (k, g) in groups.iter().enumerate() {
        let members: Vec<Solid> = g.iter().map(|&i| solids[i].clone()).collect();
        progress.checkpoint()?;
        progress.part(k, groups.len());
        let ls = union_all(&members, &wide, progress)?;
        match acc.as_mut() {
            None => acc = Some(ls),
            Some(a) => smooth_union_into(a, &ls, radius)?,
        }
    }
    let smooth = acc.ok_or_else(|| Error::Invalid("nothing to sculpt".into()))?;
    if direct {
        return smooth.rebuild(0.0, s.half_width);
    }
    let mut sharp = union_all(solids, s, progress)?;
    fuse_coarse(&mut sharp, &smooth)?;
    Ok(sharp)
}
