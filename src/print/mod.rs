//! Printability: what a printer needs beyond a valid mesh (walls, crossings,
//! the bed), checked on the mesh alone so that `futurist check` on a written
//! file says what `sculpt` said.

use crate::mesh::TriMesh;
use crate::mesh::check::{MeshReport, check};
use crate::progress::Progress;

pub mod walls;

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
    pub mesh: MeshReport,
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
            crate::Error::setting(
                "bed",
                crate::error::Rule::Format("XxYxZ in millimetres, e.g. 220x220x250".into()),
                s,
            )
        })?;
    match v.as_slice() {
        [x, y, z] if [*x, *y, *z].iter().all(|c| c.is_finite() && *c > 0.0) => Ok([*x, *y, *z]),
        _ => Err(crate::Error::setting(
            "bed",
            crate::error::Rule::Format("three positive sizes XxYxZ in millimetres".into()),
            s,
        )),
    }
}

/// Checks a mesh for printing. Walls are measured twice: an opening of the
/// solid by a ball of `min_wall / 2` on a distance field of the mesh at a
/// voxel of about `min_wall / 3` (see [`walls`]; finds thin regions of any
/// shape down to about a voxel), and an inward ray from every
/// triangle against the mesh itself (exact, finds the sheets thinner than a
/// voxel; see [`crate::mesh::thickness`]). The result depends on the mesh
/// alone, so `futurist check` on a written file says what sculpt said.
/// Reports into `progress`'s current stage.
///
/// # Errors
/// Cancellation.
pub fn print_check(
    mesh: &TriMesh,
    s: &PrintSettings,
    progress: &Progress,
) -> crate::Result<PrintReport> {
    let (facts, walls) = facts_and_walls(mesh, s, progress)?;
    progress.set(1.0);
    Ok(print_report(mesh, facts, s, walls))
}

/// The mesh's check, and its walls when it is a valid solid and `s` asks
/// for walls: the part of [`print_check`] that thickening repeats each
/// round (the crossings and the bed are [`print_report`]'s, once).
///
/// # Errors
/// Cancellation.
pub fn facts_and_walls(
    mesh: &TriMesh,
    s: &PrintSettings,
    progress: &Progress,
) -> crate::Result<(MeshReport, Walls)> {
    let facts = check(mesh);
    let walls = if facts.printable() && s.min_wall > 0.0 {
        walls_of_mesh(mesh, &facts, s.min_wall, progress)?
    } else {
        Walls::default()
    };
    Ok((facts, walls))
}

/// The print report of `mesh` (whose check is `facts`) with the walls
/// found by [`walls_of_mesh`]: adds the
/// self-intersection and bed checks and words every problem.
pub fn print_report(
    mesh: &TriMesh,
    facts: MeshReport,
    s: &PrintSettings,
    walls: Walls,
) -> PrintReport {
    let mut problems = Vec::new();
    if let Some(f) = facts.failure() {
        problems.push(f);
    }
    let budget = crate::mesh::intersect::pair_budget(facts.triangles);
    let self_intersections = if facts.triangles > 0 {
        crate::mesh::intersect::self_intersections_within(mesh, 1000, budget)
    } else {
        Some(0)
    };
    if self_intersections.is_none() {
        problems.push(format!(
            "triangles too crowded to test for crossings (more than {budget} pairs share grid cells)"
        ));
    }
    let self_intersections = self_intersections.unwrap_or(0);
    if self_intersections > 0 {
        problems.push(format!(
            "{self_intersections} pairs of triangles cross each other (self-intersection)"
        ));
    }
    if let Some(t) = walls.thinnest {
        problems.push(format!(
            "walls down to {t:.2} mm, thinner than `min_wall` {} mm",
            s.min_wall
        ));
    }
    let fits_bed = s.bed.map(|b| fits(&facts, b));
    if let (Some(false), Some(b)) = (fits_bed, s.bed) {
        let d = extent(&facts);
        problems.push(format!(
            "{:.1} x {:.1} x {:.1} mm does not fit the {}x{}x{} mm bed",
            d[0], d[1], d[2], b[0], b[1], b[2]
        ));
    }
    PrintReport {
        mesh: facts,
        self_intersections,
        min_wall: s.min_wall,
        thinnest_wall: walls.thinnest,
        thin_voxels: walls.points.len() as u64,
        bed: s.bed,
        fits_bed,
        problems,
        thin_points: walls.points,
    }
}

/// The bounding box's size (mm).
fn extent(r: &MeshReport) -> [f32; 3] {
    [0, 1, 2].map(|k| r.bbox_max[k] - r.bbox_min[k])
}

/// Whether the bounding box fits the bed, either way round in x and y.
fn fits(r: &MeshReport, b: [f32; 3]) -> bool {
    let d = extent(r);
    d[2] <= b[2] && ((d[0] <= b[0] && d[1] <= b[1]) || (d[1] <= b[0] && d[0] <= b[1]))
}

/// Thin walls found.
#[derive(Debug, Clone, Default)]
pub struct Walls {
    /// The thinnest wall under the limit (mm).
    pub thinnest: Option<f32>,
    /// Where: probe voxel centres and the middles of thin ray spans (mm).
    pub points: Vec<[f32; 3]>,
}

impl Walls {
    /// Both findings together: every point, the thinner of the two walls.
    fn and(mut self, other: Walls) -> Walls {
        self.points.extend(other.points);
        self.thinnest = match (self.thinnest, other.thinnest) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        self
    }
}

/// Walls thinner than `min_wall` in a mesh alone (what `futurist check`
/// does): the wall probe of [`walls`] at the voxel [`walls::voxel_for`]
/// chooses, and inward rays against the mesh.
///
/// # Errors
/// Cancellation.
pub fn walls_of_mesh(
    mesh: &TriMesh,
    facts: &MeshReport,
    min_wall: f32,
    progress: &Progress,
) -> crate::Result<Walls> {
    let voxel = walls::voxel_for(facts.bbox_min, facts.bbox_max, facts.area, min_wall);
    progress.span(0.0, 0.7);
    let walls::Probed {
        voxel,
        points,
        thinnest,
        ray_from,
    } = walls::probe(mesh, facts.bbox_min, facts.bbox_max, voxel, min_wall);
    progress.checkpoint()?;
    progress.span(0.7, 1.0);
    let mut walls = Walls { thinnest, points }.and(ray_walls(mesh, min_wall, voxel, &ray_from));
    // No ball of diameter `min_wall` fits in a solid smaller than that
    // across: it is thin everywhere, even where it holds no voxel centre.
    let smallest = extent(facts).into_iter().fold(f32::INFINITY, f32::min);
    if smallest < 0.95 * min_wall {
        walls.thinnest = Some(walls.thinnest.map_or(smallest, |t| t.min(smallest)));
        if walls.points.is_empty() {
            walls
                .points
                .push([0, 1, 2].map(|k| 0.5 * (facts.bbox_min[k] + facts.bbox_max[k])));
        }
    }
    Ok(walls)
}

/// Sheets thinner than a probe's voxels vanish from its grid: the exact
/// rays against the mesh see them. Walls of two voxels and more are the
/// probe's, so the rays go no farther (their cost follows their length).
fn ray_walls(mesh: &TriMesh, min_wall: f32, voxel: f64, from: &[bool]) -> Walls {
    let limit = (0.95 * min_wall).min(2.0 * voxel as f32);
    let rays = crate::mesh::thickness::thin_walls_from(mesh, limit, from);
    Walls {
        thinnest: rays.thinnest,
        points: rays.spans.iter().map(|sp| sp.middle).collect(),
    }
}
