//! Making a glTF surface a closed solid before it is rasterised.
//!
//! glTF splits vertices at UV and normal seams, so a closed model arrives as
//! an open one. The strategy, in order:
//!
//! 1. **Weld** vertices with bit-identical rest positions (and drop triangles
//!    that collapse), so seams close and stay closed under skinning and morphs.
//! 2. **Fill** every remaining hole: each loop of boundary edges gets a fan to a
//!    centre point that is the mean of the loop's posed vertices, recomputed at
//!    every pose. The fan is wound to match the surface around it.
//! 3. Whatever still has boundary edges that do not form loops is **open**: the
//!    compositor rasterises such a part as a thickened shell (`--shell`) instead
//!    of trusting an inside/outside it does not have.
//!
//! Limits: a fan over a strongly non-planar hole may cut through the part;
//! non-manifold edges (more than two faces) are kept and counted, and OpenVDB's
//! flood-fill sign treats them as well as it can.

use std::collections::HashMap;

use glam::Vec3;

/// What welding and hole filling found and did to one mesh.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Repair {
    /// Vertices in the file (all primitives).
    pub input_vertices: usize,
    /// Vertices after welding.
    pub welded_vertices: usize,
    /// Triangles dropped because welding collapsed them.
    pub degenerate_triangles: usize,
    /// Boundary edges after welding (0 for a closed surface).
    pub boundary_edges: usize,
    /// Edges shared by more than two triangles.
    pub non_manifold_edges: usize,
    /// Holes closed by a fan, each as its loop of vertex indices.
    #[serde(skip)]
    pub fill_loops: Vec<Vec<u32>>,
    /// Number of holes filled.
    pub holes_filled: usize,
    /// Boundary edges left open (not part of any loop).
    pub open_edges: usize,
}

impl Repair {
    /// True when the surface was closed as it came (after welding).
    pub fn was_closed(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0
    }

    /// True when the solid (surface plus fills) has no boundary left.
    pub fn is_solid(&self) -> bool {
        self.open_edges == 0
    }

    /// Fan triangles closing the holes; centre of loop k is point `n + k`.
    pub fn fill_triangles(&self, n: u32) -> impl Iterator<Item = [u32; 3]> + '_ {
        self.fill_loops.iter().enumerate().flat_map(move |(k, lp)| {
            let c = n + k as u32;
            (0..lp.len()).map(move |i| [lp[(i + 1) % lp.len()], lp[i], c])
        })
    }

    /// Number of fan triangles.
    pub fn fill_triangle_count(&self) -> usize {
        self.fill_loops.iter().map(Vec::len).sum()
    }

    /// Appends one centre point per filled hole to posed points `pts`.
    pub fn append_fill_centres(&self, pts: &mut Vec<Vec3>) {
        for lp in &self.fill_loops {
            let sum: Vec3 = lp.iter().map(|&i| pts[i as usize]).sum();
            pts.push(sum / lp.len() as f32);
        }
    }
}

/// Welds by bit-identical position. Returns the representative original vertex
/// of each welded vertex and the remap from original to welded index.
pub(crate) fn weld(positions: &[Vec3]) -> (Vec<usize>, Vec<u32>) {
    let mut map: HashMap<[u32; 3], u32> = HashMap::with_capacity(positions.len());
    let mut reps = Vec::new();
    let remap = positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            // +0.0 and -0.0 are the same place.
            let key = [p.x + 0.0, p.y + 0.0, p.z + 0.0].map(f32::to_bits);
            *map.entry(key).or_insert_with(|| {
                reps.push(i);
                (reps.len() - 1) as u32
            })
        })
        .collect();
    (reps, remap)
}

/// Drops collapsed triangles and finds and fills holes. `triangles` are welded.
pub(crate) fn close(
    input_vertices: usize,
    welded_vertices: usize,
    triangles: &mut Vec<[u32; 3]>,
) -> Repair {
    let before = triangles.len();
    triangles.retain(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    let mut repair = Repair {
        input_vertices,
        welded_vertices,
        degenerate_triangles: before - triangles.len(),
        ..Repair::default()
    };
    let key = |a: u32, b: u32| (u64::from(a) << 32) | u64::from(b);
    // Directed edge counts and undirected face counts.
    let mut directed: HashMap<u64, u32> = HashMap::with_capacity(triangles.len() * 3);
    let mut undirected: HashMap<u64, u32> = HashMap::with_capacity(triangles.len() * 3);
    for t in triangles.iter() {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            *directed.entry(key(a, b)).or_default() += 1;
            *undirected.entry(key(a.min(b), a.max(b))).or_default() += 1;
        }
    }
    repair.non_manifold_edges = undirected.values().filter(|&&c| c > 2).count();
    // Boundary half-edges in triangle order (deterministic): used once, no twin.
    let mut outgoing: HashMap<u32, Vec<u32>> = HashMap::new();
    let mut order: Vec<(u32, u32)> = Vec::new();
    for t in triangles.iter() {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            if undirected[&key(a.min(b), a.max(b))] == 1 {
                outgoing.entry(a).or_default().push(b);
                order.push((a, b));
            }
        }
    }
    repair.boundary_edges = order.len();
    let mut used: HashMap<u64, bool> = HashMap::new();
    for &(a0, b0) in &order {
        if used.contains_key(&key(a0, b0)) {
            continue;
        }
        // Walk a -> b -> ... until back at a0; give up on dead ends.
        let mut lp = vec![a0];
        let mut path = vec![key(a0, b0)];
        used.insert(key(a0, b0), true);
        let mut cur = b0;
        let mut closed = false;
        while lp.len() <= order.len() {
            if cur == a0 {
                closed = true;
                break;
            }
            lp.push(cur);
            let next = outgoing
                .get(&cur)
                .and_then(|outs| outs.iter().find(|&&n| !used.contains_key(&key(cur, n))));
            let Some(&n) = next else { break };
            used.insert(key(cur, n), true);
            path.push(key(cur, n));
            cur = n;
        }
        if closed && lp.len() >= 3 {
            repair.fill_loops.push(lp);
        } else {
            repair.open_edges += path.len();
        }
    }
    repair.holes_filled = repair.fill_loops.len();
    repair
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_box_gets_its_lid_back() {
        // A unit cube without its top (+z) face: 10 triangles, one 4-edge hole.
        let mut tris = vec![
            [0, 2, 1],
            [0, 3, 2], // bottom
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ];
        let r = close(8, 8, &mut tris);
        assert_eq!(r.boundary_edges, 4);
        assert_eq!(r.holes_filled, 1);
        assert_eq!(r.open_edges, 0);
        let fill: Vec<_> = r.fill_triangles(8).collect();
        assert_eq!(fill.len(), 4);
        // Every directed edge of surface + fill now has exactly one twin.
        let mut all = tris.clone();
        all.extend(fill);
        let mut dir = std::collections::HashSet::new();
        for t in &all {
            for i in 0..3 {
                assert!(
                    dir.insert((t[i], t[(i + 1) % 3])),
                    "edge used twice: inconsistent winding"
                );
            }
        }
        for &(a, b) in &dir {
            assert!(dir.contains(&(b, a)), "edge {a}->{b} has no twin");
        }
    }

    #[test]
    fn weld_merges_identical_positions_only() {
        let p = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(-0.0, 0.0, 0.0),
            Vec3::X * 1.000001,
        ];
        let (reps, remap) = weld(&p);
        assert_eq!(reps, vec![0, 1, 3]);
        assert_eq!(remap, vec![0, 1, 0, 2]);
    }
}
