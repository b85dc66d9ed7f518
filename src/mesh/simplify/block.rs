//! One cube's reduction: meshoptimizer's collapse with the cube's border
//! and the misses' vertices locked, round after round, and the topology a
//! result must keep ([`super`] has the guarantees).

use super::caps::{SLIVER_VOXELS, flip_caps};
use super::cubes::Cubes;
use super::distance::distances;
use super::{Ask, Block, Pass, Region};
use crate::mesh::TriMesh;
use crate::mesh::bins::{Bins, BuildKeyHasher};

/// Reduces the block `tris` of `source` with its border locked (to
/// `target` indices, 0 for none) at [`ERROR_SHARE`] of the tolerance,
/// keeping the result once its topology and two-sided distance (against
/// what `pass` says) pass. Where the distance fails, the source's vertices
/// there are locked and the block reduced again, up to [`ROUNDS`] times (a
/// failed topology halves the error instead); the original block when no
/// round passes or a round locks nothing new. The source's vertices in the
/// regions `keep` are locked from the start, and in the second pass those
/// inside the first pass's cubes (see [`SEAM_VOXELS`]).
pub(super) fn reduce_block(
    source: &TriMesh,
    tris: &[u32],
    (ask, pass): (&Ask, &Pass),
    target: usize,
    keep: &[Region],
) -> Block {
    let (before, global) = local_mesh(source, tris);
    let bins = Bins::new(&before, 0.0, 1.5);
    let topology = Topology::of(&before);
    let mut lock = vec![false; before.positions.len()];
    for r in keep {
        r.each_vertex(&before, &bins, |v| lock[v as usize] = true);
    }
    let reference = match pass {
        Pass::First => None,
        Pass::Seams(cubes) => {
            lock_inside(&before, cubes, SEAM_VOXELS * ask.voxel, &mut lock);
            Some(cubes.around(&before, 2.0 * ask.tolerance))
        }
    };
    let mut error = ERROR_SHARE * ask.tolerance;
    for _ in 0..ROUNDS {
        let Some(mut after) = collapse(&before, &lock, target, error) else {
            break;
        };
        flip_caps(&mut after, SLIVER_VOXELS * ask.voxel);
        if !topology.kept_by(&after) {
            error *= 0.5;
            continue;
        }
        let far = distances((&before, &bins), &after, reference.as_ref(), &topology, ask);
        if far.passes() {
            return Block::reduced(&before, &after, &global, &far);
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
    Block::original(source, tris)
}

/// meshoptimizer's edge collapse of `before` with the vertices `lock` and
/// its border locked, to `target` indices (0 for none) at `error` (mm),
/// each vertex left moved to its quadric's best place (one not locked, on
/// no border); `None` when nothing collapses.
fn collapse(before: &TriMesh, lock: &[bool], target: usize, error: f64) -> Option<TriMesh> {
    let mut indices: Vec<u32> = before.triangles.iter().flatten().copied().collect();
    let mut positions = before.positions.clone();
    let flags: Vec<meshopt::SimplifyVertex> = lock
        .iter()
        .map(|&l| {
            if l {
                meshopt::SimplifyVertex::Lock
            } else {
                meshopt::SimplifyVertex::None
            }
        })
        .collect();
    let options = meshopt::SimplifyOptions::ErrorAbsolute | meshopt::SimplifyOptions::LockBorder;
    let (count, target) = (indices.len(), target.min(indices.len()));
    let n = meshopt::simplify_with_update(
        &mut indices,
        &mut positions,
        &mut [],
        &[],
        0,
        Some(&flags),
        target,
        error as f32,
        options,
        None,
    );
    if n == count {
        return None;
    }
    indices.truncate(n);
    Some(TriMesh {
        positions,
        triangles: indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
    })
}

/// How far (voxels) from the first pass's cube faces the second pass may
/// change the first's result: the first kept the full mesh's triangles
/// along its cubes' borders, a voxel or two deep; farther in, its result
/// is reduced already and stays (locked).
pub const SEAM_VOXELS: f64 = 4.0;

/// Locks the vertices of `mesh` farther than `band` (mm) from every face of
/// the cubes `cubes`.
fn lock_inside(mesh: &TriMesh, cubes: &Cubes, band: f64, lock: &mut [bool]) {
    for (v, q) in mesh.positions.iter().enumerate() {
        if cubes.to_face(*q) > band {
            lock[v] = true;
        }
    }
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
pub(super) fn local_mesh(full: &TriMesh, tris: &[u32]) -> (TriMesh, Vec<u32>) {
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
pub(super) fn directed(tris: &[[u32; 3]]) -> Vec<u64> {
    let mut e: Vec<u64> = tris
        .iter()
        .flat_map(|t| (0..3).map(move |k| (u64::from(t[k]) << 32) | u64::from(t[(k + 1) % 3])))
        .collect();
    e.sort_unstable();
    e
}

/// The fans of each vertex: how many runs of triangles around it (a run
/// ends at an edge no other triangle of `tris` shares), a closed fan one.
pub(super) fn fans(tris: &[[u32; 3]], vertices: usize) -> Vec<u32> {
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
pub(super) struct Topology {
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
    pub(super) fn has(&self, t: [u32; 3]) -> bool {
        self.triangles.binary_search(&turned(t)).is_ok()
    }
}

/// `t` turned to start at its lowest vertex (the same triangle, wound the
/// same way).
pub(super) fn turned(t: [u32; 3]) -> [u32; 3] {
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
