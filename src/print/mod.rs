//! Printability: what a printer needs beyond a valid mesh (walls, crossings,
//! the bed), checked on the mesh alone so that `futurist check` on a written
//! file says what `sculpt` said.

use crate::mesh::TriMesh;
use crate::mesh::check::{MeshReport, check};
use crate::progress::Progress;

mod settle;
pub mod walls;

/// What a printer needs beyond a valid mesh.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PrintSettings {
    /// Thinnest wall the printer can make (mm).
    pub min_wall: f32,
    /// Build volume (mm), x by y by z, if a check against it is wanted.
    pub bed: Option<[f32; 3]>,
    /// The wall probe's finest voxel (mm): `None` lets the probe choose
    /// ([`walls::voxel_for`]). A preview whose own voxel is coarser than
    /// that choice sets its voxel here, so the check costs what the
    /// preview's grid does (the studio's previews do; `sculpt` and `check`
    /// never set it, so their reports depend on the mesh alone).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub probe_voxel: Option<f64>,
}

impl Default for PrintSettings {
    fn default() -> Self {
        Self {
            min_wall: 0.8,
            bed: None,
            probe_voxel: None,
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
    let checked = check_mesh(
        mesh,
        s,
        Schedule {
            crossings: true,
            walls_early: false,
        },
        progress,
    )?;
    progress.set(1.0);
    Ok(print_report(mesh, checked, s))
}

/// What [`check_mesh`] found: the mesh's facts, its walls (when it is a
/// valid solid and walls were asked for) and, when asked, its crossings.
#[derive(Debug, Clone)]
pub struct Checked {
    /// Closed, manifold, oriented, volume, bodies, bounds.
    pub facts: MeshReport,
    /// Thin walls found.
    pub walls: Walls,
    /// Pairs of triangles that cross, up to 1000 (`None` inside: too
    /// crowded to test), if they were tested.
    pub crossings: Option<Option<usize>>,
}

/// What [`check_mesh`] does beside the mesh's facts.
#[derive(Debug, Clone, Copy)]
pub struct Schedule {
    /// Test the crossings too (the last round's, or a file's check).
    pub crossings: bool,
    /// Start the walls before the facts have said the mesh is a valid
    /// solid (and drop them when it is not): for meshes from futurist's
    /// own mesher, whose probe costs what its grid does. A file's mesh
    /// waits for its facts: on 300 000 copies of one triangle the probe's
    /// crossings alone would fill gigabytes.
    pub walls_early: bool,
}

/// The mesh's check and its walls when it is a valid solid and `s` asks for
/// walls, and its crossings when the schedule says: the part of
/// [`print_check`] that thickening repeats each round (the crossings are
/// needed once, on the last; the bed is [`print_report`]'s).
///
/// The facts and the crossings run side by side, and the walls beside them
/// when `walls_early`; the result is the same as one after the other.
///
/// # Errors
/// Cancellation.
pub fn check_mesh(
    mesh: &TriMesh,
    s: &PrintSettings,
    schedule: Schedule,
    progress: &Progress,
) -> crate::Result<Checked> {
    let wanted = s.min_wall > 0.0;
    let walls_of = |outline: Outline| {
        let outline = Outline {
            finest: s.probe_voxel,
            ..outline
        };
        walls_of_mesh(mesh, &outline, s.min_wall, progress)
    };
    let early = wanted && schedule.walls_early && crate::mesh::check::all_valid(mesh);
    let ((facts, crossings), walls) = rayon::join(
        || {
            rayon::join(
                || check(mesh),
                || schedule.crossings.then(|| crossings_of(mesh)),
            )
        },
        || early.then(|| walls_of(Outline::of(mesh))).transpose(),
    );
    let walls = match walls? {
        Some(w) => Some(w).filter(|_| facts.printable()),
        None if wanted && facts.printable() => Some(walls_of((&facts).into())?),
        None => None,
    };
    Ok(Checked {
        facts,
        walls: walls.unwrap_or_default(),
        crossings,
    })
}

/// Pairs of triangles that cross, up to 1000, or `None` when too crowded to
/// test (see [`crate::mesh::intersect::pair_budget`]).
fn crossings_of(mesh: &TriMesh) -> Option<usize> {
    let budget = crate::mesh::intersect::pair_budget(mesh.triangles.len());
    if mesh.triangles.is_empty() {
        Some(0)
    } else {
        crate::mesh::intersect::self_intersections_within(mesh, 1000, budget)
    }
}

/// The print report of a checked mesh: tests the crossings if
/// [`check_mesh`] did not, adds the bed check and words every problem.
pub fn print_report(mesh: &TriMesh, checked: Checked, s: &PrintSettings) -> PrintReport {
    let Checked {
        facts,
        walls,
        crossings,
    } = checked;
    let mut problems = Vec::new();
    if let Some(f) = facts.failure() {
        problems.push(f);
    }
    let self_intersections = crossings.unwrap_or_else(|| crossings_of(mesh));
    if self_intersections.is_none() {
        let budget = crate::mesh::intersect::pair_budget(facts.triangles);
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

/// A mesh's bounds and surface area, as [`check`] reports them: what the
/// wall probe needs to choose its grid.
#[derive(Debug, Clone, Copy)]
pub struct Outline {
    /// Bounding box (model units).
    pub lo: [f32; 3],
    /// Bounding box (model units).
    pub hi: [f32; 3],
    /// Surface area (model units squared).
    pub area: f64,
    /// The probe's finest voxel (model units), if coarser than its own
    /// choice is wanted ([`PrintSettings::probe_voxel`]).
    pub finest: Option<f64>,
}

impl Outline {
    /// The mesh's own.
    pub fn of(mesh: &TriMesh) -> Self {
        let (lo, hi) = mesh.bounds();
        Self {
            lo,
            hi,
            area: mesh.area(),
            finest: None,
        }
    }
}

impl From<&MeshReport> for Outline {
    fn from(r: &MeshReport) -> Self {
        Self {
            lo: r.bbox_min,
            hi: r.bbox_max,
            area: r.area,
            finest: None,
        }
    }
}

/// The bounding box's size (mm).
fn extent(r: &MeshReport) -> [f32; 3] {
    extent_of(r.bbox_min, r.bbox_max)
}

/// The size (mm) of the box `lo..hi`.
fn extent_of(lo: [f32; 3], hi: [f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|k| hi[k] - lo[k])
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
/// chooses (or `outline.finest`, when coarser), and inward rays against the
/// mesh.
///
/// # Errors
/// Cancellation.
pub fn walls_of_mesh(
    mesh: &TriMesh,
    outline: &Outline,
    min_wall: f32,
    progress: &Progress,
) -> crate::Result<Walls> {
    let Outline {
        lo,
        hi,
        area,
        finest,
    } = *outline;
    let voxel = walls::voxel_for(lo, hi, area, min_wall).max(finest.unwrap_or(0.0));
    progress.span(0.0, 0.7);
    // The rays go once the probe's grid is freed (unless cancelled).
    let (probed, rays) = walls::probe_then(mesh, lo, hi, voxel, min_wall, |p| {
        (!progress.cancelled()).then(|| {
            progress.span(0.7, 1.0);
            ray_walls(mesh, min_wall, p.voxel, &p.ray_from)
        })
    });
    progress.checkpoint()?;
    let walls::Probed {
        points, thinnest, ..
    } = probed;
    let mut walls = Walls { thinnest, points }.and(rays.unwrap_or_default());
    // No ball of diameter `min_wall` fits in a solid smaller than that
    // across: it is thin everywhere, even where it holds no voxel centre.
    let smallest = extent_of(lo, hi).into_iter().fold(f32::INFINITY, f32::min);
    if smallest < 0.95 * min_wall {
        walls.thinnest = Some(walls.thinnest.map_or(smallest, |t| t.min(smallest)));
        if walls.points.is_empty() {
            walls.points.push([0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k])));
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
