//! Well-composed repair of the inside set (Latecki, *3D well-composed
//! pictures*, 1997).
//!
//! The boundary of a set of voxels is a 2-manifold exactly when no 2×2×2
//! *cell* of voxels holds a critical configuration:
//!
//! - **C1**: on one face of the cell (the four voxels around a grid edge),
//!   two diagonal voxels inside and the other two outside;
//! - **C2**: exactly two antipodal voxels of one kind, the other six of the
//!   other kind.
//!
//! Equivalently (tested over all 256 masks below): the inside voxels of every
//! cell are 6-connected within the cell, and so are its outside voxels.
//!
//! [`repair`] only ever turns outside voxels inside: in a critical cell it
//! picks, among the outside voxels of the critical configurations, the one
//! whose value is closest to zero (ties: lowest corner), sets it to
//! [`flip_value`] (a small negative number), and re-examines the eight
//! cells containing that voxel, until no critical cell is left.
//! Termination: every step adds one voxel to the inside set, and a flipped
//! voxel lies in the bounding box of two inside voxels of its cell (the
//! diagonal of C1, the antipodal pair of C2, or the six inside voxels), so
//! the set never leaves its initial bounding box.

use rayon::prelude::*;

use super::field::{Field, mixed, sign_rows};

/// Corner `c` of a cell is voxel `cell + (c & 1, (c >> 1) & 1, (c >> 2) & 1)`;
/// bit `c` of a mask is set when that voxel is inside.
const fn corner(c: usize) -> [i32; 3] {
    [(c & 1) as i32, ((c >> 1) & 1) as i32, ((c >> 2) & 1) as i32]
}

/// The four corners of each of the six faces of a cell, in cyclic order.
const FACES: [[usize; 4]; 6] = [
    [0, 2, 6, 4], // x = 0: (y, z) = 00 10 11 01
    [1, 3, 7, 5], // x = 1
    [0, 4, 5, 1], // y = 0: (z, x)
    [2, 6, 7, 3], // y = 1
    [0, 1, 3, 2], // z = 0: (x, y)
    [4, 5, 7, 6], // z = 1
];

/// For every inside mask: the outside corners that take part in a critical
/// configuration (0 when the mask is not critical).
pub(crate) const CRITICAL: [u8; 256] = critical_table();

const fn critical_table() -> [u8; 256] {
    let mut t = [0u8; 256];
    let mut m = 0;
    while m < 256 {
        let mut cand = 0u8;
        // C1 on each face.
        let mut f = 0;
        while f < 6 {
            let [a, b, c, d] = FACES[f];
            let (ia, ib) = ((m >> a) & 1, (m >> b) & 1);
            if ia == (m >> c) & 1 && ib == (m >> d) & 1 && ia != ib {
                cand |= if ia == 1 {
                    (1 << b) | (1 << d)
                } else {
                    (1 << a) | (1 << c)
                };
            }
            f += 1;
        }
        // C2: two antipodal corners of one kind, six of the other.
        let ones = (m as u32).count_ones();
        let mut c = 0;
        while c < 4 {
            let pair = (1u32 << c) | (1u32 << (7 - c));
            if ones == 2 && m as u32 == pair {
                cand |= !(pair as u8);
            }
            if ones == 6 && (!(m as u32) & 0xff) == pair {
                cand |= pair as u8;
            }
            c += 1;
        }
        t[m] = cand;
        m += 1;
    }
    t
}

/// The inside mask of the cell whose lowest voxel is `cell`.
fn mask_at(field: &Field, cell: [i32; 3]) -> usize {
    let mut m = 0;
    for c in 0..8 {
        let o = corner(c);
        if field.inside([cell[0] + o[0], cell[1] + o[1], cell[2] + o[2]]) {
            m |= 1 << c;
        }
    }
    m
}

/// The value a repaired voxel gets: just inside, so that its crossings on
/// every edge to an outside neighbour (value ≥ 0) are well defined and lie
/// next to it.
pub fn flip_value(field: &Field) -> f32 {
    -(0.01 * field.voxel_size()) as f32
}

/// All critical cells, by their lowest voxel, in block then voxel order.
pub fn critical_cells(field: &Field) -> Vec<[i32; 3]> {
    let per_block: Vec<Vec<[i32; 3]>> = (0..field.block_count())
        .into_par_iter()
        .map(|b| {
            let c = field.block_coords(b);
            let mut out = Vec::new();
            if !field.block_may_cross(c) {
                return out;
            }
            let mut g = [0.0f32; 729];
            field.gather(c, &mut g);
            if !mixed(&g) {
                return out;
            }
            let o = field.block_origin(c);
            let rows = sign_rows(&g);
            for x in 0..8 {
                for y in 0..8 {
                    // Rows of corners (dx, dy) = 00, 10, 01, 11: corner bits 0..3.
                    let r = [
                        rows[x * 9 + y],
                        rows[(x + 1) * 9 + y],
                        rows[x * 9 + y + 1],
                        rows[(x + 1) * 9 + y + 1],
                    ];
                    let (all, any) = (r[0] & r[1] & r[2] & r[3], r[0] | r[1] | r[2] | r[3]);
                    let uniform = (all & (all >> 1)) | (!any & (!any >> 1));
                    let mut mixed_cells = !uniform & 0xff;
                    while mixed_cells != 0 {
                        let z = mixed_cells.trailing_zeros() as usize;
                        mixed_cells &= mixed_cells - 1;
                        let mut m = 0;
                        for (k, row) in r.iter().enumerate() {
                            m |= usize::from((row >> z) & 1) << k;
                            m |= usize::from((row >> (z + 1)) & 1) << (k + 4);
                        }
                        if CRITICAL[m] != 0 {
                            out.push([o[0] + x as i32, o[1] + y as i32, o[2] + z as i32]);
                        }
                    }
                }
            }
            out
        })
        .collect();
    per_block.concat()
}

/// Repairs `field` until it has no critical cell; returns the number of
/// voxels turned inside. Deterministic: the work list is processed in
/// order, sequentially.
pub fn repair(field: &mut Field) -> usize {
    let mut work = critical_cells(field);
    work.reverse(); // a stack, popped in block then voxel order
    let flip = flip_value(field);
    let mut flips = 0;
    while let Some(cell) = work.pop() {
        let m = mask_at(field, cell);
        let cand = CRITICAL[m];
        if cand == 0 {
            continue;
        }
        let mut best: Option<([i32; 3], f32)> = None;
        for c in 0..8 {
            if cand & (1 << c) != 0 {
                let o = corner(c);
                let v = [cell[0] + o[0], cell[1] + o[1], cell[2] + o[2]];
                let val = field.value(v);
                if best.is_none_or(|(_, b)| val < b) {
                    best = Some((v, val));
                }
            }
        }
        let (v, _) = best.expect("a critical cell has an outside candidate");
        field.set(v, flip, true);
        flips += 1;
        // The eight cells that contain v, re-examined; this one first.
        work.push(cell);
        for c in (0..8).rev() {
            let o = corner(c);
            let n = [v[0] - o[0], v[1] - o[1], v[2] - o[2]];
            if n != cell && CRITICAL[mask_at(field, n)] != 0 {
                work.push(n);
            }
        }
    }
    flips
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether the corners in `set` (a mask) are 6-connected within the cell.
    fn connected(set: u8) -> bool {
        if set == 0 {
            return true;
        }
        let start = set.trailing_zeros() as usize;
        let mut seen = 1u8 << start;
        let mut stack = vec![start];
        while let Some(c) = stack.pop() {
            for bit in [1, 2, 4] {
                let n = c ^ bit;
                if set & (1 << n) != 0 && seen & (1 << n) == 0 {
                    seen |= 1 << n;
                    stack.push(n);
                }
            }
        }
        seen == set
    }

    #[test]
    fn critical_means_a_side_is_split_within_the_cell() {
        for (m, &cand) in CRITICAL.iter().enumerate() {
            let split = !connected(m as u8) || !connected(!(m as u8));
            assert_eq!(cand != 0, split, "mask {m:08b}");
            // Candidates are outside corners.
            assert_eq!(cand as usize & m, 0, "mask {m:08b}");
        }
        let critical = CRITICAL.iter().filter(|&&c| c != 0).count();
        assert!(critical > 0 && critical < 256);
    }

    #[test]
    fn a_checkerboard_is_repaired_into_a_well_composed_set() {
        let n = 6usize;
        let vals: Vec<f32> = (0..n * n * n)
            .map(|i| {
                let (x, y, z) = (i / (n * n), (i / n) % n, i % n);
                if (x + y + z) % 2 == 0 { -0.5 } else { 0.5 }
            })
            .collect();
        let mut f = Field::from_dense([0; 3], [n; 3], &vals, 1.0, 3.0).unwrap();
        assert!(!critical_cells(&f).is_empty());
        let flips = repair(&mut f);
        assert!(flips > 0);
        assert!(critical_cells(&f).is_empty());
        assert_eq!(f.changes().voxels.len(), flips);
        assert!(f.changes().tiles.is_empty());
    }
}
