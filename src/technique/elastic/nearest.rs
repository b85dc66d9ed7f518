//! Each node of the velocity lattice's nearest particle, by splatting:
//! every particle visits the nodes within the radius of it, and each node
//! keeps the least (squared distance, particle) pair it is given, so the
//! order of the visits does not matter and a tie goes to the lower
//! particle. The cost follows the particles (the nodes of a ball of the
//! radius around each), not the nodes searched; a node no particle comes
//! within the radius of costs nothing. Its twin, the nearest-point query
//! at every node (`points::PointGrid::nearest`), is compared with it node
//! for node in the test `splatting_finds_every_nodes_nearest_particle`.

use glam::Vec3;
use rayon::prelude::*;

/// Node layers (along z) one task fills: it takes the particles of its
/// layers and of the radius around them.
const SLAB: usize = 8;

/// The nodes of a lattice: node `c` (its coordinates, each from 0 to
/// `dims`) at voxel index `(c + lo) * cell`, at that index times `voxel`
/// in print mm.
pub(super) struct Nodes {
    pub(super) lo: [i32; 3],
    pub(super) dims: [usize; 3],
    pub(super) cell: i32,
    pub(super) voxel: f32,
}

impl Nodes {
    /// Coordinate `c` of a node along `axis` (print mm).
    pub(super) fn at(&self, axis: usize, c: usize) -> f32 {
        ((c as i32 + self.lo[axis]) * self.cell) as f32 * self.voxel
    }

    /// The node coordinates along `axis` within `radius` of `x` (print
    /// mm), and some beyond; clamped to the lattice.
    fn span(&self, axis: usize, x: f32, radius: f32) -> (usize, usize) {
        let spacing = self.cell as f32 * self.voxel;
        let lo = i64::from(self.lo[axis]);
        let top = self.dims[axis] as i64 - 1;
        let a = ((x - radius) / spacing).floor() as i64 - lo;
        let b = ((x + radius) / spacing).ceil() as i64 - lo;
        (a.clamp(0, top) as usize, b.clamp(0, top) as usize)
    }
}

/// The nearest particle within a radius of each node of a set, kept
/// between sub-steps (a word a node of the set, and a map of the lattice
/// to the set: at most 32 MB at the lattice's most nodes).
pub(super) struct Nearest {
    /// Each lattice node's place in the set (`u32::MAX` for none).
    slot: Vec<u32>,
    /// Each slab's first place in the set (one more than slabs).
    slabs: Vec<usize>,
    /// Per node of the set: the squared distance's bits above the
    /// particle's index; `u64::MAX` for none within the radius.
    best: Vec<u64>,
    /// The slabs the last fill wrote (every other holds none).
    written: Vec<bool>,
}

impl Nearest {
    /// For the nodes `set` (ascending indices into the lattice `nodes`,
    /// x fastest).
    pub(super) fn new(nodes: &Nodes, set: &[usize]) -> Self {
        let layer = nodes.dims[0] * nodes.dims[1];
        let mut slot = vec![u32::MAX; layer * nodes.dims[2]];
        for (k, &n) in set.iter().enumerate() {
            slot[n] = k as u32;
        }
        let count = nodes.dims[2].div_ceil(SLAB);
        let slabs = (0..=count)
            .map(|s| set.partition_point(|&n| n < s * SLAB * layer))
            .collect();
        Self {
            slot,
            slabs,
            best: vec![u64::MAX; set.len()],
            written: vec![false; count],
        }
    }

    /// The nearest of `points` (print mm) strictly within `radius` of
    /// every node of the set.
    pub(super) fn fill(&mut self, nodes: &Nodes, points: &[Vec3], radius: f32) {
        let (order, starts) = by_layer(nodes, points);
        let reach = (radius / (nodes.cell as f32 * nodes.voxel)).ceil() as usize + 1;
        let depth = nodes.dims[2];
        let mut parts = Vec::with_capacity(self.written.len());
        let mut rest = self.best.as_mut_slice();
        for w in self.slabs.windows(2) {
            let (part, more) = rest.split_at_mut(w[1] - w[0]);
            parts.push((w[0], part));
            rest = more;
        }
        let slot = &self.slot;
        parts
            .into_par_iter()
            .zip(self.written.par_iter_mut())
            .enumerate()
            .for_each(|(s, ((first, part), written))| {
                let z = (s * SLAB, ((s + 1) * SLAB).min(depth));
                let from = z.0.saturating_sub(reach);
                let to = (z.1 + reach).min(depth);
                let near = &order[starts[from] as usize..starts[to] as usize];
                if *written {
                    part.fill(u64::MAX);
                }
                *written = !near.is_empty();
                if part.is_empty() {
                    return;
                }
                let mut slab = Slab {
                    z,
                    slot,
                    first,
                    part,
                };
                for &i in near {
                    slab.offer(nodes, (i, points[i as usize]), radius);
                }
            });
    }

    /// The nearest particle of the set's node `k`, if one is within the
    /// radius.
    pub(super) fn particle(&self, k: usize) -> Option<u32> {
        let b = self.best[k];
        (b != u64::MAX).then_some(b as u32)
    }
}

/// The points' indices by the node layer (z) they are in, and where each
/// layer's run starts (one more start than layers).
fn by_layer(nodes: &Nodes, points: &[Vec3]) -> (Vec<u32>, Vec<u32>) {
    let depth = nodes.dims[2];
    let spacing = nodes.cell as f32 * nodes.voxel;
    let layers: Vec<usize> = points
        .par_iter()
        .map(|p| {
            let z = (p.z / spacing).floor() as i64 - i64::from(nodes.lo[2]);
            z.clamp(0, depth as i64 - 1) as usize
        })
        .collect();
    let mut starts = vec![0u32; depth + 1];
    for &z in &layers {
        starts[z + 1] += 1;
    }
    for z in 1..starts.len() {
        starts[z] += starts[z - 1];
    }
    let mut fill = starts.clone();
    let mut order = vec![0u32; points.len()];
    for (i, &z) in layers.iter().enumerate() {
        order[fill[z] as usize] = i as u32;
        fill[z] += 1;
    }
    (order, starts)
}

/// The nodes of the set in a slab: its node layers `z.0..z.1`, and their
/// words (`part`, the set's from place `first`).
struct Slab<'a, 'b> {
    z: (usize, usize),
    slot: &'a [u32],
    first: usize,
    part: &'b mut [u64],
}

impl Slab<'_, '_> {
    /// Offers point `i` at `p` to the slab's nodes strictly within
    /// `radius` of it.
    fn offer(&mut self, nodes: &Nodes, (i, p): (u32, Vec3), radius: f32) {
        let r2 = radius * radius;
        let layer = nodes.dims[0] * nodes.dims[1];
        let (xs, ys, zs) = (
            nodes.span(0, p.x, radius),
            nodes.span(1, p.y, radius),
            nodes.span(2, p.z, radius),
        );
        for cz in zs.0.max(self.z.0)..=zs.1.min(self.z.1 - 1) {
            let qz = nodes.at(2, cz);
            for cy in ys.0..=ys.1 {
                let qy = nodes.at(1, cy);
                if (qy - p.y).powi(2) + (qz - p.z).powi(2) >= r2 {
                    continue;
                }
                let row = cz * layer + cy * nodes.dims[0];
                for cx in xs.0..=xs.1 {
                    let k = self.slot[row + cx];
                    if k == u32::MAX {
                        continue;
                    }
                    let d = Vec3::new(nodes.at(0, cx), qy, qz).distance_squared(p);
                    if d < r2 {
                        let key = (u64::from(d.to_bits()) << 32) | u64::from(i);
                        let word = &mut self.part[k as usize - self.first];
                        *word = (*word).min(key);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::technique::elastic::points::PointGrid;

    /// Against the twin, the nearest-point query at every node: the same
    /// squared distance everywhere (the same particle but for a tie), over
    /// points in clusters, with nodes far from any and a lattice whose
    /// origin is not zero; and again after the points move (a slab written
    /// before is cleared).
    #[test]
    fn splatting_finds_every_nodes_nearest_particle() {
        let nodes = Nodes {
            lo: [-7, 3, -20],
            dims: [24, 17, 41],
            cell: 2,
            voxel: 0.25,
        };
        let mut rng = crate::technique::exploded::Rng::new(12345);
        let mut random = move || rng.unit();
        let mut points: Vec<Vec3> = (0..3000)
            .map(|k| {
                let centre = Vec3::new(-2.0 + (k % 3) as f32 * 3.0, 3.0, -6.0 + (k % 5) as f32);
                centre + Vec3::new(random(), random(), random()) * 2.0
            })
            .collect();
        let radius = 1.0;
        // Every node but each third's.
        let len: usize = nodes.dims.iter().product();
        let set: Vec<usize> = (0..len).filter(|n| n % 3 != 0).collect();
        let mut nearest = Nearest::new(&nodes, &set);
        for round in 0..2 {
            nearest.fill(&nodes, &points, radius);
            let grid = PointGrid::new(&points, 2.0 * nodes.voxel);
            let mut found = 0;
            for (k, &n) in set.iter().enumerate() {
                let c = [n % 24, (n / 24) % 17, n / (24 * 17)];
                let q = Vec3::new(nodes.at(0, c[0]), nodes.at(1, c[1]), nodes.at(2, c[2]));
                let d = |i: Option<u32>| i.map(|i| points[i as usize].distance_squared(q));
                let (splat, query) = (nearest.particle(k), grid.nearest(q, radius));
                assert_eq!(d(splat), d(query), "node {c:?}, round {round}");
                found += usize::from(splat.is_some());
            }
            assert!(found > 1000 && found < len / 2, "{found} nodes");
            for p in &mut points {
                p.z += 2.5;
            }
        }
    }
}
