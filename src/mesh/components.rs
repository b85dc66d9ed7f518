//! 6-connected components of the inside and outside voxels of a [`Field`],
//! and the cleaning built on them: dust bodies removed, cavities filled.
//!
//! Components are labelled per leaf block (a union-find on 512 voxels, in
//! parallel), a tile block counting as one node of 512 voxels; then the
//! nodes on the two sides of every block face are joined in one global
//! union-find. Components are numbered in block order of their first node:
//! the same field always gives the same numbering.
//!
//! On a well-composed set (see [`super::wellcomposed`]) a 6-component is also
//! a 26-component, for the inside and for the outside: no voxel of another
//! component of the same kind is among its 26 neighbours. So removing an
//! inside component (or filling an outside one) changes every 2×2×2 cell
//! either not at all or from mixed to uniform — all the cell's voxels of
//! that kind belong to the component, being 26-adjacent to each other — and
//! the set stays well-composed.

use rayon::prelude::*;

use super::field::{BLOCK, Field, IN, OUT, local};

/// One connected component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Component {
    /// Inside (solid) or outside (air).
    pub inside: bool,
    /// Voxels in it.
    pub voxels: u64,
}

/// A labelling of a field's voxels.
pub struct Labels {
    node_base: Vec<u32>,
    /// Per leaf: each voxel's node, relative to its block's base.
    local: Vec<u16>,
    comp_of_node: Vec<u32>,
    /// The components, in block order of their first voxel.
    pub components: Vec<Component>,
}

impl Labels {
    /// The component of voxel `l` of block `b`.
    fn component(&self, field: &Field, b: usize, l: usize) -> u32 {
        let node = match field.blocks[b] {
            OUT | IN => self.node_base[b],
            leaf => self.node_base[b] + u32::from(self.local[leaf as usize * 512 + l]),
        };
        self.comp_of_node[node as usize]
    }

    /// The component of the margin: the exterior.
    pub fn exterior(&self, field: &Field) -> u32 {
        self.component(field, 0, 0)
    }
}

/// Index coordinates of voxel `l` of the block whose voxel 0 is at `o`.
fn voxel_at(o: [i32; 3], l: usize) -> [i32; 3] {
    [
        o[0] + (l >> 6) as i32,
        o[1] + ((l >> 3) & 7) as i32,
        o[2] + (l & 7) as i32,
    ]
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        // The smaller root wins: the result does not depend on the order.
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi as usize] = lo;
    }
}

/// Local labels of one leaf into `labels` (numbered in voxel order);
/// returns per label (inside, voxel count).
///
/// Runs of equal sign along z (rows of 8 voxels, as bits) are the units: a
/// run joins the runs of the same sign that overlap it in the rows at x - 1
/// and at y - 1, which is exactly 6-adjacency between their voxels.
fn label_leaf(vals: &[f32], labels: &mut [u16]) -> Vec<(bool, u32)> {
    let mut rows = [0u8; 64];
    for (r, row) in rows.iter_mut().zip(vals.chunks_exact(8)) {
        for (z, &v) in row.iter().enumerate() {
            *r |= u8::from(v < 0.0) << z;
        }
    }
    if rows.iter().all(|&r| r == 0) || rows.iter().all(|&r| r == 0xff) {
        labels.fill(0);
        return vec![(rows[0] != 0, 512)];
    }
    // Runs: (mask of z bits, inside), listed row by row; row_runs[r] is the
    // range of row r's runs.
    let mut runs: Vec<(u8, bool)> = Vec::with_capacity(128);
    let mut row_runs = [(0u16, 0u16); 64];
    for (r, &bits) in rows.iter().enumerate() {
        let start = runs.len() as u16;
        let mut z = 0;
        while z < 8 {
            let inside = (bits >> z) & 1 == 1;
            let mut end = z + 1;
            while end < 8 && ((bits >> end) & 1 == 1) == inside {
                end += 1;
            }
            let mask = ((1u16 << end) - (1u16 << z)) as u8;
            runs.push((mask, inside));
            z = end;
        }
        row_runs[r] = (start, runs.len() as u16);
    }
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    for r in 0..64 {
        let (x, y) = (r >> 3, r & 7);
        let (a0, a1) = row_runs[r];
        for prev in [(x > 0).then(|| r - 8), (y > 0).then(|| r - 1)]
            .into_iter()
            .flatten()
        {
            let (b0, b1) = row_runs[prev];
            for a in a0..a1 {
                let (ma, sa) = runs[a as usize];
                for b in b0..b1 {
                    let (mb, sb) = runs[b as usize];
                    if sa == sb && ma & mb != 0 {
                        union(&mut parent, u32::from(a), u32::from(b));
                    }
                }
            }
        }
    }
    let mut label_of_root = vec![u16::MAX; runs.len()];
    let mut info: Vec<(bool, u32)> = Vec::new();
    for r in 0..64 {
        let (a0, a1) = row_runs[r];
        for a in a0..a1 {
            let root = find(&mut parent, u32::from(a)) as usize;
            if label_of_root[root] == u16::MAX {
                label_of_root[root] = info.len() as u16;
                info.push((runs[a as usize].1, 0));
            }
            let l = label_of_root[root];
            let mask = runs[a as usize].0;
            info[l as usize].1 += mask.count_ones();
            for z in 0..8 {
                if mask & (1 << z) != 0 {
                    labels[r * 8 + z] = l;
                }
            }
        }
    }
    info
}

/// Labels the 6-connected components of inside and of outside voxels.
pub fn label(field: &Field) -> Labels {
    let nb = field.block_count();
    let leaves = field.values.len() / 512;
    let mut local_labels = vec![0u16; leaves * 512];
    let per_leaf: Vec<Vec<(bool, u32)>> = local_labels
        .par_chunks_mut(512)
        .enumerate()
        .map(|(leaf, labels)| label_leaf(&field.values[leaf * 512..leaf * 512 + 512], labels))
        .collect();
    let mut node_base = Vec::with_capacity(nb);
    let mut node_inside: Vec<bool> = Vec::new();
    let mut node_voxels: Vec<u32> = Vec::new();
    for &code in &field.blocks {
        node_base.push(node_inside.len() as u32);
        match code {
            OUT | IN => {
                node_inside.push(code == IN);
                node_voxels.push(512);
            }
            leaf => {
                for &(inside, n) in &per_leaf[leaf as usize] {
                    node_inside.push(inside);
                    node_voxels.push(n);
                }
            }
        }
    }
    let node_of = |b: usize, l: usize| -> u32 {
        match field.blocks[b] {
            OUT | IN => node_base[b],
            leaf => node_base[b] + u32::from(local_labels[leaf as usize * 512 + l]),
        }
    };
    let pairs = face_pairs(field, &node_base, &node_inside, &node_of);
    let mut parent: Vec<u32> = (0..node_inside.len() as u32).collect();
    for list in &pairs {
        for &(a, b) in list {
            union(&mut parent, a, b);
        }
    }
    let (comp_of_node, components) = components_of(&mut parent, &node_inside, &node_voxels);
    Labels {
        node_base,
        local: local_labels,
        comp_of_node,
        components,
    }
}

/// The pairs of same-side nodes that touch across each block's +x, +y and
/// +z faces, gathered per block in parallel (applied in block order).
fn face_pairs(
    field: &Field,
    node_base: &[u32],
    node_inside: &[bool],
    node_of: &(dyn Fn(usize, usize) -> u32 + Sync),
) -> Vec<Vec<(u32, u32)>> {
    let nb = field.block_count();
    let total = node_inside.len() as u32;
    (0..nb)
        .into_par_iter()
        .map(|b| {
            let c = field.block_coords(b);
            let mut out = Vec::new();
            for k in 0..3 {
                if c[k] + 1 >= field.dims[k] {
                    continue;
                }
                let mut cn = c;
                cn[k] += 1;
                let n = field.block_at(cn);
                // Blocks of one node each (tiles, uniform leaves): one test.
                let single = |b: usize| {
                    let next = if b + 1 < nb { node_base[b + 1] } else { total };
                    next - node_base[b] == 1
                };
                if single(b) && single(n) {
                    if node_inside[node_base[b] as usize] == node_inside[node_base[n] as usize] {
                        out.push((node_base[b], node_base[n]));
                    }
                    continue;
                }
                for u in 0..8 {
                    for v in 0..8 {
                        let (mut pa, mut pb) = ([0usize; 3], [0usize; 3]);
                        let (ku, kv) = ((k + 1) % 3, (k + 2) % 3);
                        pa[k] = BLOCK as usize - 1;
                        pb[k] = 0;
                        pa[ku] = u;
                        pb[ku] = u;
                        pa[kv] = v;
                        pb[kv] = v;
                        let (la, lb) = (local(pa[0], pa[1], pa[2]), local(pb[0], pb[1], pb[2]));
                        let (na, nn) = (node_of(b, la), node_of(n, lb));
                        if node_inside[na as usize] == node_inside[nn as usize]
                            && out.last() != Some(&(na, nn))
                        {
                            out.push((na, nn));
                        }
                    }
                }
            }
            out
        })
        .collect()
}

/// Numbers the union-find's roots in node order: every node's component,
/// and every component's side and voxel count.
fn components_of(
    parent: &mut [u32],
    node_inside: &[bool],
    node_voxels: &[u32],
) -> (Vec<u32>, Vec<Component>) {
    let mut comp_of_root = vec![u32::MAX; parent.len()];
    let mut comp_of_node = vec![0u32; parent.len()];
    let mut components: Vec<Component> = Vec::new();
    for node in 0..parent.len() {
        let r = find(parent, node as u32) as usize;
        if comp_of_root[r] == u32::MAX {
            comp_of_root[r] = components.len() as u32;
            components.push(Component {
                inside: node_inside[node],
                voxels: 0,
            });
        }
        let c = comp_of_root[r];
        comp_of_node[node] = c;
        components[c as usize].voxels += u64::from(node_voxels[node]);
    }
    (comp_of_node, components)
}

/// Turns every voxel of the components marked in `flip` to the other side
/// (value ∓background, recorded inactive); returns how many voxels changed.
pub fn flip_components(field: &mut Field, labels: &Labels, flip: &[bool]) -> u64 {
    let bg = field.background;
    let mut changed = 0;
    for b in 0..field.block_count() {
        let o = field.block_origin(field.block_coords(b));
        match field.blocks[b] {
            code @ (OUT | IN) => {
                if flip[labels.component(field, b, 0) as usize] {
                    let (new, v) = if code == IN { (OUT, bg) } else { (IN, -bg) };
                    field.blocks[b] = new;
                    field.changes.tiles.push((o, v));
                    changed += 512;
                }
            }
            leaf => {
                for l in 0..512 {
                    if flip[labels.component(field, b, l) as usize] {
                        let i = leaf as usize * 512 + l;
                        let v = if field.values[i] < 0.0 { bg } else { -bg };
                        field.values[i] = v;
                        let ijk = voxel_at(o, l);
                        field.changes.voxels.push((ijk, v, false));
                        changed += 1;
                    }
                }
            }
        }
    }
    changed
}

/// For every component of `labels`: the smallest value among its voxels
/// (an inside tile's voxels count as -background, an outside tile's as
/// +background) and where it is (index coordinates; the first such voxel in
/// block order).
pub fn deepest(field: &Field, labels: &Labels) -> Vec<(f32, [i32; 3])> {
    let bg = field.background;
    let mut out = vec![(f32::INFINITY, [0; 3]); labels.components.len()];
    let mut visit = |c: u32, v: f32, ijk: [i32; 3]| {
        let e = &mut out[c as usize];
        if v < e.0 {
            *e = (v, ijk);
        }
    };
    for b in 0..field.block_count() {
        let o = field.block_origin(field.block_coords(b));
        match field.blocks[b] {
            code @ (OUT | IN) => {
                let v = if code == IN { -bg } else { bg };
                visit(labels.component(field, b, 0), v, o);
            }
            leaf => {
                for l in 0..512 {
                    let v = field.values[leaf as usize * 512 + l];
                    visit(labels.component(field, b, l), v, voxel_at(o, l));
                }
            }
        }
    }
    out
}

/// What [`clean`] did, in voxels.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cleaned {
    /// Voxels of each body kept, in block order.
    pub bodies: Vec<u64>,
    /// Voxels of each dust body removed.
    pub dust: Vec<u64>,
    /// Voxels of each cavity filled.
    pub filled: Vec<u64>,
    /// Voxels of each cavity kept.
    pub cavities: Vec<u64>,
}

/// Removes inside components under `floor_voxels` voxels, then fills every
/// cavity (an outside component other than the exterior) — or, with
/// `keep_cavities`, only those under `floor_voxels`. Expects a well-composed
/// field, and keeps it so.
pub fn clean(field: &mut Field, floor_voxels: f64, keep_cavities: bool) -> Cleaned {
    let mut out = Cleaned::default();
    let mut labels = label(field);
    let small = |c: &Component| (c.voxels as f64) < floor_voxels;
    let dust: Vec<bool> = labels
        .components
        .iter()
        .map(|c| c.inside && small(c))
        .collect();
    if dust.iter().any(|&d| d) {
        out.dust = labels
            .components
            .iter()
            .zip(&dust)
            .filter(|(_, d)| **d)
            .map(|(c, _)| c.voxels)
            .collect();
        flip_components(field, &labels, &dust);
        labels = label(field);
    }
    let exterior = labels.exterior(field) as usize;
    let fill: Vec<bool> = labels
        .components
        .iter()
        .enumerate()
        .map(|(i, c)| !c.inside && i != exterior && (!keep_cavities || small(c)))
        .collect();
    if fill.iter().any(|&f| f) {
        out.filled = labels
            .components
            .iter()
            .zip(&fill)
            .filter(|(_, f)| **f)
            .map(|(c, _)| c.voxels)
            .collect();
        flip_components(field, &labels, &fill);
        labels = label(field);
    }
    let exterior = labels.exterior(field) as usize;
    for (i, c) in labels.components.iter().enumerate() {
        if c.inside {
            out.bodies.push(c.voxels);
        } else if i != exterior {
            out.cavities.push(c.voxels);
        }
    }
    out
}
