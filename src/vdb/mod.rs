//! Safe narrow-band level sets over OpenVDB.
//!
//! [`LevelSet`] owns one `openvdb::FloatGrid` of class LEVEL_SET: signed
//! distance in world units (here millimetres), negative inside, stored only in
//! a narrow band of `half_width` voxels on each side of the surface.
//!
//! Guarantees: every constructor checks its input in Rust first (finite
//! coordinates, indices in range, a positive voxel size), because OpenVDB
//! segfaults on an out-of-range index and silently accepts NaN; every OpenVDB
//! exception comes back as [`Error::Vdb`]. OpenVDB runs its own TBB threads:
//! do not call these from many rayon threads at once expecting a speed-up.

mod ffi;

use crate::error::{Error, Result, Rule};
use crate::progress::Progress;
use ffi::bridge;
/// Draco's decoder, for `scene::compressed` (the bridge is one for all C++).
pub(crate) use ffi::bridge::{DracoRequest, decode_draco};

/// Default narrow-band half width in voxels (OpenVDB's `LEVEL_SET_HALF_WIDTH`).
pub const DEFAULT_HALF_WIDTH: f32 = 3.0;

/// The widest narrow band (half width, voxels) any operation may ask for.
pub const MAX_HALF_WIDTH: f32 = 64.0;

/// The one band-widening rule: the half width (voxels) a band of
/// `half_width` needs to hold distances out to `radius` mm at `voxel` mm
/// (`half_width + ceil(radius / voxel) + 1`), refused past
/// [`MAX_HALF_WIDTH`]. `setting` is the recipe key of the radius.
///
/// # Errors
/// [`Error::Setting`] with [`Rule::BandTooWide`] for `setting`: the radius
/// in voxels and the most voxels a band can hold.
pub fn widened_half_width(
    half_width: f32,
    radius: f32,
    voxel: f64,
    setting: &'static str,
) -> Result<f32> {
    let voxels = (f64::from(radius) / voxel).ceil() as f32;
    let hw = half_width + voxels + 1.0;
    if hw > MAX_HALF_WIDTH {
        let most = MAX_HALF_WIDTH - half_width - 1.0;
        return Err(Error::setting(
            setting,
            Rule::BandTooWide {
                voxels: f64::from(voxels),
                voxel,
                most: f64::from(most),
            },
            radius,
        ));
    }
    Ok(hw)
}

/// The widest band (half width, voxels) a fillet is computed on: past it,
/// the fillet is computed on a coarser grid (see [`fillet_band`]).
pub const FILLET_HALF_WIDTH: f32 = 12.0;

/// Where a fillet of some radius is computed: the voxel edge (mm) of its
/// grid and the band (half width, voxels) its distances need there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilletBand {
    /// Voxel edge (mm): the sculpture's, or a coarser one.
    pub voxel: f64,
    /// Half width (voxels) at that voxel.
    pub half_width: f32,
}

impl FilletBand {
    /// Whether the fillet is computed at `voxel` itself.
    pub fn at(&self, voxel: f64) -> bool {
        self.voxel == voxel
    }
}

/// The band a fillet of `radius` mm needs at `voxel` mm, computed once from
/// the radius (never from a band already widened): the band-widening rule
/// ([`widened_half_width`]) from [`DEFAULT_HALF_WIDTH`], which holds
/// distances out to the radius and four voxels more (the polynomial smooth
/// minimum reads distances out to 1.25 times the radius where it fills, a
/// quarter of the radius past the sharp union). When that is wider than
/// [`FILLET_HALF_WIDTH`] (a radius past 8 voxels), the fillet is computed
/// on a grid whose voxel is the radius over 8 (the band is then exactly
/// [`FILLET_HALF_WIDTH`]), whatever the radius: the cost of a fillet does
/// not grow with its radius, and no radius is too wide for a band.
pub fn fillet_band(radius: f32, voxel: f64) -> FilletBand {
    let across = f64::from(FILLET_HALF_WIDTH - DEFAULT_HALF_WIDTH - 1.0);
    // A coarse grid's own radius is `across` voxels, give or take rounding.
    if f64::from(radius) / voxel <= across * (1.0 + 1e-6) {
        let half_width = widened_half_width(DEFAULT_HALF_WIDTH, radius, voxel, "blend")
            .map_or(FILLET_HALF_WIDTH, |h| h.min(FILLET_HALF_WIDTH));
        return FilletBand { voxel, half_width };
    }
    FilletBand {
        voxel: f64::from(radius) / across,
        half_width: FILLET_HALF_WIDTH,
    }
}

/// A sparse narrow-band signed-distance grid.
pub struct LevelSet {
    grid: cxx::UniquePtr<bridge::Grid>,
}

/// Triangles as extracted from a level set: flat xyz points and index triples.
#[derive(Debug, Clone, Default)]
pub struct RawMesh {
    /// x, y, z per point.
    pub points: Vec<f32>,
    /// Three point indices per triangle.
    pub triangles: Vec<u32>,
    /// Four point indices per quad.
    pub quads: Vec<u32>,
}

/// Leaf nodes of a level set's tree, flat (see [`LevelSet::leaves`] and
/// [`LevelSet::from_leaves`]): leaf `k` has its origin (a multiple of 8 on
/// each axis) at `origins[k]`, its 512 values at `values[512 k..512 (k + 1)]`,
/// x-major (`x * 64 + y * 8 + z`), and its active voxels as the bits of
/// `active[8 k..8 (k + 1)]` (voxel `n` is bit `n % 64` of word `n / 64`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Leaves {
    /// Index coordinates of each leaf's voxel (0, 0, 0).
    pub origins: Vec<[i32; 3]>,
    /// 512 values a leaf.
    pub values: Vec<f32>,
    /// 8 words of active bits a leaf.
    pub active: Vec<u64>,
}

impl Leaves {
    /// Values a leaf holds.
    pub const SIZE: usize = 512;

    /// Leaves held.
    pub fn len(&self) -> usize {
        self.origins.len()
    }

    /// Whether no leaf is held.
    pub fn is_empty(&self) -> bool {
        self.origins.is_empty()
    }

    /// Adds a leaf at `origin`, every value `fill` and none active, and
    /// returns its number.
    pub fn push(&mut self, origin: [i32; 3], fill: f32) -> usize {
        self.origins.push(origin);
        self.values.resize(self.values.len() + Self::SIZE, fill);
        self.active.resize(self.active.len() + Self::SIZE / 64, 0);
        self.origins.len() - 1
    }

    /// Sets voxel `n` (x-major offset) of leaf `k` to `value`, active.
    pub fn set_on(&mut self, k: usize, n: usize, value: f32) {
        self.values[k * Self::SIZE + n] = value;
        self.active[k * Self::SIZE / 64 + n / 64] |= 1 << (n % 64);
    }

    /// The 512 values of leaf `k`.
    pub fn values_of(&self, k: usize) -> &[f32] {
        &self.values[k * Self::SIZE..(k + 1) * Self::SIZE]
    }

    /// Whether the arrays agree in length and every origin is a leaf's.
    pub(crate) fn well_formed(&self) -> bool {
        let n = self.origins.len();
        self.values.len() == n * Self::SIZE
            && self.active.len() == n * Self::SIZE / 64
            && self
                .origins
                .iter()
                .all(|o| o.iter().all(|c| c.rem_euclid(8) == 0))
    }
}

fn check_mesh(points: &[f32], triangles: &[u32], voxel_size: f64) -> Result<()> {
    if !(voxel_size.is_finite() && voxel_size > 0.0) {
        return Err(Error::Invalid(format!(
            "voxel size must be a positive number, got {voxel_size}"
        )));
    }
    if !points.len().is_multiple_of(3) || !triangles.len().is_multiple_of(3) {
        return Err(Error::Invalid(format!(
            "mesh arrays must be triples: {} point floats, {} triangle indices",
            points.len(),
            triangles.len()
        )));
    }
    if let Some(i) = points.iter().position(|v| !v.is_finite()) {
        return Err(Error::Invalid(format!(
            "point {} has a non-finite coordinate ({})",
            i / 3,
            points[i]
        )));
    }
    let n = (points.len() / 3) as u64;
    if let Some(&bad) = triangles.iter().find(|&&i| u64::from(i) >= n) {
        return Err(Error::Invalid(format!(
            "triangle index {bad} out of range for {n} points"
        )));
    }
    Ok(())
}

impl LevelSet {
    /// Rasterises a closed triangle mesh (world coordinates) into a level
    /// set, reporting OpenVDB's progress into the current part of
    /// `progress`'s stage.
    ///
    /// Overlapping closed shells give their union. The sign is only correct for
    /// closed surfaces: close or thicken open ones first (see `scene::repair`).
    ///
    /// # Errors
    /// Invalid input (non-finite point, index out of range, bad voxel size),
    /// cancellation, or an OpenVDB exception.
    pub fn from_mesh(
        points: &[f32],
        triangles: &[u32],
        voxel_size: f64,
        half_width: f32,
        progress: &Progress,
    ) -> Result<Self> {
        check_mesh(points, triangles, voxel_size)?;
        check_half_width(half_width)?;
        let grid = bridge::mesh_to_level_set(points, triangles, voxel_size, half_width, progress)?;
        progress.checkpoint()?;
        Ok(Self { grid })
    }

    /// Rasterises the surface thickened by `radius` on both sides: a closed
    /// solid shell around any triangle soup, open or not; reports into
    /// `progress`.
    ///
    /// # Errors
    /// As [`LevelSet::from_mesh`]; `radius` must be positive.
    pub fn shell_from_mesh(
        points: &[f32],
        triangles: &[u32],
        voxel_size: f64,
        half_width: f32,
        radius: f32,
        progress: &Progress,
    ) -> Result<Self> {
        check_mesh(points, triangles, voxel_size)?;
        check_half_width(half_width)?;
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Error::Invalid(format!(
                "shell radius must be positive, got {radius}"
            )));
        }
        let grid =
            bridge::mesh_to_shell(points, triangles, voxel_size, half_width, radius, progress)?;
        progress.checkpoint()?;
        Ok(Self { grid })
    }

    /// A deep copy of the grid.
    ///
    /// # Errors
    /// An OpenVDB exception (out of memory).
    pub fn try_clone(&self) -> Result<Self> {
        Ok(Self {
            grid: bridge::deep_copy(&self.grid)?,
        })
    }

    fn check_compatible(&self, other: &LevelSet) -> Result<()> {
        let (a, b) = (self.voxel_size(), other.voxel_size());
        if (a - b).abs() > 1e-12 * a.max(b) {
            return Err(Error::Invalid(format!(
                "level sets have different voxel sizes ({a} and {b})"
            )));
        }
        Ok(())
    }

    /// Moves the surface outward by `amount` (inward when negative): the
    /// level set of the solid dilated by `amount`. Exact outside the solid;
    /// needs a narrow band wider than `|amount|` plus a voxel.
    ///
    /// # Errors
    /// `amount` not finite or wider than the band.
    pub fn dilate(&mut self, amount: f32) -> Result<()> {
        let band = self.half_width() * self.voxel_size() as f32;
        if !amount.is_finite() || amount.abs() >= band - self.voxel_size() as f32 {
            return Err(Error::Invalid(format!(
                "cannot dilate by {amount}: the narrow band is only {band} wide"
            )));
        }
        bridge::offset_level_set(self.grid.pin_mut(), amount)?;
        Ok(())
    }

    /// Index coordinates (i, j, k) of every active voxel, the active set first
    /// dilated by `dilation` voxels (face and edge neighbours).
    ///
    /// # Errors
    /// A dilation outside 0..=16, or an OpenVDB exception (out of memory).
    pub fn active_voxels(&self, dilation: i32) -> Result<Vec<[i32; 3]>> {
        if !(0..=16).contains(&dilation) {
            return Err(Error::Invalid(format!(
                "dilation must be 0..=16 voxels, got {dilation}"
            )));
        }
        let mut flat = Vec::new();
        bridge::active_voxels(&self.grid, dilation, &mut flat)?;
        Ok(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    }

    /// Advects the level set for `dt` through a velocity field given at voxels
    /// (world units per unit time; zero elsewhere, trilinear between), in one
    /// semi-Lagrangian step of OpenVDB's `VolumeAdvection` (stable at any
    /// step; the band is widened by the distance moved), then one
    /// `LevelSetTracker` renormalisation pass and the band trimmed to its
    /// width. Keep `dt` to a move of two voxels or so: the field is sampled
    /// where each voxel ends, not along the way.
    ///
    /// # Errors
    /// Mismatched lengths, non-finite velocities, or an OpenVDB exception.
    pub fn advect(&mut self, voxels: &[[i32; 3]], velocity: &[[f32; 3]], dt: f64) -> Result<()> {
        if voxels.len() != velocity.len() {
            return Err(Error::Invalid(format!(
                "{} voxels but {} velocities",
                voxels.len(),
                velocity.len()
            )));
        }
        if !dt.is_finite() || velocity.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::Invalid(
                "advection needs finite velocities and time step".into(),
            ));
        }
        let ijk: Vec<i32> = voxels.iter().flatten().copied().collect();
        let vel: Vec<f32> = velocity.iter().flatten().copied().collect();
        bridge::advect(self.grid.pin_mut(), &ijk, &vel, dt)?;
        Ok(())
    }

    /// Makes the values near the zero crossing a signed distance again in
    /// the cubes given: trims the band to its width (voxels past it
    /// inactive, ± the background), runs `passes` first-order
    /// renormalisation passes of OpenVDB's `LevelSetTracker` (each moving
    /// information about a voxel) over the active voxels of the cubes of
    /// `cell` voxels whose low corners are `corners` (every other voxel
    /// keeps its value), then trims and prunes again. The zero crossing
    /// stays where it is, within a fraction of a voxel.
    ///
    /// # Errors
    /// `passes` outside 1..=16, a `cell` under one voxel, or an OpenVDB
    /// exception.
    pub fn renormalise(&mut self, passes: i32, corners: &[[i32; 3]], cell: i32) -> Result<()> {
        if !(1..=16).contains(&passes) || cell < 1 {
            return Err(Error::Invalid(format!(
                "renormalisation needs 1..=16 passes and cubes of a voxel or more, got {passes} and {cell}"
            )));
        }
        let flat: Vec<i32> = corners.iter().flatten().copied().collect();
        bridge::renormalise(self.grid.pin_mut(), passes, &flat, cell)?;
        Ok(())
    }

    /// Writes the level set to a `.vdb` with a band of at least
    /// [`DEFAULT_HALF_WIDTH`] voxels, what tools reading it expect: one
    /// rasterised narrower (for meshing only, see
    /// [`crate::sculpt::Settings::compose_half_width`]) is rebuilt to it
    /// first ([`LevelSet::rebuild`]).
    ///
    /// # Errors
    /// As [`LevelSet::rebuild`] and [`LevelSet::write_vdb`].
    pub fn write_vdb_full_band(&self, path: &std::path::Path, name: &str) -> Result<()> {
        if self.half_width() < DEFAULT_HALF_WIDTH {
            self.rebuild(0.0, DEFAULT_HALF_WIDTH)?.write_vdb(path, name)
        } else {
            self.write_vdb(path, name)
        }
    }

    /// A fresh narrow band whose zero crossing is this grid's `isovalue`
    /// crossing (OpenVDB `levelSetRebuild`): renormalises to a true signed
    /// distance, or offsets (negative isovalue erodes, positive dilates).
    ///
    /// # Errors
    /// Non-finite values, or an OpenVDB exception.
    pub fn rebuild(&self, isovalue: f32, half_width: f32) -> Result<Self> {
        check_half_width(half_width)?;
        if !isovalue.is_finite() {
            return Err(Error::Invalid(format!(
                "isovalue must be finite, got {isovalue}"
            )));
        }
        Ok(Self {
            grid: bridge::rebuild(&self.grid, isovalue, half_width)?,
        })
    }

    /// The same surface on a grid of voxel `voxel` (usually coarser) with a
    /// band of `half_width` voxels there (OpenVDB `levelSetRebuild` onto
    /// the new transform: the zero crossing meshed, the mesh rasterised).
    ///
    /// # Errors
    /// A bad voxel size or half width, or an OpenVDB exception.
    pub fn rebuild_at(&self, voxel: f64, half_width: f32) -> Result<Self> {
        check_mesh(&[], &[], voxel)?;
        check_half_width(half_width)?;
        Ok(Self {
            grid: bridge::rebuild_at(&self.grid, voxel, half_width)?,
        })
    }

    /// This level set on a grid of voxel `voxel` (finer than this one's)
    /// with a band of `half_width` voxels: each voxel of the new band takes
    /// the quadratic B-spline of this grid's 27 distances around its
    /// centre (continuous with its gradient, exact for a plane), so a
    /// surface smooth at this grid's scale stays smooth, neither faceted
    /// nor creased at its cells. The rest is filled by sign. This band must
    /// reach past the new one by two of its own voxels' diagonals (so every
    /// sample reads distances, not the background).
    ///
    /// # Errors
    /// A bad voxel size or half width, a band too narrow for the new one,
    /// or an OpenVDB exception.
    pub fn resample(&self, voxel: f64, half_width: f32) -> Result<Self> {
        check_mesh(&[], &[], voxel)?;
        check_half_width(half_width)?;
        let own = self.voxel_size();
        let need = f64::from(half_width) * voxel + 2.0 * 3f64.sqrt() * own;
        if voxel > own || need > f64::from(self.half_width()) * own {
            return Err(Error::Invalid(format!(
                "cannot resample a band of {} voxels of {own} mm to {half_width} voxels of \
                 {voxel} mm",
                self.half_width()
            )));
        }
        Ok(Self {
            grid: bridge::resample_level_set(&self.grid, voxel, half_width)?,
        })
    }

    /// `self = smooth_min(self, other)` with blend radius `radius` (world
    /// units; 0 is the sharp union). Both bands must be at least `radius` wide
    /// for the fillet to be complete; the result is not a signed distance
    /// inside the fillet: [`LevelSet::rebuild`] it at 0 to renormalise.
    ///
    /// # Errors
    /// Different voxel sizes, a negative radius, or an OpenVDB exception.
    pub fn smooth_union(&mut self, other: &LevelSet, radius: f32) -> Result<()> {
        self.check_compatible(other)?;
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(Error::Invalid(format!(
                "blend radius must be zero or positive, got {radius}"
            )));
        }
        bridge::smooth_union(self.grid.pin_mut(), &other.grid, radius)?;
        Ok(())
    }

    /// Trilinear samples of the signed distance at world points (the band's
    /// background value, with the right sign, outside it).
    ///
    /// # Errors
    /// Non-finite points, or an OpenVDB exception.
    pub fn sample(&self, points: &[[f32; 3]]) -> Result<Vec<f32>> {
        if points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::Invalid("sample points must be finite".into()));
        }
        let flat: Vec<f32> = points.iter().flatten().copied().collect();
        let mut out = Vec::new();
        bridge::sample_world(&self.grid, &flat, &mut out)?;
        Ok(out)
    }

    /// A level set of the union of spheres (OpenVDB `ParticlesToLevelSet`).
    ///
    /// # Errors
    /// Mismatched lengths, non-finite or non-positive values, or an OpenVDB exception.
    pub fn from_spheres(
        centres: &[[f32; 3]],
        radii: &[f32],
        voxel_size: f64,
        half_width: f32,
    ) -> Result<Self> {
        check_half_width(half_width)?;
        if centres.len() != radii.len() || centres.is_empty() {
            return Err(Error::Invalid(format!(
                "{} sphere centres for {} radii",
                centres.len(),
                radii.len()
            )));
        }
        if centres.iter().flatten().any(|v| !v.is_finite())
            || radii.iter().any(|r| !(r.is_finite() && *r > 0.0))
        {
            return Err(Error::Invalid(
                "sphere centres must be finite and radii positive".into(),
            ));
        }
        if !(voxel_size.is_finite() && voxel_size > 0.0) {
            return Err(Error::Invalid(format!(
                "voxel size must be positive, got {voxel_size}"
            )));
        }
        let flat: Vec<f32> = centres.iter().flatten().copied().collect();
        Ok(Self {
            grid: bridge::spheres_to_level_set(&flat, radii, voxel_size, half_width)?,
        })
    }

    /// `self = self ∪ other` (OpenVDB `csgUnion`); `other` is consumed.
    ///
    /// # Errors
    /// Different voxel sizes, or an OpenVDB exception.
    pub fn csg_union(&mut self, mut other: LevelSet) -> Result<()> {
        self.check_compatible(&other)?;
        bridge::csg_union(self.grid.pin_mut(), other.grid.pin_mut())?;
        Ok(())
    }

    /// `self = self − other` (OpenVDB `csgDifference`); `other` is consumed.
    ///
    /// # Errors
    /// Different voxel sizes, or an OpenVDB exception.
    pub fn csg_difference(&mut self, mut other: LevelSet) -> Result<()> {
        self.check_compatible(&other)?;
        bridge::csg_difference(self.grid.pin_mut(), other.grid.pin_mut())?;
        Ok(())
    }

    /// `self = self ∩ other` (OpenVDB `csgIntersection`); `other` is consumed.
    ///
    /// # Errors
    /// Different voxel sizes, or an OpenVDB exception.
    pub fn csg_intersection(&mut self, mut other: LevelSet) -> Result<()> {
        self.check_compatible(&other)?;
        bridge::csg_intersection(self.grid.pin_mut(), other.grid.pin_mut())?;
        Ok(())
    }

    /// Edge length of one voxel, in world units.
    pub fn voxel_size(&self) -> f64 {
        bridge::voxel_size(&self.grid)
    }

    /// Narrow-band half width in voxels.
    pub fn half_width(&self) -> f32 {
        bridge::half_width(&self.grid)
    }

    /// Number of active (narrow-band) voxels.
    pub fn active_voxel_count(&self) -> u64 {
        bridge::active_voxel_count(&self.grid)
    }

    /// Bytes the grid occupies in memory.
    pub fn memory_usage(&self) -> u64 {
        bridge::memory_usage(&self.grid)
    }

    /// Enclosed volume (OpenVDB `levelSetVolume`), world units cubed.
    ///
    /// # Errors
    /// An OpenVDB exception.
    pub fn volume(&self) -> Result<f64> {
        Ok(bridge::level_set_volume(&self.grid)?)
    }

    /// Surface area (OpenVDB `levelSetArea`), world units squared.
    ///
    /// # Errors
    /// An OpenVDB exception.
    pub fn area(&self) -> Result<f64> {
        Ok(bridge::level_set_area(&self.grid)?)
    }

    /// Extracts the zero crossing (OpenVDB `volumeToMesh`, every voxel's
    /// polygon kept: adaptivity 0; the one reduced-mesh path is
    /// `mesh::simplify`).
    ///
    /// OpenVDB's polygons wind inward; this returns them as OpenVDB made them.
    /// Use [`crate::mesh::TriMesh::from_level_set`] for outward triangles.
    ///
    /// # Errors
    /// An OpenVDB exception.
    pub fn to_raw_mesh(&self) -> Result<RawMesh> {
        let mut m = RawMesh::default();
        bridge::volume_to_mesh(
            &self.grid,
            0.0,
            0.0,
            &mut m.points,
            &mut m.triangles,
            &mut m.quads,
        )?;
        Ok(m)
    }

    /// Every leaf node of the tree (see [`Leaves`]), active values or not:
    /// inactive leaf values of a level set are ±background, with the sign
    /// of the side they are on. Copied in parallel, in the tree's order.
    ///
    /// # Errors
    /// An OpenVDB exception.
    pub fn leaves(&self) -> Result<Leaves> {
        let n = bridge::leaf_count(&self.grid);
        let mut flat = vec![0i32; n * 3];
        let mut leaves = Leaves {
            origins: Vec::new(),
            values: vec![0.0; n * Leaves::SIZE],
            active: vec![0; n * Leaves::SIZE / 64],
        };
        bridge::copy_leaves(
            &self.grid,
            &mut flat,
            &mut leaves.values,
            &mut leaves.active,
        )?;
        leaves.origins = flat.chunks_exact(3).map(|o| [o[0], o[1], o[2]]).collect();
        Ok(leaves)
    }

    /// Whether the tree's value at each voxel is negative (inside). Meant for
    /// voxels in tiles or the background, where one query stands for a block.
    ///
    /// # Errors
    /// An OpenVDB exception.
    pub fn inside_at(&self, voxels: &[[i32; 3]]) -> Result<Vec<bool>> {
        let flat: Vec<i32> = voxels.iter().flatten().copied().collect();
        let mut out = Vec::new();
        bridge::inside_at(&self.grid, &flat, &mut out)?;
        Ok(out.into_iter().map(|b| b != 0).collect())
    }

    /// Writes `tiles` first, each an 8³ block (by its origin, a multiple of
    /// 8) set whole to one inactive value (a tile where a leaf was), then
    /// voxel values (in order: a later write to the same voxel wins), each
    /// made active or inactive as asked, then prunes the tree
    /// (`pruneLevelSet`: leaves left with only inactive values become tiles).
    ///
    /// # Errors
    /// A non-finite value, a tile origin not on a block, or an OpenVDB
    /// exception.
    pub fn set_values(
        &mut self,
        tiles: &[([i32; 3], f32)],
        voxels: &[([i32; 3], f32, bool)],
    ) -> Result<()> {
        let mut given = voxels
            .iter()
            .map(|c| (c.0, c.1))
            .chain(tiles.iter().copied());
        if let Some((ijk, v)) = given.find(|c| !c.1.is_finite()) {
            return Err(Error::Invalid(format!(
                "voxel {ijk:?}: value {v} is not finite"
            )));
        }
        if let Some((o, _)) = tiles.iter().find(|t| t.0.iter().any(|c| c & 7 != 0)) {
            return Err(Error::Invalid(format!(
                "tile origin {o:?} is not on a block"
            )));
        }
        let ijk: Vec<i32> = voxels.iter().flat_map(|c| c.0).collect();
        let values: Vec<f32> = voxels.iter().map(|c| c.1).collect();
        let active: Vec<u8> = voxels.iter().map(|c| u8::from(c.2)).collect();
        let origins: Vec<i32> = tiles.iter().flat_map(|t| t.0).collect();
        let fills: Vec<f32> = tiles.iter().map(|t| t.1).collect();
        let grid = self.grid.pin_mut();
        bridge::set_values(grid, &origins, &fills, &ijk, &values, &active)?;
        Ok(())
    }

    /// Writes the grid as a `.vdb` file at `path` (not atomically: see
    /// `crate::export` for the atomic writer).
    ///
    /// # Errors
    /// A non-UTF-8 path or an OpenVDB I/O exception.
    pub fn write_vdb(&self, path: &std::path::Path, name: &str) -> Result<()> {
        let p = path
            .to_str()
            .ok_or_else(|| Error::Invalid(format!("path is not UTF-8: {}", path.display())))?;
        bridge::write_vdb(&self.grid, p, name)?;
        Ok(())
    }
}

impl LevelSet {
    /// A level set from its narrow band, given as leaves (`parts` together
    /// hold each leaf once): the active voxels' signed distances (world
    /// units, under `half_width` voxels); whatever the inactive values
    /// passed, they become the background. The band must enclose every
    /// inside region; the rest is filled by sign (OpenVDB's
    /// `signedFloodFill`). The leaves are made in parallel and linked into
    /// the tree, not set voxel by voxel.
    ///
    /// # Errors
    /// A bad voxel size or half width, malformed leaves or a non-finite
    /// value, two leaves at one origin, or an OpenVDB exception.
    pub fn from_leaves(parts: &[Leaves], voxel: f64, half_width: f32) -> Result<Self> {
        use rayon::prelude::*;
        check_mesh(&[], &[], voxel)?;
        check_half_width(half_width)?;
        if parts.iter().any(|p| !p.well_formed()) {
            return Err(Error::Invalid(
                "leaves need 512 values and 8 mask words each, at multiples of 8".into(),
            ));
        }
        if parts
            .iter()
            .any(|p| p.values.par_iter().any(|v| !v.is_finite()))
        {
            return Err(Error::Invalid("a band needs finite values".into()));
        }
        let mut grid = bridge::empty_level_set(voxel, half_width)?;
        for p in parts {
            let flat: Vec<i32> = p.origins.iter().flatten().copied().collect();
            bridge::add_leaves(grid.pin_mut(), &flat, &p.values, &p.active)?;
        }
        bridge::seal_band(grid.pin_mut())?;
        Ok(Self { grid })
    }
}

fn check_half_width(half_width: f32) -> Result<()> {
    if !(half_width.is_finite() && (1.0..=64.0).contains(&half_width)) {
        return Err(Error::Invalid(format!(
            "narrow-band half width must be in 1..=64 voxels, got {half_width}"
        )));
    }
    Ok(())
}

impl LevelSet {
    /// Reads the first float level set of a `.vdb` file.
    ///
    /// # Errors
    /// A non-UTF-8 path, an unreadable file, or no level set in it.
    pub fn read_vdb(path: &std::path::Path) -> Result<Self> {
        let p = path
            .to_str()
            .ok_or_else(|| Error::Invalid(format!("path is not UTF-8: {}", path.display())))?;
        if !path.is_file() {
            return Err(Error::Invalid(format!("{}: no such file", path.display())));
        }
        Ok(Self {
            grid: bridge::read_vdb(p)?,
        })
    }
}

/// The OpenVDB library version futurist is linked against.
pub fn openvdb_version() -> String {
    bridge::openvdb_version()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cube of side `n` voxels at the origin as a band of leaves: the
    /// voxels within 2 of its faces, their distances (voxels) to its faces.
    fn cube_band(n: i32, voxel: f64) -> Leaves {
        let mut leaves = Leaves::default();
        let mut slot = std::collections::HashMap::new();
        for x in -3..n + 3 {
            for y in -3..n + 3 {
                for z in -3..n + 3 {
                    let d = [x, y, z]
                        .map(|c| (-c).max(c - (n - 1)) as f32 - 0.5)
                        .into_iter()
                        .fold(f32::MIN, f32::max);
                    if d.abs() >= 2.0 {
                        continue;
                    }
                    let o = [x, y, z].map(|c| c.div_euclid(8) * 8);
                    let k = *slot.entry(o).or_insert_with(|| leaves.push(o, 0.0));
                    let l = [x, y, z].map(|c| c.rem_euclid(8) as usize);
                    leaves.set_on(k, (l[0] << 6) | (l[1] << 3) | l[2], d * voxel as f32);
                }
            }
        }
        leaves
    }

    #[test]
    fn a_band_of_leaves_is_the_level_set_it_describes() {
        let voxel = 0.5;
        let band = cube_band(20, voxel);
        // Split in two parts, as the rasteriser's tiles hand them over.
        let half = band.len() / 2;
        let part = |r: std::ops::Range<usize>| Leaves {
            origins: band.origins[r.clone()].to_vec(),
            values: band.values[r.start * 512..r.end * 512].to_vec(),
            active: band.active[r.start * 8..r.end * 8].to_vec(),
        };
        let ls =
            LevelSet::from_leaves(&[part(0..half), part(half..band.len())], voxel, 3.0).unwrap();
        let actives = band.active.iter().map(|w| w.count_ones()).sum::<u32>();
        assert_eq!(ls.active_voxel_count(), u64::from(actives));
        // The cube's faces are half a voxel past voxels 0 and 19: 10 units
        // a side (OpenVDB's measures are good to a few percent).
        let (v, a) = (ls.volume().unwrap(), ls.area().unwrap());
        assert!((v - 1000.0).abs() < 30.0, "{v}");
        assert!((a - 600.0).abs() < 20.0, "{a}");
        // Read back: every leaf, its values and its active bits.
        let back = ls.leaves().unwrap();
        assert_eq!(back.len(), band.len());
        let by_origin: std::collections::HashMap<_, _> = back
            .origins
            .iter()
            .enumerate()
            .map(|(k, o)| (*o, k))
            .collect();
        for (k, o) in band.origins.iter().enumerate() {
            let j = by_origin[o];
            assert_eq!(back.active[j * 8..j * 8 + 8], band.active[k * 8..k * 8 + 8]);
            for n in 0..512 {
                let on = band.active[k * 8 + n / 64] >> (n % 64) & 1 == 1;
                let (a, b) = (back.values_of(j)[n], band.values_of(k)[n]);
                if on {
                    assert_eq!(a, b);
                } else {
                    // Inactive: the background (1.5) with its side's sign.
                    assert_eq!(a.abs(), 1.5, "{o:?} {n}: {a}");
                }
            }
        }
        // Deep inside is inside, far outside outside.
        let s = ls.sample(&[[5.0, 5.0, 5.0], [30.0, 5.0, 5.0]]).unwrap();
        assert!(s[0] < 0.0 && s[1] > 0.0, "{s:?}");
    }

    /// Renormalised in cubes only: a cube's band whose values are half its
    /// distances, renormalised in the cubes over its low half (x under 10
    /// voxels). There the values grow toward the distances; everywhere
    /// else every active voxel keeps its value bit for bit.
    #[test]
    fn renormalising_in_cubes_leaves_every_other_voxel_as_it_was() {
        let voxel = 0.5;
        let mut band = cube_band(20, voxel);
        for v in &mut band.values {
            *v *= 0.5;
        }
        let mut ls = LevelSet::from_leaves(&[band], voxel, 3.0).unwrap();
        let before = ls.leaves().unwrap();
        let cubes: Vec<[i32; 3]> = (-4..10)
            .step_by(2)
            .flat_map(|x| (-4..24).step_by(2).map(move |y| [x, y]))
            .flat_map(|[x, y]| (-4..24).step_by(2).map(move |z| [x, y, z]))
            .collect();
        ls.renormalise(3, &cubes, 2).unwrap();
        let after = ls.leaves().unwrap();
        let (mut grew, mut kept) = (0, 0);
        for k in 0..before.len() {
            let j = after
                .origins
                .iter()
                .position(|o| *o == before.origins[k])
                .unwrap();
            for n in 0..512 {
                if before.active[k * 8 + n / 64] >> (n % 64) & 1 == 0 {
                    continue;
                }
                let x = before.origins[k][0] + (n >> 6) as i32;
                let (a, b) = (before.values_of(k)[n], after.values_of(j)[n]);
                if x >= 10 {
                    assert_eq!(a.to_bits(), b.to_bits(), "{:?} {n}", before.origins[k]);
                    kept += 1;
                } else if a.abs() >= 0.5 * voxel as f32 {
                    assert!(b.abs() > a.abs() && b * a > 0.0, "{a} became {b}");
                    grew += 1;
                }
            }
        }
        assert!(grew > 1000 && kept > 1000, "{grew} grew, {kept} kept");
        assert!(ls.renormalise(0, &cubes, 2).is_err());
        assert!(ls.renormalise(3, &cubes, 0).is_err());
    }

    #[test]
    fn a_fillet_band_is_computed_once_from_its_radius() {
        // Up to 8 voxels: the sculpture's voxel, the radius and 4 voxels.
        let direct = fillet_band(2.0, 0.25);
        assert_eq!((direct.voxel, direct.half_width), (0.25, 12.0));
        assert!(direct.at(0.25));
        // Past it: a voxel of R / 8 and the widest fillet band, for any R.
        for r in [2.5f32, 4.0, 15.0, 100.0] {
            let b = fillet_band(r, 0.25);
            assert!(!b.at(0.25), "{r}");
            assert_eq!(b.half_width, FILLET_HALF_WIDTH);
            assert!(
                (b.voxel - f64::from(r) / 8.0).abs() < 1e-9,
                "{r}: {}",
                b.voxel
            );
            // On its own grid the radius fits the band.
            assert!(fillet_band(r, b.voxel).at(b.voxel), "{r}");
        }
    }

    #[test]
    fn a_coarse_sphere_resampled_finer_keeps_its_distances() {
        // A ball of radius 20 at 1 mm, rebuilt at 2 mm, resampled to 0.5 mm:
        // the B-spline's error is about a voxel squared over the radius.
        let fine = LevelSet::from_spheres(&[[0.0; 3]], &[20.0], 1.0, 3.0).unwrap();
        let coarse = fine.rebuild_at(2.0, 8.0).unwrap();
        assert_eq!(coarse.voxel_size(), 2.0);
        let back = coarse.resample(0.5, 3.0).unwrap();
        assert_eq!((back.voxel_size(), back.half_width()), (0.5, 3.0));
        let probes: Vec<[f32; 3]> = (0..40)
            .map(|k| {
                let a = k as f32 * 0.37;
                let r = 19.0 + 0.05 * k as f32;
                [r * a.cos(), r * a.sin(), (k as f32 - 20.0) * 0.1]
            })
            .collect();
        let at = back.sample(&probes).unwrap();
        for (p, d) in probes.iter().zip(at) {
            let exact = glam::Vec3::from(*p).length() - 20.0;
            assert!((d - exact).abs() < 0.1, "{p:?}: {d} vs {exact}");
        }
        // Deep inside and far outside by sign.
        let s = back.sample(&[[0.0; 3], [40.0, 0.0, 0.0]]).unwrap();
        assert!(s[0] < 0.0 && s[1] > 0.0, "{s:?}");
        let v = back.volume().unwrap();
        let want = 4.0 / 3.0 * std::f64::consts::PI * 8000.0;
        assert!((v - want).abs() < 0.02 * want, "{v} vs {want}");
        // A band too narrow for the finer one is refused.
        assert!(coarse.resample(0.5, 40.0).is_err());
        assert!(coarse.resample(4.0, 3.0).is_err());
    }

    #[test]
    fn malformed_leaves_are_refused() {
        let band = cube_band(8, 1.0);
        let twice = LevelSet::from_leaves(&[band.clone(), band.clone()], 1.0, 3.0);
        assert!(twice.is_err());
        let mut askew = band.clone();
        askew.origins[0][1] += 4;
        assert!(LevelSet::from_leaves(&[askew], 1.0, 3.0).is_err());
        let mut short = band.clone();
        short.values.pop();
        assert!(LevelSet::from_leaves(&[short], 1.0, 3.0).is_err());
        let mut nan = band;
        nan.values[3] = f32::NAN;
        assert!(LevelSet::from_leaves(&[nan], 1.0, 3.0).is_err());
    }
}
