//! The one reduced-mesh path: a guaranteed mesh ([`super::solid`])
//! simplified to a tolerance, and kept only when every guarantee of the full
//! mesh is measured on the result.
//!
//! [`reduce`] cuts the mesh into cubes of [`BLOCK_VOXELS`] voxels (a
//! triangle goes with its first vertex) and reduces each on its own, in
//! parallel, with meshoptimizer's edge collapse (`meshopt::simplify`, an
//! absolute error of the tolerance, the cube's border locked, collapses onto
//! existing vertices only, so every vertex of the result is a vertex of the
//! full mesh and the cubes meet along the full mesh's own edges). A cube's
//! result is kept only when (`block_passes`):
//! - every edge is wound once each way inside the cube, and its border
//!   edges are the full mesh's there;
//! - every vertex has as many fans as before (a closed fan inside the cube);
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
//! Otherwise it tries at half the error, then keeps the cube's full mesh.
//! The whole is then checked: closed, 2-manifold, outward, no degenerate
//! triangle ([`super::check::check`]), as many bodies and cavities as the full mesh,
//! no pair of triangles crossing ([`super::intersect`]); cubes with
//! triangles on a bad edge or in a crossing go back to the full mesh's and
//! the whole is checked again, up to [`TRIES`] times. A result that fails is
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
//!   refusal of flipped triangles does not rule out, but not contact: a
//!   collapse can leave a corner exactly on another triangle's edge (the
//!   vertex of a straight chain beside the edge that replaced the chain),
//!   which MeshLab's self-intersection filter selects
//!   (`benches/peers/meshlab_check.py`; docs/performance.md).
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

/// Collapses tried, each at half the error of the one before.
pub const TRIES: usize = 3;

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
}

impl Reduction {
    /// The summary line: "reduced 22.1 M triangles to 2.4 M within 0.01 mm
    /// (measured: at most 0.0093 mm to the full mesh, 0.0088 mm from it)".
    pub fn summary(&self) -> String {
        format!(
            "reduced {} triangles to {} within {} mm (measured: at most {:.4} mm to the full mesh, {:.4} mm from it)",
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
    let mut done: Vec<Block> = blocks
        .par_iter()
        .map(|tris| reduce_block(full, tris, ask, share(tris.len())))
        .collect();
    let mut why = String::new();
    for _ in 0..TRIES {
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
        let budget = super::intersect::pair_budget(mesh.triangles.len());
        let Some(pairs) = super::intersect::crossing_pairs_within(&mesh, 10_000, budget) else {
            why = "triangles too crowded to test for crossings".into();
            break;
        };
        if pairs.is_empty() {
            return finished(full, mesh, facts, &done, ask);
        }
        // The blocks of crossing triangles go back to the full mesh's.
        why = format!("{} pairs of triangles cross", pairs.len());
        for t in pairs.iter().flatten() {
            let k = owner[*t as usize] as usize;
            done[k] = Block::original(full, &blocks[k]);
        }
    }
    Err(Failed {
        why,
        smallest: None,
    })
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
/// indices, 0 for none), at the tolerance's error and then half of it,
/// keeping the first result whose topology and two-sided distance pass
/// ([`block_passes`]); the original block when none does.
fn reduce_block(full: &TriMesh, tris: &[u32], ask: &Ask, target: usize) -> Block {
    let mut local: std::collections::HashMap<u32, u32, BuildKeyHasher> =
        std::collections::HashMap::with_capacity_and_hasher(tris.len(), BuildKeyHasher::default());
    let mut global = Vec::new();
    let indices: Vec<u32> = tris
        .iter()
        .flat_map(|&t| full.triangles[t as usize])
        .map(|v| {
            *local.entry(v).or_insert_with(|| {
                global.push(v);
                (global.len() - 1) as u32
            })
        })
        .collect();
    let before = TriMesh {
        positions: global.iter().map(|&v| full.positions[v as usize]).collect(),
        triangles: indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
    };
    let bytes = meshopt::utilities::typed_to_bytes(&before.positions);
    let Ok(vertices) = meshopt::VertexDataAdapter::new(bytes, 12, 0) else {
        return Block::original(full, tris);
    };
    let mut error = ask.tolerance;
    for _ in 0..2 {
        let out = meshopt::simplify(
            &indices,
            &vertices,
            target,
            error as f32,
            meshopt::SimplifyOptions::ErrorAbsolute | meshopt::SimplifyOptions::LockBorder,
            None,
        );
        if out.len() == indices.len() {
            break;
        }
        let after = TriMesh {
            positions: before.positions.clone(),
            triangles: out.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        };
        if let Some((to_full, from_full)) = block_passes(&before, &after, ask) {
            return Block {
                triangles: after
                    .triangles
                    .iter()
                    .map(|t| t.map(|i| global[i as usize]))
                    .collect(),
                reduced: true,
                to_full,
                from_full,
            };
        }
        error *= 0.5;
    }
    Block::original(full, tris)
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
    type HashMap<K, V> = std::collections::HashMap<K, V, BuildKeyHasher>;
    type HashSet<K> = std::collections::HashSet<K, BuildKeyHasher>;
    // Corner (v, a, b): around v, a is followed by b.
    let mut next: HashMap<(u32, u32), u32> =
        HashMap::with_capacity_and_hasher(3 * tris.len(), BuildKeyHasher::default());
    let mut follows: HashSet<(u32, u32)> =
        HashSet::with_capacity_and_hasher(3 * tris.len(), BuildKeyHasher::default());
    for t in tris {
        for k in 0..3 {
            next.insert((t[k], t[(k + 1) % 3]), t[(k + 2) % 3]);
            follows.insert((t[k], t[(k + 2) % 3]));
        }
    }
    let mut keys: Vec<(u32, u32)> = next.keys().copied().collect();
    keys.sort_unstable();
    let mut seen: HashSet<(u32, u32)> =
        HashSet::with_capacity_and_hasher(keys.len(), BuildKeyHasher::default());
    let mut count = vec![0u32; vertices];
    let walk = |v: u32, mut at: u32, seen: &mut HashSet<(u32, u32)>| {
        while seen.insert((v, at)) {
            match next.get(&(v, at)) {
                Some(&b) => at = b,
                None => break,
            }
        }
    };
    // Open runs from their starts, then the closed fans left.
    for &(v, a) in keys.iter().filter(|k| !follows.contains(k)) {
        walk(v, a, &mut seen);
        count[v as usize] += 1;
    }
    for &(v, a) in &keys {
        if !seen.contains(&(v, a)) {
            walk(v, a, &mut seen);
            count[v as usize] += 1;
        }
    }
    count
}

/// Whether the reduced block `after` keeps the topology of `before` (each
/// interior edge of two triangles winding both ways, the same border edges,
/// no vertex with more or fewer fans than before) and is
/// within the tolerance of it both ways; the two measured distances if so.
fn block_passes(before: &TriMesh, after: &TriMesh, ask: &Ask) -> Option<(f64, f64)> {
    let (old, new) = (directed(&before.triangles), directed(&after.triangles));
    if new.windows(2).any(|w| w[0] == w[1]) {
        return None;
    }
    let has = |e: &[u64], x: u64| e.binary_search(&x).is_ok();
    let rev = |x: u64| x.rotate_left(32);
    let border_old = old.iter().filter(|&&x| !has(&old, rev(x)));
    let border_new = new.iter().filter(|&&x| !has(&new, rev(x)));
    if !border_old.copied().eq(border_new.copied()) {
        return None;
    }
    let n = before.positions.len();
    let (f_old, f_new) = (fans(&before.triangles, n), fans(&after.triangles, n));
    let used: std::collections::HashSet<u32, BuildKeyHasher> =
        after.triangles.iter().flatten().copied().collect();
    if used.iter().any(|&v| f_new[v as usize] != f_old[v as usize]) {
        return None;
    }
    let tol = ask.tolerance;
    let full_bins = Bins::new(before, 0.0, 1.5);
    let to_full = farthest_of_result(after, before, &full_bins, tol, SPACING * ask.voxel);
    let from_full = farthest_of_full(before, after, tol);
    (to_full <= tol && from_full <= tol).then_some((to_full, from_full))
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
/// first within `enough`; infinite when none is listed there.
fn distance(q: DVec3, mesh: &TriMesh, bins: &Bins, reach: f64, enough: f64) -> f64 {
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    let mut best = f64::INFINITY;
    let r = DVec3::splat(reach);
    bins.until_near(q, q - r, q + r, |t| {
        let [a, b, c] = mesh.triangles[t as usize].map(p);
        best = best.min(point_triangle(q, a, b, c));
        best <= enough
    });
    best
}

/// The farthest sample of `mesh` from `full`, counted up to twice `tol`
/// (a figure past that is twice `tol`): each triangle's centroid, the
/// inside points of its edges (each edge once) and of its face, at most
/// `spacing` apart. A sample's search stops at the first triangle within
/// `tol` (its own cell's first), so the figure is an upper bound of the
/// farthest sample's distance: exact only past `tol`, where it fails.
fn farthest_of_result(mesh: &TriMesh, full: &TriMesh, bins: &Bins, tol: f64, spacing: f64) -> f64 {
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    let far = |q: DVec3| distance(q, full, bins, 2.0 * tol, tol).min(2.0 * tol);
    let mut worst = 0.0f64;
    for t in &mesh.triangles {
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
    }
    worst
}

/// The farthest vertex or triangle centroid of `full` from `mesh`, counted
/// as in [`farthest_of_result`].
fn farthest_of_full(full: &TriMesh, mesh: &TriMesh, tol: f64) -> f64 {
    let bins = Bins::new(mesh, 0.0, 1.0);
    let far = |q: DVec3| distance(q, mesh, &bins, 2.0 * tol, tol).min(2.0 * tol);
    let p = |i: u32| DVec3::from(full.positions[i as usize].map(f64::from));
    let vertices = (0..full.positions.len() as u32)
        .map(|i| far(p(i)))
        .fold(0.0, f64::max);
    let centroids = full
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(p);
            far((a + b + c) / 3.0)
        })
        .fold(0.0, f64::max);
    vertices.max(centroids)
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
