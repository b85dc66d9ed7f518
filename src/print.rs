//! Units and placement: from glTF's world (metres, +Y up) to the print frame
//! (millimetres, +Z up), scaled so the longest side is `size` millimetres,
//! centred on the origin in x and y and standing on z = 0.

use glam::Vec3;

/// glTF (x, y, z) with +Y up to (x, -z, y) with +Z up: a proper rotation of
/// +90° about x, so handedness and the model's front (-Y after) are kept.
pub fn y_up_to_z_up(p: Vec3) -> Vec3 {
    Vec3::new(p.x, -p.z, p.y)
}

/// The similarity transform world -> print frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Frame {
    /// Millimetres per world unit (metre).
    pub scale: f32,
    /// Added after rotating and scaling.
    pub offset: [f32; 3],
}

impl Frame {
    /// Fits world-space bounds so that their longest side is `size` mm.
    /// Degenerate (point-like) bounds get scale 1000 (metres to millimetres).
    pub fn fit(world_min: Vec3, world_max: Vec3, size: f32) -> Self {
        let (a, b) = (y_up_to_z_up(world_min), y_up_to_z_up(world_max));
        let (lo, hi) = (a.min(b), a.max(b));
        let extent = (hi - lo).max_element();
        let scale = if extent > 0.0 { size / extent } else { 1000.0 };
        let centre = (lo + hi) * 0.5 * scale;
        Self {
            scale,
            offset: [-centre.x, -centre.y, -lo.z * scale],
        }
    }

    /// Maps a world point into the print frame.
    pub fn apply(&self, p: Vec3) -> Vec3 {
        y_up_to_z_up(p) * self.scale + Vec3::from(self.offset)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metres_y_up_become_millimetres_z_up_on_the_bed() {
        // A 2 m tall (y) box 1 m wide (x), 0.5 m deep (z), fitted to 100 mm.
        let f = Frame::fit(Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 2.0, 0.5), 100.0);
        assert_eq!(f.scale, 50.0);
        let top = f.apply(Vec3::new(1.0, 2.0, 0.0));
        let bottom = f.apply(Vec3::new(0.0, 0.0, 0.5));
        assert!(
            (top - Vec3::new(25.0, 12.5, 100.0)).length() < 1e-4,
            "{top}"
        );
        assert!(
            (bottom - Vec3::new(-25.0, -12.5, 0.0)).length() < 1e-4,
            "{bottom}"
        );
    }
}

/// What a printer needs beyond a valid mesh.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PrintSettings {
    /// Thinnest wall the printer can make (mm).
    pub min_wall: f32,
    /// Build volume (mm), x by y by z, if a check against it is wanted.
    pub bed: Option<[f32; 3]>,
}

impl Default for PrintSettings {
    fn default() -> Self {
        Self {
            min_wall: 0.8,
            bed: None,
        }
    }
}

/// The printability report: mesh facts plus walls, crossings and bed.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PrintReport {
    /// Closed, manifold, oriented, volume, bodies, bounds.
    pub mesh: crate::mesh::check::MeshReport,
    /// Pairs of triangles that cross (0 for a clean solid; counted up to 1000).
    pub self_intersections: usize,
    /// The `--min-wall` tested (mm).
    pub min_wall: f32,
    /// Thickness (mm) of the thinnest wall found below `min_wall`, if any.
    pub thinnest_wall: Option<f32>,
    /// Thin-wall samples found (probe voxels plus surface rays).
    pub thin_voxels: u64,
    /// The bed tested (mm).
    pub bed: Option<[f32; 3]>,
    /// Whether the bounding box fits the bed (either way round in x and y).
    pub fits_bed: Option<bool>,
    /// Every failed check, in words; empty when printable.
    pub problems: Vec<String>,
    /// Centres (mm) of the voxels of the thin walls found.
    #[serde(skip)]
    pub thin_points: Vec<[f32; 3]>,
}

impl PrintReport {
    /// True when every check passed.
    pub fn printable(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Parses `XxYxZ` millimetres, e.g. `220x220x250`.
///
/// # Errors
/// Anything but three positive numbers separated by `x`.
pub fn parse_bed(s: &str) -> crate::Result<[f32; 3]> {
    let v: Vec<f32> = s
        .split(['x', 'X'])
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            crate::Error::Invalid(format!(
                "--bed {s:?}: expected XxYxZ in millimetres, e.g. 220x220x250"
            ))
        })?;
    match v.as_slice() {
        [x, y, z] if [*x, *y, *z].iter().all(|c| c.is_finite() && *c > 0.0) => Ok([*x, *y, *z]),
        _ => Err(crate::Error::Invalid(format!(
            "--bed {s:?}: expected three positive sizes XxYxZ in millimetres"
        ))),
    }
}

/// Groups removed voxels into connected regions (26-neighbours); a region is
/// a thin wall when it is more than noise (8 voxels or more, some voxel at
/// least half a voxel deep) and its thickness, twice its deepest voxel, is
/// under `min_wall` (with 5% for the rounding an opening does at edges).
/// Returns the voxels of each thin wall and the thinnest wall.
fn thin_wall_voxels(
    removed: &[([i32; 3], f32)],
    voxel: f32,
    min_wall: f32,
) -> (Vec<Vec<[i32; 3]>>, Option<f32>) {
    use std::collections::HashMap;
    let index: HashMap<[i32; 3], usize> =
        removed.iter().enumerate().map(|(i, r)| (r.0, i)).collect();
    let mut seen = vec![false; removed.len()];
    let (mut regions, mut thinnest): (Vec<Vec<[i32; 3]>>, Option<f32>) = (Vec::new(), None);
    for start in 0..removed.len() {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        let (mut stack, mut members, mut deepest) = (vec![start], Vec::new(), 0.0f32);
        while let Some(i) = stack.pop() {
            members.push(removed[i].0);
            deepest = deepest.max(removed[i].1);
            let c = removed[i].0;
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if let Some(&j) = index.get(&[c[0] + dx, c[1] + dy, c[2] + dz])
                            && !seen[j]
                        {
                            seen[j] = true;
                            stack.push(j);
                        }
                    }
                }
            }
        }
        let thickness = 2.0 * deepest;
        if members.len() >= 8 && deepest >= 0.5 * voxel && thickness < 0.95 * min_wall {
            regions.push(members);
            thinnest = Some(thinnest.map_or(thickness, |t: f32| t.min(thickness)));
        }
    }
    (regions, thinnest)
}

/// What [`thicken`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Thickening {
    /// Rounds of check-and-thicken.
    pub rounds: usize,
    /// Thin-wall voxels grown into beads, over all rounds.
    pub voxels: u64,
    /// The thinnest wall found before thickening (mm).
    pub thinnest_before: Option<f32>,
}

/// Thickens the thin walls a [`print_check`] found: each thin voxel of the
/// probe and the middle of each thin ray span is grown into a ball of
/// diameter 1.5 `min_wall` (and at least 3 voxels of `ls`, or a coarse grid
/// would not show it) and unioned into `ls`. Only thin
/// regions change; a plate of thickness `t` becomes at least `min_wall`, a
/// tapering tip ends in a round bead.
///
/// # Errors
/// An OpenVDB failure.
pub fn thicken(ls: &mut crate::vdb::LevelSet, found: &PrintReport) -> crate::Result<u64> {
    if found.thin_points.is_empty() {
        return Ok(0);
    }
    // A bead is at least a voxel in radius, or a coarse grid would not show it.
    let radius = (0.75 * found.min_wall).max(1.5 * ls.voxel_size() as f32);
    let radii = vec![radius; found.thin_points.len()];
    let beads = crate::vdb::LevelSet::from_spheres(
        &found.thin_points,
        &radii,
        ls.voxel_size(),
        ls.half_width(),
    )?;
    ls.csg_union(beads)?;
    Ok(found.thin_points.len() as u64)
}
/// Checks a mesh for printing. Walls are measured twice: an opening of the
/// solid by a ball of `min_wall / 2` on a level set of the mesh at a voxel of
/// `min_wall / 3` (coarser if needed for at most 400 voxels along the longest
/// side and about 200 million in the band; finds thin
/// regions of any shape down to about a voxel), and an inward ray from every
/// triangle against the mesh itself (exact, finds the sheets thinner than a
/// voxel; see [`crate::mesh::thickness`]). The result depends on the mesh
/// alone, so `futurist check` on a written file says what sculpt said.
///
/// # Errors
/// An OpenVDB failure while probing walls.
pub fn print_check(mesh: &crate::mesh::TriMesh, s: &PrintSettings) -> crate::Result<PrintReport> {
    print_check_metered(mesh, s, &crate::progress::Progress::new())
}

/// [`print_check`], reporting into `progress`'s current stage.
///
/// # Errors
/// As [`print_check`].
pub fn print_check_metered(
    mesh: &crate::mesh::TriMesh,
    s: &PrintSettings,
    progress: &crate::progress::Progress,
) -> crate::Result<PrintReport> {
    let report = crate::mesh::check::check(mesh);
    let mut problems = Vec::new();
    if let Some(f) = report.failure() {
        problems.push(f);
    }
    let self_intersections = if report.triangles > 0 {
        crate::mesh::intersect::self_intersections(mesh, 1000)
    } else {
        0
    };
    if self_intersections > 0 {
        problems.push(format!(
            "{self_intersections} pairs of triangles cross each other (self-intersection)"
        ));
    }
    let radius = 0.5 * s.min_wall;
    let (mut thin_voxels, mut thinnest_wall, mut thin_points) = (0, None, Vec::new());
    if report.printable() && radius > 0.0 {
        let extent = (0..3)
            .map(|k| report.bbox_max[k] - report.bbox_min[k])
            .fold(0.0, f32::max);
        // Bounded work: at most 400 voxels along the longest side, and a band
        // (6 voxels deep) of at most about 200 million voxels over the area.
        let voxel = f64::from((s.min_wall / 3.0).max(extent / 400.0))
            .max((report.area * 6.0 / 2.0e8).sqrt());
        let pts: Vec<f32> = mesh.positions.iter().flatten().copied().collect();
        let tris: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
        // Shares of the check's time, as measured on large meshes.
        progress.span(0.1, 0.55);
        let ls = crate::vdb::LevelSet::from_mesh_metered(&pts, &tris, voxel, 3.0, progress)?;
        progress.span(0.55, 0.85);
        let voxel = ls.voxel_size() as f32;
        let (regions, thinnest) = thin_wall_voxels(&ls.thin_wall_probe(radius)?, voxel, s.min_wall);
        thin_points = regions
            .iter()
            .flatten()
            .map(|c| c.map(|i| i as f32 * voxel))
            .collect();
        // Sheets thinner than the probe's voxels vanish from its grid: the
        // rays see them.
        progress.span(0.85, 1.0);
        let walls = crate::mesh::thickness::thin_walls(mesh, 0.95 * s.min_wall);
        thin_points.extend(walls.spans.iter().map(|sp| sp.middle));
        let ray_thinnest = walls.thinnest;
        let thinnest = match (thinnest, ray_thinnest) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        thin_voxels = thin_points.len() as u64;
        if let Some(t) = thinnest {
            thinnest_wall = Some(t);
            problems.push(format!(
                "walls down to {t:.2} mm, thinner than --min-wall {} mm",
                s.min_wall
            ));
        }
    }
    let fits_bed = s.bed.map(|b| {
        let d = [0, 1, 2].map(|k| report.bbox_max[k] - report.bbox_min[k]);
        d[2] <= b[2] && ((d[0] <= b[0] && d[1] <= b[1]) || (d[1] <= b[0] && d[0] <= b[1]))
    });
    if fits_bed == Some(false) {
        let b = s.bed.unwrap_or_default();
        problems.push(format!(
            "{:.1} x {:.1} x {:.1} mm does not fit the {}x{}x{} mm bed",
            report.bbox_max[0] - report.bbox_min[0],
            report.bbox_max[1] - report.bbox_min[1],
            report.bbox_max[2] - report.bbox_min[2],
            b[0],
            b[1],
            b[2]
        ));
    }
    progress.set(1.0);
    Ok(PrintReport {
        mesh: report,
        self_intersections,
        min_wall: s.min_wall,
        thinnest_wall,
        thin_voxels,
        bed: s.bed,
        fits_bed,
        problems,
        thin_points,
    })
}
