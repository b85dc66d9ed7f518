//! The one reduced-mesh path: a guaranteed mesh ([`super::solid`])
//! simplified to a tolerance, and kept only when every guarantee of the full
//! mesh is measured on the result.
//!
//! [`reduce`] cuts the mesh into cubes of [`BLOCK_VOXELS`] voxels (a
//! triangle goes with its first vertex) and reduces each on its own, in
//! parallel, with meshoptimizer's edge collapse
//! (`meshopt::simplify_with_locks`, an absolute error, the cube's border
//! locked, collapses onto
//! existing vertices only, so every vertex of the result is a vertex of the
//! full mesh and the cubes meet along the full mesh's own edges), at
//! [`ERROR_SHARE`] of the tolerance. Caps (a corner all but on the
//! opposite edge, left by collapses along a row of nearly straight
//! vertices) are flipped away (`flip_caps`). A cube's result is kept
//! only when:
//! - every edge is wound once each way inside the cube, and its border
//!   edges are the full mesh's there;
//! - every vertex has as many fans as before (a closed fan inside the cube);
//! - no triangle it changed is a sliver (`slivers`: a corner within
//!   [`SLIVER_VOXELS`] of its opposite edge's line);
//! - the two-sided bound, measured: every sample of the result within the
//!   tolerance of the cube's full mesh (each triangle's centroid, its edges
//!   and its inside sampled at most [`SPACING`] voxels apart), and every
//!   vertex and triangle centroid of the cube's full mesh within the
//!   tolerance of its result; exact point-to-triangle distances in `f64`,
//!   each sample's search stopping at the first triangle within the
//!   tolerance, so the figures reported are upper bounds.
//!   The distance to a part of a mesh bounds the distance to the whole, so
//!   the bound holds for the whole mesh.
//!
//! Where the distance fails, the full mesh's vertices under the far
//! triangles and the far vertices are locked and the cube reduced again, up
//! to [`ROUNDS`] times (a failed topology halves the error instead); then
//! the cube keeps its full mesh.
//! The whole is then checked: closed, 2-manifold, outward, no degenerate
//! triangle ([`super::check::check`]), as many bodies and cavities as the full mesh,
//! no pair of triangles crossing or touching (a corner within
//! [`CONTACT_VOXELS`] of another triangle, [`super::intersect`]). Cubes
//! with triangles on a bad edge go back to the full mesh's; cubes with
//! crossing or touching triangles are reduced again with the full mesh's
//! vertices around those locked, and later go back to the full mesh's; the
//! whole is checked again, up to [`TRIES`] times. A result that fails is
//! never returned: [`reduce`] says why, and the caller keeps the full mesh.
//!
//! # Limits
//! - The bound is measured at the samples: between samples it can exceed
//!   the measured figure by at most the distance to the nearest sample
//!   (the distance to a surface changes no faster than the point moves):
//!   half a voxel on the result's sampling, half a triangle of the full
//!   mesh (well under a voxel) the other way.
//! - The crossing test counts a fold (two triangles sharing a corner, the
//!   edge of one opposite it through the other), which meshoptimizer's
//!   refusal of flipped triangles does not rule out, and here contact too:
//!   MeshLab's self-intersection filter (`benches/peers/meshlab_check.py`)
//!   selects a corner on another triangle's edge, which a cap leaves. The
//!   contact test is by distance (a corner within [`CONTACT_VOXELS`]);
//!   edges that touch edge to edge, corner to no corner, are not tested.
//! - Deterministic: meshoptimizer is sequential and the measurements
//!   reduce to maxima, which do not depend on the order.

use glam::DVec3;
use rayon::prelude::*;

use super::TriMesh;
use super::bins::{Bins, BuildKeyHasher};
use super::check::{MeshReport, check};

/// The most samples a voxel apart on the result's triangles: at most this
/// many voxels lie between two samples along an edge or across a face.
pub const SPACING: f64 = 1.0;

/// The share of the budget (in percent) each block aims at.
pub const BUDGET_AIM_PERCENT: usize = 85;

/// Checks of the whole: after each of the first `TRIES - 2`, the blocks
/// with crossing or touching triangles are reduced again keeping the full
/// mesh around them; after the next, they go back to the full mesh's.
pub const TRIES: usize = 4;

/// Two triangles of the result touch when a corner of one is within this
/// many voxels of the other (and it is not their shared corner): contact a
/// slicer or MeshLab takes for a self-intersection.
pub const CONTACT_VOXELS: f64 = 1e-3;

/// What reducing did, as the report gives it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Reduction {
    /// Triangles of the full mesh.
    pub full_triangles: usize,
    /// Triangles written.
    pub triangles: usize,
    /// The tolerance asked for (mm).
    pub tolerance_mm: f64,
    /// The farthest sample of the result from the full mesh (mm).
    pub to_full_mm: f64,
    /// The farthest sample of the full mesh from the result (mm).
    pub from_full_mm: f64,
    /// The volume of the full mesh (mm³).
    pub full_volume_mm3: f64,
    /// Blocks reduced on their own (see [`BLOCK_VOXELS`]).
    pub blocks: usize,
    /// Of those, the blocks written as the full mesh has them (their
    /// reduction failed a check).
    pub blocks_kept_full: usize,
    /// Made by default (a full mesh over the size that asks for one), not
    /// asked for.
    pub unasked: bool,
}

impl Reduction {
    /// The summary line: "reduced 22.1 M triangles to 2.4 M within 0.01 mm
    /// (measured: at most 0.0093 mm to the full mesh, 0.0088 mm from it)".
    /// A reduction made by default says so and how to keep the full mesh.
    pub fn summary(&self) -> String {
        let why = if self.unasked {
            "; meshes this large are reduced unless `tolerance` is 0"
        } else {
            ""
        };
        format!(
            "reduced {} triangles to {} within {} mm (measured: at most {:.4} mm to the full mesh, {:.4} mm from it){why}",
            count(self.full_triangles),
            count(self.triangles),
            self.tolerance_mm as f32,
            self.to_full_mm,
            self.from_full_mm
        )
    }
}

/// A triangle count in words: millions to one decimal, thousands whole.
fn count(n: usize) -> String {
    if n >= 1_000_000 {
        format!("{:.1} M", n as f64 / 1e6)
    } else if n >= 10_000 {
        format!("{} k", n / 1000)
    } else {
        n.to_string()
    }
}

/// What the full mesh is, for `verify`: its bodies and cavities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shape {
    /// Bodies (positive shells).
    pub bodies: usize,
    /// Cavities (negative shells inside a body).
    pub cavities: usize,
}

/// What is asked of [`reduce`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ask {
    /// Every point of the result within this of the full mesh and the
    /// full mesh within it of the result (mm).
    pub tolerance: f64,
    /// At most this many triangles, if given.
    pub budget: Option<usize>,
    /// The voxel (mm): samples are [`SPACING`] voxels apart.
    pub voxel: f64,
}

/// A reduced mesh and its measured facts.
pub struct Reduced {
    /// The mesh.
    pub mesh: TriMesh,
    /// Its check.
    pub facts: MeshReport,
    /// What reducing did.
    pub reduction: Reduction,
}

/// Reduces `full` (a closed, 2-manifold, outward mesh of `shape`) as `ask`
/// says, verified (see the module documentation); `Err` with why when the
/// whole fails or, with a budget, when the verified result is over it
/// (then with its triangle count).
pub fn reduce(full: &TriMesh, shape: Shape, ask: &Ask) -> Result<Reduced, Failed> {
    let blocks = blocks_of(full, BLOCK_VOXELS * ask.voxel);
    // Each block aims at its share of the budget less a margin for the
    // blocks whose reduction fails a check and stay as they were.
    let share = |n: usize| {
        ask.budget.map_or(0, |b| {
            (3 * n * b * BUDGET_AIM_PERCENT).div_ceil(100 * full.triangles.len().max(1))
        })
    };
    let redo = |k: usize, boxes: &[Region]| {
        reduce_block(full, &blocks[k], ask, share(blocks[k].len()), boxes)
    };
    let mut done: Vec<Block> = (0..blocks.len())
        .into_par_iter()
        .map(|k| redo(k, &[]))
        .collect();
    let mut locked: Vec<Vec<Region>> = vec![Vec::new(); blocks.len()];
    let mut why = String::new();
    for attempt in 0..TRIES {
        let (mesh, owner) = assemble(full, &done);
        let facts = check(&mesh);
        if let Some(f) = facts.failure() {
            // Blocks that joined badly along their borders go back to the
            // full mesh's.
            let bad = triangles_on_bad_edges(&mesh);
            why = f;
            if bad.is_empty() {
                break;
            }
            for t in bad {
                let k = owner[t as usize] as usize;
                done[k] = Block::original(full, &blocks[k]);
            }
            continue;
        }
        if (facts.bodies, facts.cavities) != (shape.bodies, shape.cavities) {
            why = format!(
                "{} bodies and {} cavities, not the full mesh's {} and {}",
                facts.bodies, facts.cavities, shape.bodies, shape.cavities
            );
            break;
        }
        let Some(pairs) = crossing_or_touching(&mesh, &owner, &done, ask) else {
            why = "triangles too crowded to test for crossings".into();
            break;
        };
        if pairs.is_empty() {
            return finished(full, mesh, facts, &done, ask);
        }
        why = format!("{} pairs of triangles cross or touch", pairs.len());
        // The blocks of crossing or touching triangles are reduced again
        // with the full mesh kept there, then, late, go back to the full
        // mesh's.
        let again = blocks_to_mend(&mesh, &owner, &pairs, &mut locked, 2.0 * ask.tolerance);
        let redone: Vec<Block> = if attempt + 2 < TRIES {
            again.par_iter().map(|&k| redo(k, &locked[k])).collect()
        } else {
            again
                .iter()
                .map(|&k| Block::original(full, &blocks[k]))
                .collect()
        };
        for (&k, b) in again.iter().zip(redone) {
            done[k] = b;
        }
    }
    Err(Failed {
        why,
        smallest: None,
    })
}

/// The blocks (in order) of the triangles of `pairs` (`owner` has each
/// triangle's), each with the region around its pair added to its
/// `locked` ones: the pair's box grown by `margin`.
fn blocks_to_mend(
    mesh: &TriMesh,
    owner: &[u32],
    pairs: &[[u32; 2]],
    locked: &mut [Vec<Region>],
    margin: f64,
) -> Vec<usize> {
    let mut again = Vec::new();
    for p in pairs {
        let region = Region::around(mesh, p, margin);
        for &t in p {
            let k = owner[t as usize] as usize;
            locked[k].push(region);
            again.push(k);
        }
    }
    again.sort_unstable();
    again.dedup();
    again
}

/// The pairs of triangles of `mesh` (of the blocks `done`, each
/// triangle's in `owner`) that cross or touch, but for the full mesh's own
/// contacts (both in blocks kept full), which are not the reduction's to
/// mend (its own crossings are kept: a result with none has no crossing);
/// `None` when too crowded to test.
fn crossing_or_touching(
    mesh: &TriMesh,
    owner: &[u32],
    done: &[Block],
    ask: &Ask,
) -> Option<Vec<[u32; 2]>> {
    let budget = super::intersect::pair_budget(mesh.triangles.len());
    let contact = CONTACT_VOXELS * ask.voxel;
    let mut pairs =
        super::intersect::crossing_or_touching_pairs_within(mesh, 10_000, budget, contact)?;
    let reduced = |t: u32| done[owner[t as usize] as usize].reduced;
    pairs.retain(|p| p.iter().any(|&t| reduced(t)) || super::intersect::crosses(mesh, *p));
    Some(pairs)
}

/// A box (mm) where a block's reduction keeps the full mesh: its vertices
/// there are locked.
#[derive(Debug, Clone, Copy)]
struct Region {
    lo: DVec3,
    hi: DVec3,
}

impl Region {
    /// The box of the triangles `pair` of `mesh`, grown by `margin`.
    fn around(mesh: &TriMesh, pair: &[u32; 2], margin: f64) -> Self {
        let corners = pair
            .iter()
            .flat_map(|&t| mesh.triangles[t as usize])
            .map(|i| DVec3::from(mesh.positions[i as usize].map(f64::from)));
        let (lo, hi) = corners.fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), q| {
            (lo.min(q), hi.max(q))
        });
        Self {
            lo: lo - DVec3::splat(margin),
            hi: hi + DVec3::splat(margin),
        }
    }

    fn holds(&self, q: DVec3) -> bool {
        q.cmpge(self.lo).all() && q.cmple(self.hi).all()
    }
}

/// The reduction of `full` to the verified `mesh` made of `done`, or
/// `Err` when it is over the budget.
fn finished(
    full: &TriMesh,
    mesh: TriMesh,
    facts: MeshReport,
    done: &[Block],
    ask: &Ask,
) -> Result<Reduced, Failed> {
    if let Some(n) = ask.budget.filter(|&n| mesh.triangles.len() > n) {
        return Err(Failed {
            why: format!(
                "{} triangles within {} mm, more than {n}",
                mesh.triangles.len(),
                ask.tolerance
            ),
            smallest: Some(mesh.triangles.len()),
        });
    }
    let reduction = Reduction {
        full_triangles: full.triangles.len(),
        triangles: mesh.triangles.len(),
        tolerance_mm: ask.tolerance,
        to_full_mm: done.iter().map(|b| b.to_full).fold(0.0, f64::max),
        from_full_mm: done.iter().map(|b| b.from_full).fold(0.0, f64::max),
        full_volume_mm3: volume(full),
        blocks_kept_full: done.iter().filter(|b| !b.reduced).count(),
        blocks: done.len(),
        unasked: false,
    };
    Ok(Reduced {
        mesh,
        facts,
        reduction,
    })
}

/// The edge (in voxels) of the cubes the mesh is reduced in, each on its
/// own with its border kept.
pub const BLOCK_VOXELS: f64 = 24.0;

/// The triangles of `full` by the cube of edge `edge` their first vertex is
/// in, cubes in order of their coordinates.
fn blocks_of(full: &TriMesh, edge: f64) -> Vec<Vec<u32>> {
    let key = |t: &[u32; 3]| {
        let p = full.positions[t[0] as usize];
        let c = p.map(|x| ((f64::from(x) / edge).floor() as i64 + (1 << 20)) as u64);
        (c[2] << 42) | (c[1] << 21) | c[0]
    };
    let mut keyed: Vec<(u64, u32)> = full
        .triangles
        .par_iter()
        .enumerate()
        .map(|(i, t)| (key(t), i as u32))
        .collect();
    keyed.par_sort_unstable();
    keyed
        .chunk_by(|a, b| a.0 == b.0)
        .map(|run| run.iter().map(|e| e.1).collect())
        .collect()
}

/// One block's triangles as written (in the full mesh's vertex indices)
/// and how far they are measured from the full mesh's, both ways.
struct Block {
    triangles: Vec<[u32; 3]>,
    reduced: bool,
    to_full: f64,
    from_full: f64,
}

impl Block {
    /// The block as it is in the full mesh.
    fn original(full: &TriMesh, tris: &[u32]) -> Self {
        Self {
            triangles: tris.iter().map(|&t| full.triangles[t as usize]).collect(),
            reduced: false,
            to_full: 0.0,
            from_full: 0.0,
        }
    }
}

/// The blocks' triangles as one mesh over the vertices they use, and the
/// block of each triangle.
fn assemble(full: &TriMesh, done: &[Block]) -> (TriMesh, Vec<u32>) {
    let indices: Vec<u32> = done
        .iter()
        .flat_map(|b| b.triangles.iter().flatten().copied())
        .collect();
    let owner = done
        .iter()
        .enumerate()
        .flat_map(|(k, b)| std::iter::repeat_n(k as u32, b.triangles.len()))
        .collect();
    (compact(full, &indices), owner)
}

/// Reduces the block `tris` of `full` with its border locked (to `target`
/// indices, 0 for none) at [`ERROR_SHARE`] of the tolerance, keeping the
/// result once its topology and two-sided distance pass. Where the distance
/// fails, the full mesh's vertices there are locked and the block reduced
/// again, up to [`ROUNDS`] times (a failed topology halves the error
/// instead); the original block when no round passes or a round locks
/// nothing new. The full mesh's vertices in the regions `keep` are locked
/// from the start.
fn reduce_block(full: &TriMesh, tris: &[u32], ask: &Ask, target: usize, keep: &[Region]) -> Block {
    let (before, global) = local_mesh(full, tris);
    let indices: Vec<u32> = before.triangles.iter().flatten().copied().collect();
    let bytes = meshopt::utilities::typed_to_bytes(&before.positions);
    let Ok(vertices) = meshopt::VertexDataAdapter::new(bytes, 12, 0) else {
        return Block::original(full, tris);
    };
    let bins = Bins::new(&before, 0.0, 1.5);
    let topology = Topology::of(&before);
    let mut lock: Vec<bool> = before
        .positions
        .iter()
        .map(|p| keep.iter().any(|r| r.holds(DVec3::from(p.map(f64::from)))))
        .collect();
    let mut error = ERROR_SHARE * ask.tolerance;
    for _ in 0..ROUNDS {
        let options =
            meshopt::SimplifyOptions::ErrorAbsolute | meshopt::SimplifyOptions::LockBorder;
        let out = meshopt::simplify_with_locks(
            &indices,
            &vertices,
            &lock,
            target,
            error as f32,
            options,
            None,
        );
        if out.len() == indices.len() {
            break;
        }
        let mut after = TriMesh {
            positions: before.positions.clone(),
            triangles: out.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        };
        flip_caps(&mut after, SLIVER_VOXELS * ask.voxel);
        if !topology.kept_by(&after) {
            error *= 0.5;
            continue;
        }
        let far = distances(&before, &after, &bins, &topology, ask);
        if far.passes() {
            return Block {
                triangles: after
                    .triangles
                    .iter()
                    .map(|t| t.map(|i| global[i as usize]))
                    .collect(),
                reduced: true,
                to_full: far.to_full,
                from_full: far.from_full,
            };
        }
        // Wider, a voxel at a time, until something new is locked.
        let grown = (0..GROWTH).map(|k| 2.0 * ask.tolerance + k as f64 * ask.voxel);
        if !grown
            .into_iter()
            .any(|m| far.lock_misses(&before, &bins, m, &mut lock))
        {
            break;
        }
    }
    Block::original(full, tris)
}

/// The share of the tolerance meshoptimizer is given as its error: its
/// error is a quadric's, a weighted mean of squared distances to the
/// original planes, which the farthest point of a collapse can exceed;
/// at half the tolerance most blocks pass at the first round and reduce
/// further than at the whole (measured on CesiumMan: 3.5 times fewer
/// triangles against 2.1 at 0.2 voxel).
pub const ERROR_SHARE: f64 = 0.5;

/// The margins (twice the tolerance, then a voxel more each) tried around
/// a block's misses until one locks a vertex not locked before.
pub const GROWTH: usize = 4;

/// Reductions of a block tried, each with more of its vertices locked.
pub const ROUNDS: usize = 6;

/// The block `tris` of `full` as a mesh of its own vertices, and each
/// vertex's index in `full`.
fn local_mesh(full: &TriMesh, tris: &[u32]) -> (TriMesh, Vec<u32>) {
    let mut local: std::collections::HashMap<u32, u32, BuildKeyHasher> =
        std::collections::HashMap::with_capacity_and_hasher(tris.len(), BuildKeyHasher::default());
    let mut global = Vec::new();
    let triangles = tris
        .iter()
        .map(|&t| {
            full.triangles[t as usize].map(|v| {
                *local.entry(v).or_insert_with(|| {
                    global.push(v);
                    (global.len() - 1) as u32
                })
            })
        })
        .collect();
    let positions = global.iter().map(|&v| full.positions[v as usize]).collect();
    (
        TriMesh {
            positions,
            triangles,
        },
        global,
    )
}

/// Directed edges of triangles, `a` to `b` packed in one word.
fn directed(tris: &[[u32; 3]]) -> Vec<u64> {
    let mut e: Vec<u64> = tris
        .iter()
        .flat_map(|t| (0..3).map(move |k| (u64::from(t[k]) << 32) | u64::from(t[(k + 1) % 3])))
        .collect();
    e.sort_unstable();
    e
}

/// The fans of each vertex: how many runs of triangles around it (a run
/// ends at an edge no other triangle of `tris` shares), a closed fan one.
fn fans(tris: &[[u32; 3]], vertices: usize) -> Vec<u32> {
    // Corner (v, a, b): around v, a is followed by b.
    let mut corners: Vec<[u32; 3]> = tris
        .iter()
        .flat_map(|t| (0..3).map(move |k| [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]))
        .collect();
    corners.sort_unstable();
    let mut count = vec![0u32; vertices];
    for run in corners.chunk_by(|x, y| x[0] == y[0]) {
        count[run[0][0] as usize] = fans_around(run);
    }
    count
}

/// The runs among one vertex's corners `(v, a, b)` (sorted, no two with the
/// same `a`), each corner followed by the one whose `a` is its `b`: open
/// runs from the corners no other leads to, then the closed ones left.
fn fans_around(run: &[[u32; 3]]) -> u32 {
    let next = |i: usize| run.binary_search_by(|c| c[1].cmp(&run[i][2])).ok();
    let mut seen = vec![false; run.len()];
    let walk = |mut i: usize, seen: &mut [bool]| {
        while !seen[i] {
            seen[i] = true;
            match next(i) {
                Some(j) => i = j,
                None => break,
            }
        }
    };
    let mut count = 0;
    for i in 0..run.len() {
        if !run.iter().any(|c| c[2] == run[i][1]) {
            walk(i, &mut seen);
            count += 1;
        }
    }
    for i in 0..run.len() {
        if !seen[i] {
            walk(i, &mut seen);
            count += 1;
        }
    }
    count
}

/// What a block's reduction must keep of its full mesh: its border edges
/// and each vertex's fans, and its triangles (each turned to start at its
/// lowest vertex, sorted) to tell the unchanged ones.
struct Topology {
    border: Vec<u64>,
    fans: Vec<u32>,
    triangles: Vec<[u32; 3]>,
}

impl Topology {
    fn of(before: &TriMesh) -> Self {
        let mut triangles: Vec<[u32; 3]> = before.triangles.iter().map(|&t| turned(t)).collect();
        triangles.sort_unstable();
        Self {
            border: border(&directed(&before.triangles)),
            fans: fans(&before.triangles, before.positions.len()),
            triangles,
        }
    }

    /// Whether the reduced block `after` keeps it: each interior edge of
    /// two triangles winding both ways, the same border edges, no vertex
    /// with more or fewer fans than before.
    fn kept_by(&self, after: &TriMesh) -> bool {
        let new = directed(&after.triangles);
        if new.windows(2).any(|w| w[0] == w[1]) || border(&new) != self.border {
            return false;
        }
        let f = fans(&after.triangles, self.fans.len());
        f.iter().zip(&self.fans).all(|(&n, &o)| n == 0 || n == o)
    }

    /// Whether `t` is a triangle of the full block, wound the same way.
    fn has(&self, t: [u32; 3]) -> bool {
        self.triangles.binary_search(&turned(t)).is_ok()
    }
}

/// `t` turned to start at its lowest vertex (the same triangle, wound the
/// same way).
fn turned(t: [u32; 3]) -> [u32; 3] {
    let k = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
    [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
}

/// The edges of the sorted directed `edges` that no edge runs back along.
fn border(edges: &[u64]) -> Vec<u64> {
    let has = |x: u64| edges.binary_search(&x).is_ok();
    edges
        .iter()
        .copied()
        .filter(|&x| !has(x.rotate_left(32)))
        .collect()
}

/// The triangles of `triangles` (over the vertices of `mesh`) with a
/// corner nearer than `height` to the line of the edge opposite it: a
/// collapse along a row of nearly straight vertices can leave one (a cap
/// with its corner all but on its long edge), and the triangles beside it
/// then touch at that corner, which MeshLab's self-intersection filter
/// selects.
fn slivers(triangles: &[[u32; 3]], mesh: &TriMesh, height: f64) -> Vec<[u32; 3]> {
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    let thin = |t: &&[u32; 3]| {
        let v = t.map(p);
        let twice_area = (v[1] - v[0]).cross(v[2] - v[0]).length();
        let longest = (0..3)
            .map(|k| v[k].distance(v[(k + 1) % 3]))
            .fold(0.0, f64::max);
        twice_area < height * longest
    };
    triangles.iter().filter(thin).copied().collect()
}

/// Flips the long edge of every cap of `mesh` (a triangle with a corner
/// nearer than `height` to its opposite edge, between that edge's ends)
/// with the triangle across it, when that makes no edge twice: the cap and
/// its neighbour become two triangles that meet at the cap's corner, which
/// cover what they covered to within `height`. Caps whose long edge has no
/// triangle across it in `mesh` (a block's border) stay.
fn flip_caps(mesh: &mut TriMesh, height: f64) {
    type Edges = std::collections::HashMap<(u32, u32), usize, BuildKeyHasher>;
    let mut edges: Edges =
        Edges::with_capacity_and_hasher(3 * mesh.triangles.len(), BuildKeyHasher::default());
    for (i, t) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            edges.insert((t[k], t[(k + 1) % 3]), i);
        }
    }
    for i in 0..mesh.triangles.len() {
        let Some([a, b, c]) = cap(mesh, mesh.triangles[i], height) else {
            continue;
        };
        let Some(&j) = edges.get(&(b, a)) else {
            continue;
        };
        let u = mesh.triangles[j];
        let d = u[(u.iter().position(|&v| v == b).unwrap_or(0) + 2) % 3];
        if d == c || edges.contains_key(&(c, d)) || edges.contains_key(&(d, c)) {
            continue;
        }
        for t in [[a, b, c], u] {
            for e in 0..3 {
                edges.remove(&(t[e], t[(e + 1) % 3]));
            }
        }
        mesh.triangles[i] = [c, a, d];
        mesh.triangles[j] = [c, d, b];
        for k in [i, j] {
            let t = mesh.triangles[k];
            for e in 0..3 {
                edges.insert((t[e], t[(e + 1) % 3]), k);
            }
        }
    }
}

/// `t` turned so that its third corner is a cap's (nearer than `height` to
/// the first two's edge, between them), if it has one.
fn cap(mesh: &TriMesh, t: [u32; 3], height: f64) -> Option<[u32; 3]> {
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    (0..3).find_map(|k| {
        let r = [t[k], t[(k + 1) % 3], t[(k + 2) % 3]];
        let [a, b, c] = r.map(p);
        let ab = b - a;
        let s = (c - a).dot(ab) / ab.length_squared().max(f64::MIN_POSITIVE);
        let twice_area = ab.cross(c - a).length();
        (s > 0.0 && s < 1.0 && twice_area < height * ab.length()).then_some(r)
    })
}

/// Corners nearer than this many voxels to their opposite edge's line make
/// a sliver (see `slivers`), which a block's reduction does not keep.
pub const SLIVER_VOXELS: f64 = 1e-2;

/// How far a reduced block is measured from its full mesh both ways, and
/// where it is farther than the tolerance or left a sliver.
struct Distances {
    to_full: f64,
    from_full: f64,
    /// Triangles of the result with a sample past the tolerance, and its
    /// slivers.
    far_triangles: Vec<[u32; 3]>,
    /// Vertices of the full mesh past the tolerance from the result (or
    /// with a triangle whose centroid is).
    far_vertices: Vec<u32>,
}

/// The two-sided distance of the reduced block `after` from `before`
/// (binned in `bins`), sampled as the module documentation says.
fn distances(
    before: &TriMesh,
    after: &TriMesh,
    bins: &Bins,
    topology: &Topology,
    ask: &Ask,
) -> Distances {
    let tol = ask.tolerance;
    let changed: Vec<[u32; 3]> = after
        .triangles
        .iter()
        .copied()
        .filter(|&t| !topology.has(t))
        .collect();
    let (to_full, mut far_triangles) =
        farthest_of_result(&changed, before, bins, tol, SPACING * ask.voxel);
    far_triangles.extend(slivers(&changed, before, SLIVER_VOXELS * ask.voxel));
    let (from_full, far_vertices) = farthest_of_full(before, after, tol);
    Distances {
        to_full,
        from_full,
        far_triangles,
        far_vertices,
    }
}

impl Distances {
    /// Whether the result is within the tolerance both ways, with no
    /// sliver.
    fn passes(&self) -> bool {
        self.far_triangles.is_empty() && self.far_vertices.is_empty()
    }

    /// Locks the vertices of `before` (binned in `bins`) where the result
    /// missed: the far full vertices, and every full vertex in the box
    /// (grown by twice `tol`) of a far triangle of the result, so that the
    /// next round keeps the full mesh there; whether any was not locked
    /// before.
    fn lock_misses(&self, before: &TriMesh, bins: &Bins, margin: f64, lock: &mut [bool]) -> bool {
        let mut more = false;
        let mut set = |v: u32| {
            more |= !lock[v as usize];
            lock[v as usize] = true;
        };
        for &v in &self.far_vertices {
            set(v);
        }
        let p = |i: u32| DVec3::from(before.positions[i as usize].map(f64::from));
        for t in &self.far_triangles {
            let v = t.map(p);
            let lo = v[0].min(v[1]).min(v[2]) - DVec3::splat(margin);
            let hi = v[0].max(v[1]).max(v[2]) + DVec3::splat(margin);
            bins.for_each_near(lo, hi, |f| {
                for i in before.triangles[f as usize] {
                    let q = p(i);
                    if q.cmpge(lo).all() && q.cmple(hi).all() {
                        set(i);
                    }
                }
            });
        }
        more
    }
}

/// Why [`reduce`] kept no result.
#[derive(Debug, Clone, PartialEq)]
pub struct Failed {
    /// In words.
    pub why: String,
    /// With a budget: the triangles of a result that passed, over it.
    pub smallest: Option<usize>,
}

/// The triangles of `mesh` on an edge that is not shared by exactly two
/// triangles winding it both ways.
fn triangles_on_bad_edges(mesh: &TriMesh) -> Vec<u32> {
    let key = |a: u32, b: u32| (u64::from(a) << 32) | u64::from(b);
    let mut e: Vec<(u64, u32)> = mesh
        .triangles
        .par_iter()
        .enumerate()
        .flat_map_iter(|(i, t)| (0..3).map(move |k| (key(t[k], t[(k + 1) % 3]), i as u32)))
        .collect();
    e.par_sort_unstable();
    let keys: Vec<u64> = e.iter().map(|x| x.0).collect();
    let count = |x: u64| {
        let lo = keys.partition_point(|&k| k < x);
        keys[lo..].iter().take_while(|&&k| k == x).count()
    };
    let mut bad: Vec<u32> = e
        .par_iter()
        .filter(|(x, _)| count(*x) != 1 || count(x.rotate_left(32)) != 1)
        .map(|x| x.1)
        .collect();
    bad.sort_unstable();
    bad.dedup();
    bad
}

/// The enclosed volume of a closed mesh (its signed tetrahedra summed).
fn volume(mesh: &TriMesh) -> f64 {
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    // Fixed chunks summed in order: the same figure on any number of threads.
    let parts: Vec<f64> = mesh
        .triangles
        .par_chunks(1 << 16)
        .map(|c| {
            c.iter()
                .map(|t| {
                    let [a, b, c] = t.map(p);
                    a.dot(b.cross(c)) / 6.0
                })
                .sum()
        })
        .collect();
    parts.iter().sum()
}

/// The triangles of `indices` over the vertices of `full` they use, in
/// their first use's order.
fn compact(full: &TriMesh, indices: &[u32]) -> TriMesh {
    let mut map = vec![u32::MAX; full.positions.len()];
    let mut positions = Vec::new();
    let triangles = indices
        .chunks_exact(3)
        .map(|t| {
            [t[0], t[1], t[2]].map(|i| {
                let m = &mut map[i as usize];
                if *m == u32::MAX {
                    *m = positions.len() as u32;
                    positions.push(full.positions[i as usize]);
                }
                *m
            })
        })
        .collect();
    TriMesh {
        positions,
        triangles,
    }
}

/// The distance from `q` to the nearest triangle of `mesh` (binned in
/// `bins`) among those in the cells within `reach` of it, stopping at the
/// first within `enough`; infinite when none is listed there. The triangle
/// in `hint` (the last search's find, as samples come in order along a
/// triangle) is tried first, and the find is left there.
fn distance(
    q: DVec3,
    mesh: &TriMesh,
    bins: &Bins,
    (reach, enough): (f64, f64),
    hint: &std::cell::Cell<u32>,
) -> f64 {
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    let to = |t: u32| {
        let [a, b, c] = mesh.triangles[t as usize].map(p);
        point_triangle(q, a, b, c)
    };
    let first = mesh
        .triangles
        .get(hint.get() as usize)
        .map_or(f64::INFINITY, |_| to(hint.get()));
    if first <= enough {
        return first;
    }
    let mut best = first;
    let r = DVec3::splat(reach);
    bins.until_near(q, q - r, q + r, |t| {
        best = best.min(to(t));
        if best <= enough {
            hint.set(t);
        }
        best <= enough
    });
    best
}

/// The farthest sample of `triangles` (over the vertices of `full`, the
/// result's triangles that are not `full`'s) from `full`, counted up to
/// twice `tol` (a figure past that is twice `tol`), and the triangles with
/// a sample past `tol`: each triangle's centroid, the inside points of its
/// edges (each edge once) and of its face, at most `spacing` apart. A
/// sample's search stops at the first triangle within `tol` (its own
/// cell's first), so the figure is an upper bound of the farthest sample's
/// distance: exact only past `tol`, where it fails.
fn farthest_of_result(
    triangles: &[[u32; 3]],
    full: &TriMesh,
    bins: &Bins,
    tol: f64,
    spacing: f64,
) -> (f64, Vec<[u32; 3]>) {
    let p = |i: u32| DVec3::from(full.positions[i as usize].map(f64::from));
    let hint = std::cell::Cell::new(0);
    let far = |q: DVec3| distance(q, full, bins, (2.0 * tol, tol), &hint).min(2.0 * tol);
    let mut worst_of_all = 0.0f64;
    let mut misses = Vec::new();
    for t in triangles {
        let mut worst = 0.0f64;
        let v = t.map(p);
        let longest = (0..3)
            .map(|k| v[k].distance(v[(k + 1) % 3]))
            .fold(0.0, f64::max);
        let n = ((longest / spacing).ceil() as usize).max(3);
        worst = worst.max(far((v[0] + v[1] + v[2]) / 3.0));
        for k in 0..3 {
            if t[k] < t[(k + 1) % 3] {
                for i in 1..n {
                    let s = i as f64 / n as f64;
                    worst = worst.max(far(v[k].lerp(v[(k + 1) % 3], s)));
                }
            }
        }
        for i in 1..n {
            for j in 1..n - i {
                let (a, b) = (i as f64 / n as f64, j as f64 / n as f64);
                worst = worst.max(far(v[0] * (1.0 - a - b) + v[1] * a + v[2] * b));
            }
        }
        if worst > tol {
            misses.push(*t);
        }
        worst_of_all = worst_of_all.max(worst);
    }
    (worst_of_all, misses)
}

/// The farthest vertex or triangle centroid of `full` from `mesh`, counted
/// as in [`farthest_of_result`]; a vertex `mesh` keeps and the centroid of
/// a triangle it keeps are on it, and are not searched.
/// The far vertices come back too: those past `tol`, and the corners of
/// the triangles whose centroid is.
fn farthest_of_full(full: &TriMesh, mesh: &TriMesh, tol: f64) -> (f64, Vec<u32>) {
    let bins = Bins::new(mesh, 0.0, 1.0);
    let hint = std::cell::Cell::new(0);
    let far = |q: DVec3| distance(q, mesh, &bins, (2.0 * tol, tol), &hint).min(2.0 * tol);
    let p = |i: u32| DVec3::from(full.positions[i as usize].map(f64::from));
    let mut kept_vertex = vec![false; full.positions.len()];
    for &v in mesh.triangles.iter().flatten() {
        kept_vertex[v as usize] = true;
    }
    let mut kept: Vec<[u32; 3]> = mesh.triangles.iter().map(|&t| turned(t)).collect();
    kept.sort_unstable();
    let mut worst = 0.0f64;
    let mut misses = Vec::new();
    for i in (0..full.positions.len() as u32).filter(|&i| !kept_vertex[i as usize]) {
        let d = far(p(i));
        if d > tol {
            misses.push(i);
        }
        worst = worst.max(d);
    }
    let removed = full
        .triangles
        .iter()
        .filter(|&&t| kept.binary_search(&turned(t)).is_err());
    for t in removed {
        let [a, b, c] = t.map(p);
        let d = far((a + b + c) / 3.0);
        if d > tol {
            misses.extend(t);
        }
        worst = worst.max(d);
    }
    (worst, misses)
}

/// The distance from `q` to the triangle `a b c` (Ericson's closest point
/// by Voronoi regions).
pub fn point_triangle(q: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (ab, ac, aq) = (b - a, c - a, q - a);
    let (d1, d2) = (ab.dot(aq), ac.dot(aq));
    if d1 <= 0.0 && d2 <= 0.0 {
        return aq.length();
    }
    let bq = q - b;
    let (d3, d4) = (ab.dot(bq), ac.dot(bq));
    if d3 >= 0.0 && d4 <= d3 {
        return bq.length();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return q.distance(a + ab * (d1 / (d1 - d3)));
    }
    let cq = q - c;
    let (d5, d6) = (ab.dot(cq), ac.dot(cq));
    if d6 >= 0.0 && d5 <= d6 {
        return cq.length();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return q.distance(a + ac * (d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return q.distance(b + (c - b) * w);
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        // Degenerate: the nearest of its corners.
        return aq.length().min(bq.length()).min(cq.length());
    }
    let (v, w) = (vb / denom, vc / denom);
    q.distance(a + ab * v + ac * w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat square fan (corners 0-3, centre 5) over a row 0-4-1, 4
    /// lifted by `lift` off the line 0-1, the triangle 0 1 4 on it, and
    /// the triangle 1 0 6 across the edge 0-1.
    fn square_with_a_row(lift: f32) -> TriMesh {
        TriMesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [2.0, 0.0, 0.0],
                [2.0, 2.0, 0.0],
                [0.0, 2.0, 0.0],
                [1.0, lift, 0.0],
                [1.0, 1.0, 0.0],
                [1.0, -1.0, 0.0],
            ],
            triangles: vec![
                [0, 1, 4],
                [1, 0, 6],
                [1, 5, 4],
                [4, 5, 0],
                [1, 2, 5],
                [2, 3, 5],
                [3, 0, 5],
            ],
        }
    }

    #[test]
    fn a_cap_is_flipped_into_two_triangles_meeting_at_its_corner() {
        let mut m = square_with_a_row(1e-4);
        let area = |m: &TriMesh| -> f64 {
            let p = |i: u32| DVec3::from(m.positions[i as usize].map(f64::from));
            m.triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(p);
                    (b - a).cross(c - a).z / 2.0
                })
                .sum()
        };
        let before = area(&m);
        assert_eq!(slivers(&m.triangles, &m, 1e-2).len(), 1, "the cap 0 1 4");
        flip_caps(&mut m, 1e-2);
        assert!(
            slivers(&m.triangles, &m, 1e-2).is_empty(),
            "{:?}",
            m.triangles
        );
        assert_eq!(m.triangles[..2], [[4, 0, 6], [4, 6, 1]]);
        let edges = directed(&m.triangles);
        assert!(
            edges.windows(2).all(|w| w[0] != w[1]),
            "each edge once a way"
        );
        assert!(
            (area(&m) - before).abs() < 1e-12,
            "{} against {before}",
            area(&m)
        );
        // With nothing across the cap's long edge (a block's border), the
        // cap stays.
        let mut open = square_with_a_row(1e-4);
        open.triangles.remove(1);
        let kept = open.triangles.clone();
        flip_caps(&mut open, 1e-2);
        assert_eq!(open.triangles, kept);
        // A corner well off the edge is no cap.
        let mut fine = square_with_a_row(0.5);
        let kept = fine.triangles.clone();
        flip_caps(&mut fine, 1e-2);
        assert_eq!(fine.triangles, kept);
    }

    #[test]
    fn fans_count_a_bowtie_twice_and_a_disc_once() {
        let disc = square_with_a_row(0.5);
        let f = fans(&disc.triangles, 7);
        assert_eq!(f[5], 1, "the centre's closed fan");
        assert_eq!(f[0], 1, "a corner's open run");
        // Two fans of vertex 0 that meet only there.
        let bowtie = [[0, 1, 2], [0, 2, 3], [0, 4, 5], [0, 5, 6]];
        assert_eq!(fans(&bowtie, 7)[0], 2);
        // Two closed fans around one vertex (two cones tip to tip).
        let cones = [
            [0, 1, 2],
            [0, 2, 3],
            [0, 3, 1],
            [0, 5, 4],
            [0, 6, 5],
            [0, 4, 6],
        ];
        assert_eq!(fans(&cones, 7)[0], 2);
    }

    #[test]
    fn point_triangle_distances() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        let d = |q: [f64; 3]| point_triangle(DVec3::from(q), a, b, c);
        assert!((d([0.25, 0.25, 2.0]) - 2.0).abs() < 1e-12);
        assert!((d([-1.0, -1.0, 0.0]) - 2f64.sqrt()).abs() < 1e-12);
        assert!((d([0.5, -3.0, 4.0]) - 5.0).abs() < 1e-12);
        assert!((d([1.0, 1.0, 0.0]) - 0.5f64.sqrt()).abs() < 1e-12);
        assert!((d([3.0, 0.0, 0.0]) - 2.0).abs() < 1e-12);
    }
}
