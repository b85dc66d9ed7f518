//! The one reduced-mesh path: a guaranteed mesh ([`super::solid`])
//! simplified to a tolerance, and kept only when every guarantee of the full
//! mesh is measured on the result.
//!
//! [`reduce`] runs two passes. The first cuts the mesh into cubes of
//! [`BLOCK_VOXELS`] voxels (a triangle goes with its first vertex) and
//! reduces each on its own, in parallel, with meshoptimizer's edge
//! collapse (`meshopt::simplify_with_update`: an absolute error, the
//! cube's border locked so that the cubes meet along the full mesh's own
//! edges, each vertex left inside the cube moved to its quadric's best
//! place) at [`ERROR_SHARE`] of the tolerance. Its border keeps the full
//! mesh's triangles along every cube face, a large share of its result, so
//! the second pass reduces that result again in cubes shifted by half a
//! cube, where the old faces run through the middle; only the first's
//! vertices within [`SEAM_VOXELS`] of its cube faces may change, and every
//! measurement is against the full mesh, not the first's result, so the
//! tolerance does not add up. Caps (a corner all but on the
//! opposite edge, left by collapses along a row of nearly straight
//! vertices) are flipped away (`flip_caps`). A cube's result is kept
//! only when:
//! - every edge is wound once each way inside the cube, and its border
//!   edges are the pass's source's there;
//! - every vertex has as many fans as before (a closed fan inside the cube);
//! - no triangle it changed is a sliver (`slivers`: a corner within
//!   [`SLIVER_VOXELS`] of its opposite edge's line);
//! - the two-sided bound, measured: every sample of the triangles it
//!   changed within the tolerance of the full mesh (each triangle's
//!   centroid, its edges sampled at most the tolerance apart, its inside at
//!   most [`SPACING`] voxels apart), and every vertex and triangle
//!   centroid of the full mesh it could uncover within the tolerance of its
//!   result (in the first pass, the cube's full mesh; in the second, every
//!   such point within the tolerance of a triangle of the first's result it
//!   removed: the first put each point within the tolerance of one of its
//!   triangles, which is kept or was removed by exactly one cube); exact
//!   point-to-triangle distances in `f64`, each sample's search stopping at
//!   the first triangle within the tolerance, so the figures reported are
//!   upper bounds. The distance to a part of a mesh bounds the distance to
//!   the whole, so the bound holds for the whole mesh.
//!
//! Where the distance fails, the source's vertices under the far triangles
//! and near the far points are locked and the cube reduced again, up to
//! [`ROUNDS`] times (a failed topology halves the error instead); then the
//! cube keeps its source's triangles.
//! The whole of each pass is then checked: closed, 2-manifold, outward, no
//! degenerate triangle ([`super::check::check`]), as many bodies and
//! cavities as the full mesh, no pair of triangles crossing or touching (a
//! corner within [`CONTACT_VOXELS`] of another triangle,
//! [`super::intersect`]). Cubes with triangles on a bad edge go back to
//! the source's; cubes with crossing or touching triangles are reduced
//! again with the source's vertices around those locked, and later go back
//! to the source's; the whole is checked again, up to [`TRIES`] times. A
//! result that fails is never returned: when the first pass fails,
//! [`reduce`] says why and the caller keeps the full mesh; when the second
//! fails, the first's result stands.
//!
//! # Limits
//! - The bound is measured at the samples: between samples it can exceed
//!   the measured figure by at most the distance to the nearest sample
//!   (the distance to a surface changes no faster than the point moves).
//!   Measured independently on CesiumMan's walk at 800 voxels within 0.2
//!   voxel (MeshLab's Hausdorff filter, 4 M samples on vertices, edges and
//!   faces, both ways), the farthest point is 1.06 times the tolerance
//!   each way.
//! - The crossing test counts a fold (two triangles sharing a corner, the
//!   edge of one opposite it through the other), which meshoptimizer's
//!   refusal of flipped triangles does not rule out, and here contact too:
//!   MeshLab's self-intersection filter (`benches/peers/meshlab_check.py`)
//!   selects a corner on another triangle's edge, which a cap leaves. The
//!   contact test is by distance (a corner within [`CONTACT_VOXELS`]);
//!   edges that touch edge to edge, corner to no corner, are not tested.
//! - Deterministic: meshoptimizer is sequential and the measurements
//!   reduce to maxima, which do not depend on the order.
//!
//! Here the two passes (their assembly, the check of the whole); in
//! `cubes` the cubes and the full mesh around a block, in `block` one
//! cube's rounds and the topology it keeps, in `caps` the caps and
//! slivers, in `distance` the sampled two-sided distance.

mod block;
mod caps;
mod cubes;
mod distance;

use glam::DVec3;
use rayon::prelude::*;

pub use block::{ERROR_SHARE, GROWTH, ROUNDS, SEAM_VOXELS};
pub use caps::SLIVER_VOXELS;
pub use distance::{SPACING, point_triangle};

use super::TriMesh;
use super::bins::Bins;
use super::check::{MeshReport, check};
use block::reduce_block;
use cubes::{Cubes, Pass};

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
    /// Blocks of the second pass (over the first's result, in cubes
    /// shifted by half a cube, see [`SEAM_VOXELS`]).
    pub seam_blocks: usize,
    /// Of those, the blocks its result kept reduced (0 when the second
    /// pass failed a check of the whole and the first's result stands).
    pub seam_blocks_reduced: usize,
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
/// says, verified (see the module documentation), in two passes: the
/// second's result when it passes the checks of the whole, else the
/// first's; `Err` with why when the first fails or, with a budget, when the
/// verified result is over it (then with its triangle count).
pub fn reduce(full: &TriMesh, shape: Shape, ask: &Ask) -> Result<Reduced, Failed> {
    let edge = BLOCK_VOXELS * ask.voxel;
    let cubes = Cubes::of(full, edge, 0.0);
    let first = verified(&cubes, shape, ask, &Pass::First)?;
    let second = {
        let shifted = Cubes::of(&first.mesh, edge, 0.5 * edge);
        verified(&shifted, shape, ask, &Pass::Seams(&cubes)).ok()
    };
    finished(full, first, second, ask)
}

/// A verified result of one pass: its mesh, check and blocks.
struct Checked {
    mesh: TriMesh,
    facts: MeshReport,
    done: Vec<Block>,
}

/// One pass: the blocks of `cubes` reduced (measured as `pass` says),
/// assembled and checked as the module documentation says; `Err` with why
/// when the whole fails.
fn verified(cubes: &Cubes, shape: Shape, ask: &Ask, pass: &Pass) -> Result<Checked, Failed> {
    let (source, blocks) = (cubes.mesh, &cubes.blocks);
    let redo = |k: usize, boxes: &[Region]| {
        let share = share(ask, blocks[k].len(), source.triangles.len());
        reduce_block(source, &blocks[k], (ask, pass), share, boxes)
    };
    let mut done: Vec<Block> = (0..blocks.len())
        .into_par_iter()
        .map(|k| redo(k, &[]))
        .collect();
    let mut locked: Vec<Vec<Region>> = vec![Vec::new(); blocks.len()];
    let mut why = String::new();
    let mut tested = Tested::none(blocks.len());
    for attempt in 0..TRIES {
        let (mesh, owner) = assemble(source, &done);
        let facts = check(&mesh);
        if let Some(f) = facts.failure() {
            // Blocks that joined badly along their borders go back to the
            // source's.
            let bad = triangles_on_bad_edges(&mesh);
            why = f;
            if bad.is_empty() {
                break;
            }
            for t in bad {
                let k = owner[t as usize] as usize;
                done[k] = Block::original(source, &blocks[k]);
                tested.changed[k] = true;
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
        let Some(pairs) = tested.again(&mesh, &owner, &done, ask) else {
            why = "triangles too crowded to test for crossings".into();
            break;
        };
        if pairs.is_empty() {
            return Ok(Checked { mesh, facts, done });
        }
        why = format!("{} pairs of triangles cross or touch", pairs.len());
        // The blocks of crossing or touching triangles are reduced again
        // with the source kept there, then, late, go back to the source's.
        let again = blocks_to_mend(&mesh, &owner, &pairs, &done, &mut locked, ask);
        if again.is_empty() {
            // Only the source's own crossings are left.
            break;
        }
        let redone: Vec<Block> = if attempt + 2 < TRIES {
            again.par_iter().map(|&k| redo(k, &locked[k])).collect()
        } else {
            again
                .iter()
                .map(|&k| Block::original(source, &blocks[k]))
                .collect()
        };
        for (&k, b) in again.iter().zip(redone) {
            done[k] = b;
            tested.changed[k] = true;
        }
    }
    Err(Failed {
        why,
        smallest: None,
    })
}

/// The indices (3 a triangle, 0 for no budget) a block of `n` of the
/// source's `of` triangles aims at: its share of the budget, less a margin
/// for the blocks whose reduction fails a check and stay as they were.
fn share(ask: &Ask, n: usize, of: usize) -> usize {
    ask.budget.map_or(0, |b| {
        (3 * n * b * BUDGET_AIM_PERCENT).div_ceil(100 * of.max(1))
    })
}

/// The reduced blocks (in order) of the triangles of `pairs` (`owner` has
/// each triangle's, `done` the blocks as they are), each with the region
/// around its pair added to its `locked` ones: the pair's box grown by twice
/// the tolerance. A block kept full (its reduction failed, or went back
/// whole) is left as it is.
fn blocks_to_mend(
    mesh: &TriMesh,
    owner: &[u32],
    pairs: &[[u32; 2]],
    done: &[Block],
    locked: &mut [Vec<Region>],
    ask: &Ask,
) -> Vec<usize> {
    let mut again = Vec::new();
    for p in pairs {
        let region = Region::around(mesh, p, 2.0 * ask.tolerance);
        for &t in p {
            let k = owner[t as usize] as usize;
            if done[k].reduced {
                locked[k].push(region);
                again.push(k);
            }
        }
    }
    again.sort_unstable();
    again.dedup();
    again
}

/// The crossing or touching pairs a pass's check of the whole found last,
/// and the blocks changed since: a pair of triangles of unchanged blocks
/// is as it was, so only the pairs with a changed block's triangle are
/// tested again (in tests, every pair is tested too and the two compared).
struct Tested {
    /// The pairs, as (block, triangle in the block); `None` before the
    /// first test.
    pairs: Option<Vec<[(u32, u32); 2]>>,
    /// Blocks changed since the last test.
    changed: Vec<bool>,
}

impl Tested {
    fn none(blocks: usize) -> Self {
        Self {
            pairs: None,
            changed: vec![false; blocks],
        }
    }

    /// The pairs of triangles of `mesh` (of the blocks `done`, each
    /// triangle's in `owner`) that cross or touch, but for the full mesh's
    /// own contacts (both in blocks kept full), which are not the
    /// reduction's to mend (its own crossings are kept: a result with none
    /// has no crossing); `None` when too crowded to test. The first call
    /// tests every pair; a later one the pairs with a triangle of a block
    /// changed since, with the earlier pairs of unchanged blocks.
    fn again(
        &mut self,
        mesh: &TriMesh,
        owner: &[u32],
        done: &[Block],
        ask: &Ask,
    ) -> Option<Vec<[u32; 2]>> {
        use super::intersect::{
            changed_crossing_or_touching_pairs_within as changed_pairs,
            crossing_or_touching_pairs_within as all_pairs,
        };
        let budget = super::intersect::pair_budget(mesh.triangles.len());
        let contact = CONTACT_VOXELS * ask.voxel;
        let starts: Vec<u32> = std::iter::once(0)
            .chain(done.iter().scan(0, |n, b| {
                *n += b.triangles.len() as u32;
                Some(*n)
            }))
            .collect();
        let mut pairs = match &self.pairs {
            None => all_pairs(mesh, LIMIT, budget, contact)?,
            Some(last) => {
                let changed: Vec<bool> = owner.iter().map(|&k| self.changed[k as usize]).collect();
                let mut pairs = changed_pairs(mesh, &changed, (LIMIT, budget), contact)?;
                let kept = last
                    .iter()
                    .filter(|p| p.iter().all(|e| !self.changed[e.0 as usize]));
                pairs.extend(kept.map(|p| p.map(|(k, j)| starts[k as usize] + j)));
                pairs.sort_unstable();
                pairs.truncate(LIMIT);
                pairs
            }
        };
        let reduced = |t: u32| done[owner[t as usize] as usize].reduced;
        let counts =
            |p: &[u32; 2]| p.iter().any(|&t| reduced(t)) || super::intersect::crosses(mesh, *p);
        pairs.retain(counts);
        #[cfg(test)]
        if pairs.len() < LIMIT {
            // The brute-force twin: every pair tested again.
            let mut every = all_pairs(mesh, LIMIT, budget, contact)?;
            every.retain(counts);
            every.sort_unstable();
            let mut sorted = pairs.clone();
            sorted.sort_unstable();
            assert_eq!(
                sorted, every,
                "the changed blocks' pairs and every pair differ"
            );
        }
        let local = |t: u32| (owner[t as usize], t - starts[owner[t as usize] as usize]);
        self.pairs = Some(pairs.iter().map(|p| p.map(local)).collect());
        self.changed.fill(false);
        Some(pairs)
    }
}

/// The most crossing or touching pairs a check of the whole lists.
const LIMIT: usize = 10_000;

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
        Self::of(
            mesh,
            pair.iter().flat_map(|&t| mesh.triangles[t as usize]),
            margin,
        )
    }

    /// The box of the vertices `corners` of `mesh`, grown by `margin`.
    pub(super) fn of(mesh: &TriMesh, corners: impl Iterator<Item = u32>, margin: f64) -> Self {
        let at = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
        let (lo, hi) = corners
            .map(at)
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), q| {
                (lo.min(q), hi.max(q))
            });
        Self {
            lo: lo - DVec3::splat(margin),
            hi: hi + DVec3::splat(margin),
        }
    }

    /// Calls `f` with every vertex of `mesh` (binned in `bins`) in the
    /// box, once or more.
    pub(super) fn each_vertex(&self, mesh: &TriMesh, bins: &Bins, mut f: impl FnMut(u32)) {
        let at = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
        bins.for_each_near(self.lo, self.hi, |t| {
            for i in mesh.triangles[t as usize] {
                let q = at(i);
                if q.cmpge(self.lo).all() && q.cmple(self.hi).all() {
                    f(i);
                }
            }
        });
    }
}

/// The reduction of `full`: the second pass's result if there is one,
/// else the first's, with the farthest distances measured in either; `Err`
/// when it is over the budget.
fn finished(
    full: &TriMesh,
    first: Checked,
    second: Option<Checked>,
    ask: &Ask,
) -> Result<Reduced, Failed> {
    let passes = || std::iter::once(&first).chain(second.as_ref());
    let farthest = |f: fn(&Block) -> f64| {
        passes()
            .flat_map(|p| p.done.iter().map(f))
            .fold(0.0, f64::max)
    };
    let reduced = |p: &Checked| p.done.iter().filter(|b| b.reduced).count();
    let mut reduction = Reduction {
        full_triangles: full.triangles.len(),
        triangles: 0,
        tolerance_mm: ask.tolerance,
        to_full_mm: farthest(|b| b.to_full),
        from_full_mm: farthest(|b| b.from_full),
        full_volume_mm3: volume(full),
        blocks_kept_full: first.done.len() - reduced(&first),
        blocks: first.done.len(),
        seam_blocks: second.as_ref().map_or(0, |s| s.done.len()),
        seam_blocks_reduced: second.as_ref().map_or(0, reduced),
        unasked: false,
    };
    let Checked { mesh, facts, .. } = second.unwrap_or(first);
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
    reduction.triangles = mesh.triangles.len();
    Ok(Reduced {
        mesh,
        facts,
        reduction,
    })
}

/// The edge (in voxels) of the cubes the mesh is reduced in, each on its
/// own with its border kept.
pub const BLOCK_VOXELS: f64 = 24.0;

/// One block's triangles as written (in the full mesh's vertex indices)
/// and how far they are measured from the full mesh's, both ways.
struct Block {
    triangles: Vec<[u32; 3]>,
    /// The block's vertices moved (its inside's, by meshoptimizer's solve),
    /// where they went.
    moved: Vec<(u32, [f32; 3])>,
    reduced: bool,
    to_full: f64,
    from_full: f64,
}

impl Block {
    /// The block as it is in the full mesh.
    fn original(full: &TriMesh, tris: &[u32]) -> Self {
        Self {
            triangles: tris.iter().map(|&t| full.triangles[t as usize]).collect(),
            moved: Vec::new(),
            reduced: false,
            to_full: 0.0,
            from_full: 0.0,
        }
    }
}

impl Block {
    /// The block `before` reduced to `after` (both over the block's own
    /// vertices, `global` their indices in the source), measured `far`.
    fn reduced(
        before: &TriMesh,
        after: &TriMesh,
        global: &[u32],
        far: &distance::Distances,
    ) -> Self {
        let moved = (0..before.positions.len())
            .filter(|&v| after.positions[v] != before.positions[v])
            .map(|v| (global[v], after.positions[v]))
            .collect();
        Self {
            triangles: after
                .triangles
                .iter()
                .map(|t| t.map(|i| global[i as usize]))
                .collect(),
            moved,
            reduced: true,
            to_full: far.to_full,
            from_full: far.from_full,
        }
    }
}

/// The blocks' triangles as one mesh over the vertices they use (where
/// the blocks moved them), and the block of each triangle.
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
    (compact(full, &indices, done), owner)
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
/// their first use's order, where the blocks `done` moved them.
fn compact(full: &TriMesh, indices: &[u32], done: &[Block]) -> TriMesh {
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
    for &(v, q) in done.iter().flat_map(|b| &b.moved) {
        if map[v as usize] != u32::MAX {
            positions[map[v as usize] as usize] = q;
        }
    }
    TriMesh {
        positions,
        triangles,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use block::directed;
    use caps::{flip_caps, slivers};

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

    /// Blocks of one triangle each: a pair of triangles of unchanged blocks
    /// is carried from the last test, a pair with a changed one tested
    /// again (and, in tests, every pair too, compared inside `again`).
    #[test]
    fn a_check_again_tests_the_changed_blocks_and_keeps_the_rest() {
        let flat = |x: f32| [[x, 0.0, 0.0], [x + 2.0, 0.0, 0.0], [x, 2.0, 0.0]];
        let upright = |x: f32, z: f32| [[x, 0.5, z], [x, 0.5, z + 2.0], [x + 0.1, 0.4, z + 2.0]];
        let corners = [
            flat(0.0),           // 0: A
            upright(0.5, -1.0),  // 1: B, through A
            flat(10.0),          // 2: C
            upright(10.5, -1.0), // 3: D, through C
            upright(20.0, -1.0), // 4: far from all
            upright(0.5, 0.5),   // 5: above A
            upright(1.0, -1.0),  // 6: through A
        ];
        let source = TriMesh {
            positions: corners.iter().flatten().copied().collect(),
            triangles: (0..7).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect(),
        };
        let block = |t: usize| Block {
            triangles: vec![source.triangles[t]],
            moved: Vec::new(),
            reduced: true,
            to_full: 0.0,
            from_full: 0.0,
        };
        let ask = Ask {
            tolerance: 0.1,
            budget: None,
            voxel: 1.0,
        };
        let mut done: Vec<Block> = (0..5).map(block).collect();
        let mut tested = Tested::none(done.len());
        let (mesh, owner) = assemble(&source, &done);
        let first = tested.again(&mesh, &owner, &done, &ask).unwrap();
        assert_eq!(first, [[0, 1], [2, 3]]);
        // B lifted off A, and the far one moved through A.
        (done[1], done[4]) = (block(5), block(6));
        (tested.changed[1], tested.changed[4]) = (true, true);
        let (mesh, owner) = assemble(&source, &done);
        let mut again = tested.again(&mesh, &owner, &done, &ask).unwrap();
        again.sort_unstable();
        assert_eq!(again, [[0, 4], [2, 3]]);
        assert!(tested.changed.iter().all(|&c| !c));
    }

    #[test]
    fn fans_count_a_bowtie_twice_and_a_disc_once() {
        let disc = square_with_a_row(0.5);
        let f = block::fans(&disc.triangles, 7);
        assert_eq!(f[5], 1, "the centre's closed fan");
        assert_eq!(f[0], 1, "a corner's open run");
        // Two fans of vertex 0 that meet only there.
        let bowtie = [[0, 1, 2], [0, 2, 3], [0, 4, 5], [0, 5, 6]];
        assert_eq!(block::fans(&bowtie, 7)[0], 2);
        // Two closed fans around one vertex (two cones tip to tip).
        let cones = [
            [0, 1, 2],
            [0, 2, 3],
            [0, 3, 1],
            [0, 5, 4],
            [0, 6, 5],
            [0, 4, 6],
        ];
        assert_eq!(block::fans(&cones, 7)[0], 2);
    }
}
