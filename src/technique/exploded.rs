//! Exploded snapshot ("geometric blur"): the surface broken into small pieces,
//! each extruded inward into a closed block, each block snapshotted at its own
//! seeded random times. Works for deforming meshes: at time t a piece is the
//! block built on its vertices as skinning and morphs put them at t. A
//! mesh sequence's pieces are the cells of a fixed grid ([`grid_pieces`]),
//! each stamped at its times on the run of frames that exists then.
//!
//! Guarantees: every block is a closed, consistently wound prism over its
//! patch (top = the patch, bottom = the patch moved inward along the patch's
//! mean normal, walls along the patch's boundary); same seed = same times and
//! scales on every platform (SplitMix64, no platform RNG).

use std::collections::{HashMap, VecDeque};

use glam::Vec3;

use rayon::prelude::*;

use super::{Input, Plan, Stamp, TimeRange};
use crate::compose::Solid;
use crate::error::{Error, Result, Rule};
use crate::frame::Frame;
use crate::scene::Scene;

/// How each piece's copies are spread over the range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Timing {
    /// Every piece at the same evenly spaced times (ends included).
    Uniform,
    /// Evenly spaced copies from a random start per piece, wrapping around the
    /// range, so the copies sample a continuous volume.
    Random,
}

/// Settings of the exploded snapshot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Settings {
    /// Adjacent triangles grown into one piece.
    pub piece_size: usize,
    /// Block thickness, millimetres (clamped to two voxels at least).
    pub thickness: f32,
    /// Copies of every piece.
    pub copies: usize,
    /// Timing variant.
    pub timing: Timing,
    /// Each copy scaled about its centre by a random factor in 1 ± this.
    pub scale_jitter: f32,
    /// Random seed.
    pub seed: u64,
    /// Refuse more stamps than this.
    pub max_copies: usize,
}

impl Settings {
    /// The defaults, as a constant (the command line shows them).
    pub const DEFAULT: Self = Self {
        piece_size: 1,
        thickness: 1.0,
        copies: 4,
        timing: Timing::Random,
        scale_jitter: 0.0,
        seed: 1,
        max_copies: 2_000_000,
    };
}

impl Default for Settings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl Settings {
    /// Checks the settings before any work.
    ///
    /// # Errors
    /// Zero copies or pieces, a non-positive thickness, a jitter outside [0, 1).
    pub fn validate(&self) -> Result<()> {
        use crate::sculpt::schema::check;
        check("copies", self.copies)?;
        check("piece_size", self.piece_size)?;
        check("thickness", self.thickness)?;
        check("scale_jitter", self.scale_jitter)?;
        check("max_copies", self.max_copies)
    }
}

/// Exploded snapshots, as reported (stamps are not listed one by one).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ExplodedReport {
    /// Pieces the surface was broken into.
    pub pieces: usize,
    /// Blocks placed (pieces x copies).
    pub stamps: usize,
    /// The seed used.
    pub seed: u64,
    /// Block thickness used (mm), after clamping.
    pub thickness_mm: f32,
    /// Radius (mm) the blocks' edges are rounded by, so that they print
    /// (0: sharp).
    pub rounding_mm: f32,
}

/// For every part, the least patch area (world units²) whose block of
/// `thickness` mm is not dust (see [`Input::dust_floor`]), and every
/// triangle's area at the start of the range. The print scale is
/// estimated from 17 poses over the range.
fn printable_areas(input: &Input, thickness: f32) -> Result<(Vec<f32>, Vec<Vec<f32>>)> {
    let probe = super::pose::pose_stamps(input, &super::pose::probe_stamps(input, 16));
    let scale = Frame::fit_points(probe.iter().flatten().copied(), input.size)?.scale;
    let floor_mm2 = (input.dust_floor / f64::from(thickness)) as f32;
    let scene = input.scene;
    let from = input.range.from;
    let pose = scene.pose(input.clip, from);
    let areas = (0..scene.parts.len())
        .map(|part| {
            // A mesh sequence's run at its own frame nearest the start.
            let t = scene.within_span(part, from);
            let pts = if t == from {
                scene.posed_points(part, &pose)
            } else {
                scene.posed_points(part, &scene.pose(input.clip, t))
            };
            scene.meshes[scene.parts[part].mesh]
                .triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| pts[i as usize]);
                    0.5 * (b - a).cross(c - a).length()
                })
                .collect()
        })
        .collect();
    let min_area = vec![floor_mm2 / (scale * scale); scene.parts.len()];
    Ok((min_area, areas))
}

/// Each piece's vertices (indices into its part's mesh) and its triangles
/// over them.
fn piece_meshes(scene: &Scene, pieces: &[Piece]) -> Vec<(Vec<u32>, Vec<[u32; 3]>)> {
    pieces
        .iter()
        .map(|pc| {
            let tris = &scene.meshes[scene.parts[pc.part].mesh].triangles;
            let mut verts: Vec<u32> = pc
                .triangles
                .iter()
                .flat_map(|&t| tris[t as usize])
                .collect();
            verts.sort_unstable();
            verts.dedup();
            let at = |v: u32| verts.partition_point(|&x| x < v) as u32;
            let lt = pc
                .triangles
                .iter()
                .map(|&t| tris[t as usize].map(at))
                .collect();
            (verts, lt)
        })
        .collect()
}

/// The plan: blocks over surface pieces, each at its own seeded times, in a
/// frame fitted to every block; a blend group per copy index (the k-th copy
/// of every piece together). Blocks thinner than two voxels are thickened
/// to two, with a warning; with [`Input::rounding`] every block is rounded
/// by it (see [`block`]).
///
/// # Errors
/// As [`stamps`], or non-finite posed geometry.
pub fn plan(e: &Settings, input: &Input) -> Result<Plan> {
    e.validate()?;
    let scene = input.scene;
    let min_thickness = (2.0 * input.voxel) as f32;
    let thickness = e.thickness.max(min_thickness);
    let (min_area, areas) = printable_areas(input, thickness)?;
    let (pieces, stamps, copy) = piece_stamps(e, input, &min_area, &areas)?;
    let local = piece_meshes(scene, &pieces);
    let posed: Vec<Vec<Vec3>> = stamps
        .par_iter()
        .map(|st| {
            let pc = &pieces[st.piece as usize];
            let pose = scene.pose(input.clip, st.time);
            let f = scene.vertex_poser(pc.part, &pose);
            local[st.piece as usize]
                .0
                .iter()
                .map(|&v| f(v as usize))
                .collect()
        })
        .collect();
    let frame = Frame::fit_points(posed.iter().flatten().copied(), input.size)?;
    let mut warnings = Vec::new();
    if e.thickness < min_thickness {
        warnings.push(format!(
            "`thickness` {} mm is thinner than two voxels: blocks made {min_thickness:.3} mm thick so they show up",
            e.thickness
        ));
    }
    let solids: Vec<Solid> = stamps
        .par_iter()
        .zip(&posed)
        .map(|(st, pts)| {
            let mapped: Vec<Vec3> = pts.iter().map(|&p| frame.apply(p)).collect();
            block(
                &mapped,
                &local[st.piece as usize].1,
                thickness,
                st.scale,
                input.rounding,
            )
        })
        .collect();
    let n = e.copies.max(1);
    Ok(Plan {
        solids,
        blend_groups: (0..n)
            .map(|k| (0..stamps.len()).filter(|&i| copy[i] == k).collect())
            .collect(),
        exploded: Some(ExplodedReport {
            pieces: pieces.len(),
            stamps: stamps.len(),
            seed: e.seed,
            thickness_mm: thickness,
            rounding_mm: input.rounding,
        }),
        stamps: stamps
            .iter()
            .map(|st| Stamp {
                part: pieces[st.piece as usize].part,
                time: st.time,
            })
            .collect(),
        warnings,
        ..Plan::new(frame)
    })
}

/// The pieces, their stamps, and each stamp's copy index (`k` of a
/// piece's `copies`): [`pieces`] and [`stamps`], or for a mesh sequence
/// [`grid_pieces`] stamped cell by cell.
///
/// # Errors
/// As [`stamps`].
fn piece_stamps(
    e: &Settings,
    input: &Input,
    min_area: &[f32],
    areas: &[Vec<f32>],
) -> Result<(Vec<Piece>, Vec<PieceStamp>, Vec<usize>)> {
    let scene = input.scene;
    let n = e.copies.max(1);
    if scene.parts.iter().all(|p| p.span.is_none()) {
        let pieces = pieces(scene, e.piece_size, min_area, areas);
        let stamps = stamps(e, input.range, pieces.len())?;
        let copy = (0..stamps.len()).map(|i| i % n).collect();
        return Ok((pieces, stamps, copy));
    }
    let (pieces, cells) = grid_pieces(scene, e.piece_size, min_area, areas);
    let by_cell: HashMap<(usize, u32), u32> = pieces
        .iter()
        .zip(&cells)
        .enumerate()
        .map(|(i, (pc, &c))| ((pc.part, c), i as u32))
        .collect();
    let count = cells.iter().max().map_or(0, |&c| c as usize + 1);
    let mut out = Vec::new();
    let mut copy = Vec::new();
    for (i, st) in stamps(e, input.range, count)?.into_iter().enumerate() {
        let Some(part) = (0..scene.parts.len()).find(|&p| scene.present(p, st.time)) else {
            continue;
        };
        if let Some(&piece) = by_cell.get(&(part, st.piece)) {
            out.push(PieceStamp { piece, ..st });
            copy.push(i % n);
        }
    }
    Ok((pieces, out, copy))
}

/// A mesh sequence's pieces: every part's triangles grouped by the cell of
/// a fixed grid (cubes from the world origin) their centre lies in at the
/// part's first frame, so a cell is the same piece in every frame, and
/// each piece's cell (cells numbered in their order). The cell's edge is
/// that of a square of `size` of the first frame's mean triangles, and at
/// least twice the side of a square of the least printable area, so a
/// piece that fills its cell is not dust (one that clips a cell's corner
/// may be, and is removed with the dust).
pub fn grid_pieces(
    scene: &Scene,
    size: usize,
    min_area: &[f32],
    areas: &[Vec<f32>],
) -> (Vec<Piece>, Vec<u32>) {
    let first = areas
        .first()
        .map_or(0.0, |a| a.iter().sum::<f32>() / a.len().max(1) as f32);
    let floor = min_area.first().copied().unwrap_or(0.0);
    let edge = (size.max(1) as f32 * first).sqrt().max(2.0 * floor.sqrt());
    let edge = if edge.is_finite() && edge > 0.0 {
        edge
    } else {
        1.0
    };
    let mut by_part: Vec<std::collections::BTreeMap<[i32; 3], Vec<u32>>> = Vec::new();
    let mut all = std::collections::BTreeSet::new();
    for p in &scene.parts {
        let m = &scene.meshes[p.mesh];
        let mut cells: std::collections::BTreeMap<[i32; 3], Vec<u32>> = Default::default();
        for (t, tri) in m.triangles.iter().enumerate() {
            let c = tri.iter().map(|&i| m.positions[i as usize]).sum::<Vec3>() / 3.0;
            let key = (c / edge)
                .floor()
                .to_array()
                .map(|v| v.clamp(-1e9, 1e9) as i32);
            cells.entry(key).or_default().push(t as u32);
            all.insert(key);
        }
        by_part.push(cells);
    }
    let index: HashMap<[i32; 3], u32> = all
        .iter()
        .enumerate()
        .map(|(i, &k)| (k, i as u32))
        .collect();
    let (mut pieces, mut cells) = (Vec::new(), Vec::new());
    for (part, groups) in by_part.into_iter().enumerate() {
        for (key, triangles) in groups {
            pieces.push(Piece { part, triangles });
            cells.push(index[&key]);
        }
    }
    (pieces, cells)
}

/// SplitMix64: small, fast, and the same on every platform.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A patch of adjacent triangles of one part.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    /// Part index.
    pub part: usize,
    /// Indices into the part's mesh triangles.
    pub triangles: Vec<u32>,
}

/// One copy of one piece.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PieceStamp {
    /// Index into the pieces.
    pub piece: u32,
    /// Clip time (s).
    pub time: f32,
    /// Scale about the block's centre.
    pub scale: f32,
}

/// Breaks every part's surface into pieces of about `size` adjacent
/// triangles (breadth-first growth over shared edges, in triangle order),
/// each grown further until its area (`areas[part][triangle]`) reaches
/// `min_area[part]`, so that its block is not dust. A piece hemmed in by
/// taken neighbours can stay smaller.
pub fn pieces(scene: &Scene, size: usize, min_area: &[f32], areas: &[Vec<f32>]) -> Vec<Piece> {
    let size = size.max(1);
    let mut out = Vec::new();
    for (part, p) in scene.parts.iter().enumerate() {
        let tris = &scene.meshes[p.mesh].triangles;
        let (floor, area) = (min_area.get(part).copied().unwrap_or(0.0), &areas[part]);
        if size == 1 && area.iter().all(|&a| a >= floor) {
            out.extend((0..tris.len() as u32).map(|t| Piece {
                part,
                triangles: vec![t],
            }));
            continue;
        }
        let by_edge = triangles_by_edge(tris);
        let mut taken = vec![false; tris.len()];
        let mut patches = Vec::new();
        for seed in 0..tris.len() {
            if taken[seed] {
                continue;
            }
            let more = |n, a| n < size || a < floor;
            patches.push(grow(seed as u32, tris, &by_edge, &mut taken, more, area));
        }
        merge_small(&mut patches, tris, &by_edge, area, floor);
        out.extend(
            patches
                .into_iter()
                .filter(|p| !p.is_empty())
                .map(|triangles| Piece { part, triangles }),
        );
    }
    out
}

/// Merges every patch still under `floor` in area (hemmed in by patches
/// grown first) into the patch of its first edge neighbour, in order.
fn merge_small(
    patches: &mut [Vec<u32>],
    tris: &[[u32; 3]],
    by_edge: &HashMap<(u32, u32), Vec<u32>>,
    area: &[f32],
    floor: f32,
) {
    let mut owner = vec![0usize; tris.len()];
    for (i, p) in patches.iter().enumerate() {
        for &t in p {
            owner[t as usize] = i;
        }
    }
    for i in 0..patches.len() {
        let a: f32 = patches[i].iter().map(|&t| area[t as usize]).sum();
        if a >= floor || patches[i].is_empty() {
            continue;
        }
        let neighbour = patches[i].iter().find_map(|&t| {
            let tri = tris[t as usize];
            (0..3).find_map(|k| {
                let (u, v) = (tri[k], tri[(k + 1) % 3]);
                by_edge[&(u.min(v), u.max(v))]
                    .iter()
                    .map(|&n| owner[n as usize])
                    .find(|&o| o != i)
            })
        });
        if let Some(j) = neighbour {
            let moved = std::mem::take(&mut patches[i]);
            for &t in &moved {
                owner[t as usize] = j;
            }
            patches[j].extend(moved);
        }
    }
}

/// The triangles on each undirected edge.
fn triangles_by_edge(tris: &[[u32; 3]]) -> HashMap<(u32, u32), Vec<u32>> {
    let mut by_edge: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    for (i, t) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            by_edge
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push(i as u32);
        }
    }
    by_edge
}

/// A patch grown breadth-first from `seed` over untaken edge neighbours
/// while `more(triangles, area)` holds for what it has taken so far.
fn grow(
    seed: u32,
    tris: &[[u32; 3]],
    by_edge: &HashMap<(u32, u32), Vec<u32>>,
    taken: &mut [bool],
    more: impl Fn(usize, f32) -> bool,
    area: &[f32],
) -> Vec<u32> {
    let mut patch = Vec::new();
    let mut queue = VecDeque::from([seed]);
    taken[seed as usize] = true;
    let mut held = (1usize, area[seed as usize]);
    while let Some(t) = queue.pop_front() {
        patch.push(t);
        if !more(held.0, held.1) {
            continue;
        }
        let tri = tris[t as usize];
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            for &n in &by_edge[&(a.min(b), a.max(b))] {
                if !taken[n as usize] && more(held.0, held.1) {
                    taken[n as usize] = true;
                    held = (held.0 + 1, held.1 + area[n as usize]);
                    queue.push_back(n);
                }
            }
        }
    }
    patch
}

/// Every piece's copies: times and scales from the seeded generator.
///
/// # Errors
/// Zero copies, a bad jitter, or more stamps than `max_copies`.
pub fn stamps(settings: &Settings, range: TimeRange, pieces: usize) -> Result<Vec<PieceStamp>> {
    if settings.copies == 0 {
        return Err(Error::setting("copies", Rule::AtLeast(1), 0));
    }
    let n = settings.copies;
    let total = pieces.saturating_mul(n);
    if total > settings.max_copies {
        return Err(Error::max_copies(
            format!("{pieces} pieces x {n} copies = {total} stamps"),
            settings.max_copies,
            "use a larger {piece_size}, fewer {copies}, or raise {max_copies}",
        ));
    }
    let span = range.to - range.from;
    let mut rng = Rng::new(settings.seed);
    let mut out = Vec::with_capacity(total);
    for piece in 0..pieces as u32 {
        let phase = match settings.timing {
            Timing::Uniform => 0.0,
            Timing::Random => rng.unit(),
        };
        for k in 0..n {
            let u = match settings.timing {
                Timing::Uniform if n == 1 => 0.0,
                Timing::Uniform => k as f32 / (n - 1) as f32,
                Timing::Random => ((phase + k as f32) / n as f32).fract(),
            };
            let scale = if settings.scale_jitter > 0.0 {
                1.0 + settings.scale_jitter * (2.0 * rng.unit() - 1.0)
            } else {
                1.0
            };
            out.push(PieceStamp {
                piece,
                time: range.from + span * u,
                scale,
            });
        }
    }
    Ok(out)
}

/// The closed block over a patch: `pts` are the patch's points (print mm),
/// `tris` its triangles over them, extruded inward by `thickness`, scaled
/// by `scale` about its middle.
///
/// With `rounding` > 0 the block is made printable by construction: the
/// solid returned is a *core*, to be dilated by `rounding` (see
/// [`Solid::rounding`]), so its edges and tips are rounded with that radius
/// and no wall of it is thinner than `2 rounding`. The core is the patch
/// with its rim moved in by `rounding` (`core_inset`) and lowered by
/// `rounding`, extruded by `thickness - 2 rounding`: the dilated block
/// fills the sharp one but for its edges. A patch too small for that is
/// inset by half its inradius only, and a block thinner than `2 rounding`
/// keeps a core a tenth of its thickness, so such blocks grow (by less than
/// `rounding`) instead of vanishing.
pub fn block(pts: &[Vec3], tris: &[[u32; 3]], thickness: f32, scale: f32, rounding: f32) -> Solid {
    let normal: Vec3 = tris
        .iter()
        .map(|t| {
            (pts[t[1] as usize] - pts[t[0] as usize]).cross(pts[t[2] as usize] - pts[t[0] as usize])
        })
        .sum::<Vec3>()
        .normalize_or_zero();
    let n = pts.len() as u32;
    let boundary = boundary_edges(tris);
    let (middle, inset) = core_inset(pts, tris, &boundary, rounding);
    let lowered = rounding.min(0.45 * thickness);
    let depth = thickness - 2.0 * lowered;
    let centre = middle - normal * (lowered + 0.5 * depth);
    let place = |p: Vec3| {
        let p = middle + (p - middle) * inset - normal * lowered;
        centre + (p - centre) * scale
    };
    let mut points: Vec<f32> = Vec::with_capacity(pts.len() * 6);
    for p in pts {
        points.extend(place(*p).to_array());
    }
    for p in pts {
        points.extend(place(*p - normal * depth).to_array());
    }
    let mut triangles = Vec::with_capacity(tris.len() * 6 + 12);
    for t in tris {
        triangles.extend_from_slice(t);
        triangles.extend_from_slice(&[t[2] + n, t[1] + n, t[0] + n]);
    }
    for &(a, b) in &boundary {
        triangles.extend_from_slice(&[b, a, a + n, b, a + n, b + n]);
    }
    Solid {
        points,
        triangles,
        closed: true,
        rounding,
        swept: false,
    }
}

/// Where to shrink the patch about, and by what factor, to move its rim in
/// by `by` (at most half its inradius `2 area / perimeter`): a triangle
/// about its incentre (its edges move in parallel, all by `by`), a larger
/// patch about its centroid.
fn core_inset(pts: &[Vec3], tris: &[[u32; 3]], boundary: &[(u32, u32)], by: f32) -> (Vec3, f32) {
    let p = |i: u32| pts[i as usize];
    let perimeter: f32 = boundary.iter().map(|&(a, b)| p(a).distance(p(b))).sum();
    let (mut area, mut moment) = (0.0f32, Vec3::ZERO);
    for t in tris {
        let [a, b, c] = t.map(p);
        let w = 0.5 * (b - a).cross(c - a).length();
        area += w;
        moment += w * (a + b + c) / 3.0;
    }
    let middle = match tris {
        [[a, b, c]] => {
            let [a, b, c] = [*a, *b, *c].map(p);
            let (la, lb, lc) = (b.distance(c), c.distance(a), a.distance(b));
            (la * a + lb * b + lc * c) / (la + lb + lc).max(f32::MIN_POSITIVE)
        }
        _ if area > 0.0 => moment / area,
        _ => pts.iter().copied().sum::<Vec3>() / pts.len().max(1) as f32,
    };
    let inradius = 2.0 * area / perimeter.max(f32::MIN_POSITIVE);
    if !(by > 0.0 && inradius > 0.0) {
        return (middle, 1.0);
    }
    (middle, 1.0 - by.min(0.5 * inradius) / inradius)
}

/// The patch's boundary edges (directed as its triangles run), in order.
fn boundary_edges(tris: &[[u32; 3]]) -> Vec<(u32, u32)> {
    let directed: std::collections::HashSet<(u32, u32)> = tris
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .collect();
    tris.iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .filter(|&(a, b)| !directed.contains(&(b, a)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::check::check;

    #[test]
    fn a_triangle_block_is_a_closed_prism_of_the_right_volume() {
        let pts = [Vec3::ZERO, Vec3::X * 2.0, Vec3::Y * 2.0];
        let s = block(&pts, &[[0, 1, 2]], 0.5, 1.0, 0.0);
        let r = check(&s.to_mesh());
        assert!(r.printable(), "{r:?}");
        assert!((r.volume - 2.0 * 0.5).abs() < 1e-5, "{}", r.volume);
        // Extruded inward: below the face (normal +z).
        assert!(r.bbox_min[2] < -0.49 && r.bbox_max[2] < 1e-6);
    }

    #[test]
    fn seeded_times_are_reproducible_and_differ_between_seeds() {
        let r = TimeRange { from: 0.0, to: 2.0 };
        let s = Settings::default();
        let a = stamps(&s, r, 100).unwrap();
        assert_eq!(a, stamps(&s, r, 100).unwrap());
        assert_ne!(a, stamps(&Settings { seed: 2, ..s }, r, 100).unwrap());
        assert!(a.iter().all(|st| (0.0..=2.0).contains(&st.time)));
        // Known first values pin the generator across platforms.
        assert_eq!(Rng::new(0).next_u64(), 0xE220_A839_7B1D_CDAF);
        let u = stamps(
            &Settings {
                timing: Timing::Uniform,
                copies: 3,
                ..s
            },
            r,
            2,
        )
        .unwrap();
        assert_eq!(
            u.iter().map(|s| s.time).collect::<Vec<_>>(),
            vec![0.0, 1.0, 2.0, 0.0, 1.0, 2.0]
        );
    }
}
