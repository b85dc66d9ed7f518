//! Surface nets on a [`Field`]: one vertex per cell (2×2×2 voxel centres)
//! with a sign change, one quad per sign-changing grid edge.
//!
//! - The vertex of a cell is the mean of the linear-interpolation crossings
//!   on its sign-changing edges, clamped to `[CLAMP, 1 - CLAMP]` of the cell
//!   on each axis: vertices of different cells never coincide, not even
//!   after rounding to f32 (coordinates stay below [`super::field::MAX_COORD`]
//!   voxels).
//! - The quad of grid edge (p, p + e) joins the four cells around it, wound
//!   so that its normal points from the inside voxel to the outside one, and
//!   is split along the diagonal whose two triangles' normals agree best
//!   (ties: the shorter diagonal).
//!
//! On a well-composed field every cell face has 0 or 2 sign-changing edges
//! (4 is C1), so every mesh edge between two cells has 0 or 2 quads, in
//! opposite directions; and every cell's sign-changing edges form one cycle
//! around its vertex (two would need a side split within the cell, C1 or C2),
//! so every vertex fan is one disk. A diagonal joins two cells that share a
//! single grid edge, so it belongs to that edge's quad only. The mesh is
//! closed, 2-manifold and oriented by construction.
//!
//! Output order is blocks in grid order, then voxels in block order: the
//! same field gives the same bytes on any number of threads.

use rayon::prelude::*;

use super::TriMesh;
use super::field::{BLOCK, Field, mixed, sign_rows};

/// How far inside its cell (fraction of a voxel) a vertex is kept.
pub const CLAMP: f64 = 0.02;

/// The 12 edges of a cell as corner pairs (corner c = (c&1, c>>1&1, c>>2&1)).
pub(crate) const EDGES: [(usize, usize); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

struct BlockVerts {
    /// Bit l set: cell l of the block has a vertex.
    bits: [u64; 8],
    /// Vertices before word w of `bits`.
    before: [u16; 8],
    positions: Vec<[f32; 3]>,
}

#[inline]
fn g(vals: &[f32; 729], x: usize, y: usize, z: usize) -> f32 {
    vals[x * 81 + y * 9 + z]
}

fn block_vertices(field: &Field, b: usize) -> BlockVerts {
    let mut out = BlockVerts {
        bits: [0; 8],
        before: [0; 8],
        positions: Vec::new(),
    };
    let c = field.block_coords(b);
    if !field.block_may_cross(c) {
        return out;
    }
    let mut vals = [0.0f32; 729];
    field.gather(c, &mut vals);
    if !mixed(&vals) {
        return out;
    }
    let o = field.block_origin(c);
    let vs = field.voxel_size();
    let rows = sign_rows(&vals);
    for x in 0..8 {
        for y in 0..8 {
            let (r00, r10) = (rows[x * 9 + y], rows[(x + 1) * 9 + y]);
            let (r01, r11) = (rows[x * 9 + y + 1], rows[(x + 1) * 9 + y + 1]);
            let (all, any) = (r00 & r10 & r01 & r11, r00 | r10 | r01 | r11);
            // Cells (x, y, z) whose eight voxels are all inside, or all outside.
            let uniform = (all & (all >> 1)) | (!any & (!any >> 1));
            let mut surface = !uniform & 0xff;
            while surface != 0 {
                let z = surface.trailing_zeros() as usize;
                surface &= surface - 1;
                let mut corner = [0.0f32; 8];
                let mut m = 0u32;
                for (k, v) in corner.iter_mut().enumerate() {
                    *v = g(&vals, x + (k & 1), y + ((k >> 1) & 1), z + ((k >> 2) & 1));
                    if *v < 0.0 {
                        m |= 1 << k;
                    }
                }
                if m == 0 || m == 255 {
                    continue;
                }
                let mut sum = [0.0f64; 3];
                let mut n = 0.0f64;
                for &(a, bb) in &EDGES {
                    let (va, vb) = (corner[a], corner[bb]);
                    if (va < 0.0) != (vb < 0.0) {
                        // va - vb is nonzero: one is < 0, the other >= 0.
                        let t = f64::from(va) / (f64::from(va) - f64::from(vb));
                        for (k, s) in sum.iter_mut().enumerate() {
                            let (pa, pb) = (((a >> k) & 1) as f64, ((bb >> k) & 1) as f64);
                            *s += pa + t * (pb - pa);
                        }
                        n += 1.0;
                    }
                }
                let l = (x << 6) | (y << 3) | z;
                out.bits[l >> 6] |= 1 << (l & 63);
                let p = [0, 1, 2].map(|k| {
                    let f = (sum[k] / n).clamp(CLAMP, 1.0 - CLAMP);
                    let cell = [x, y, z][k] as i32 + o[k];
                    ((f64::from(cell) + f) * vs) as f32
                });
                out.positions.push(p);
            }
        }
    }
    let mut acc = 0u16;
    for w in 0..8 {
        out.before[w] = acc;
        acc += out.bits[w].count_ones() as u16;
    }
    out
}

/// The quads' triangles of block `b`, given every block's vertices.
fn block_triangles(
    field: &Field,
    b: usize,
    verts: &[BlockVerts],
    base: &[u32],
    positions: &[[f32; 3]],
) -> Vec<[u32; 3]> {
    let mut tris = Vec::with_capacity(2 * verts[b].positions.len() + 8);
    // A sign-changing edge from a voxel p of this block gives the cell at p
    // (in this block) a vertex: no vertex, no quad.
    if verts[b].positions.is_empty() {
        return tris;
    }
    let c = field.block_coords(b);
    let mut vals = [0.0f32; 729];
    field.gather(c, &mut vals);
    // The vertex of the cell at block-local coordinates q (each in -1..8).
    let vertex = |q: [i32; 3]| -> u32 {
        let mut cb = c;
        let mut l = [0usize; 3];
        for k in 0..3 {
            if q[k] < 0 {
                cb[k] -= 1; // never below 0: sign changes stay off the margin
                l[k] = (q[k] + BLOCK) as usize;
            } else {
                l[k] = q[k] as usize;
            }
        }
        let nb = field.block_at(cb);
        let li = (l[0] << 6) | (l[1] << 3) | l[2];
        let bv = &verts[nb];
        let word = bv.bits[li >> 6];
        debug_assert!(word & (1 << (li & 63)) != 0, "cell without a vertex");
        let below = (word & ((1u64 << (li & 63)) - 1)).count_ones() as u16;
        base[nb] + u32::from(bv.before[li >> 6] + below)
    };
    let rows = sign_rows(&vals);
    for x in 0..8i32 {
        for y in 0..8i32 {
            let r = rows[x as usize * 9 + y as usize];
            // Sign changes from (x, y, z) along x, y and z, as bits of z.
            let along = [
                r ^ rows[(x as usize + 1) * 9 + y as usize],
                r ^ rows[x as usize * 9 + y as usize + 1],
                r ^ (r >> 1),
            ];
            for (k, &changes) in along.iter().enumerate() {
                let mut changes = changes & 0xff;
                while changes != 0 {
                    let z = changes.trailing_zeros() as i32;
                    changes &= changes - 1;
                    let here = [x, y, z];
                    let a = r & (1 << z) != 0;
                    // Cells around the edge, counter-clockwise about +axis k.
                    let (u, v) = ((k + 1) % 3, (k + 2) % 3);
                    let cell = |du: i32, dv: i32| {
                        let mut q = here;
                        q[u] += du;
                        q[v] += dv;
                        vertex(q)
                    };
                    let mut quad = [cell(-1, -1), cell(0, -1), cell(0, 0), cell(-1, 0)];
                    if !a {
                        quad.reverse(); // inside at p + e: normal along -axis
                    }
                    tris.extend(split_quad(quad, positions));
                }
            }
        }
    }
    tris
}

/// The two triangles of `quad` (wound as given), split along the diagonal
/// whose triangles' normals agree best; ties go to the shorter diagonal.
fn split_quad(quad: [u32; 4], positions: &[[f32; 3]]) -> [[u32; 3]; 2] {
    let [q0, q1, q2, q3] = quad.map(|i| glam::Vec3::from(positions[i as usize]));
    // Cosine between the two triangles' normals (f32 is plenty to rank two
    // splits).
    let agree = |a: glam::Vec3, b: glam::Vec3, c: glam::Vec3, d: glam::Vec3| {
        let n1 = (b - a).cross(c - a);
        let n2 = (c - a).cross(d - a);
        n1.dot(n2)
            / (n1.length_squared() * n2.length_squared())
                .sqrt()
                .max(1e-30)
    };
    // Diagonal q0-q2 gives (q0 q1 q2) (q0 q2 q3); q1-q3 gives (q1 q2 q3)
    // (q1 q3 q0).
    let s02 = agree(q0, q1, q2, q3);
    let s13 = agree(q1, q2, q3, q0);
    let use02 = if (s02 - s13).abs() > 1e-5 {
        s02 > s13
    } else {
        q0.distance_squared(q2) <= q1.distance_squared(q3)
    };
    let [i0, i1, i2, i3] = quad;
    if use02 {
        [[i0, i1, i2], [i0, i2, i3]]
    } else {
        [[i1, i2, i3], [i1, i3, i0]]
    }
}

/// Meshes the field. Call on a well-composed field (see
/// [`super::wellcomposed::repair`]) for the manifold guarantee.
pub fn surface_nets(field: &Field) -> TriMesh {
    let nb = field.block_count();
    let verts: Vec<BlockVerts> = (0..nb)
        .into_par_iter()
        .map(|b| block_vertices(field, b))
        .collect();
    let mut base = Vec::with_capacity(nb);
    let mut total = 0u32;
    for v in &verts {
        base.push(total);
        total += v.positions.len() as u32;
    }
    let mut positions = Vec::with_capacity(total as usize);
    for v in &verts {
        positions.extend_from_slice(&v.positions);
    }
    let tris: Vec<Vec<[u32; 3]>> = (0..nb)
        .into_par_iter()
        .map(|b| block_triangles(field, b, &verts, &base, &positions))
        .collect();
    TriMesh {
        positions,
        triangles: tris.concat(),
    }
}
