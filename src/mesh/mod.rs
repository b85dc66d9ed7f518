//! Triangle meshes: what the mesher makes, what the checks inspect and what
//! the writers write.
//!
//! [`TriMesh::from_level_set`] turns OpenVDB's inward-wound quads into outward
//! triangles; on a closed level set at adaptivity 0 the result is closed and
//! 2-manifold, and [`check::check`] verifies that instead of assuming it.
//! [`solid::mesh_clean`] is the mesher with a guarantee: repaired into a
//! well-composed set, cleaned of dust and cavities, meshed with surface nets;
//! closed and 2-manifold whatever the level set holds.

pub mod bins;
pub mod check;
pub mod components;
pub mod export;
pub mod field;
pub mod formats;
pub mod intersect;
pub mod nets;
pub mod radix;
pub mod simplify;
pub mod solid;
pub mod thickness;
pub mod units;
pub mod wellcomposed;

use crate::error::Result;
use crate::vdb::LevelSet;

/// An indexed triangle mesh, counter-clockwise (outward) winding.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Triangles as vertex index triples.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Adds `other`'s vertices and triangles after this mesh's own (its
    /// indices moved past them), in order.
    pub fn append(&mut self, other: &TriMesh) {
        let at = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + at)));
    }

    /// A closed, outward box from `lo` to `hi` (12 triangles).
    pub fn cuboid(lo: [f32; 3], hi: [f32; 3]) -> Self {
        let corner = |k: usize| [0, 1, 2].map(|a| if k >> a & 1 == 0 { lo[a] } else { hi[a] });
        Self {
            positions: (0..8).map(corner).collect(),
            triangles: vec![
                [0, 2, 1],
                [1, 2, 3],
                [4, 5, 6],
                [5, 7, 6],
                [0, 1, 4],
                [1, 5, 4],
                [2, 6, 3],
                [3, 6, 7],
                [0, 4, 2],
                [2, 4, 6],
                [1, 3, 5],
                [3, 7, 5],
            ],
        }
    }

    /// Meshes the zero crossing of `ls` and winds it outward.
    ///
    /// Each of OpenVDB's quads (which wind inward) is reversed and split along
    /// its shorter diagonal, which keeps slivers out of flat regions.
    ///
    /// # Errors
    /// An OpenVDB exception.
    pub fn from_level_set(ls: &LevelSet) -> Result<Self> {
        let raw = ls.to_raw_mesh()?;
        let positions: Vec<[f32; 3]> = raw
            .points
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let mut triangles = Vec::with_capacity(raw.triangles.len() / 3 + raw.quads.len() / 2);
        for t in raw.triangles.chunks_exact(3) {
            triangles.push([t[2], t[1], t[0]]);
        }
        let d2 = |a: u32, b: u32| {
            let (p, q) = (positions[a as usize], positions[b as usize]);
            (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)
        };
        for q in raw.quads.chunks_exact(4) {
            // Reversed quad: q3 q2 q1 q0.
            let (a, b, c, d) = (q[3], q[2], q[1], q[0]);
            if d2(a, c) <= d2(b, d) {
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            } else {
                triangles.push([a, b, d]);
                triangles.push([b, c, d]);
            }
        }
        Ok(Self::welded(&positions, &triangles))
    }

    /// [`TriMesh::weld`], then drops the triangles that collapse. The mesher
    /// can emit two points at one place where the surface touches a voxel
    /// corner; welding here makes the checked mesh the same mesh a slicer
    /// will see.
    pub fn welded(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Self {
        let mut m = Self::weld(positions, triangles);
        m.triangles
            .retain(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
        m
    }

    /// The one weld: merges bit-identical positions (as every STL reader
    /// does; -0 and +0 are one), drops points no triangle uses and keeps
    /// every triangle, collapsed or not, in order. An index past the end of
    /// `positions` becomes `u32::MAX`, which the check counts as degenerate.
    pub fn weld(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Self {
        let mut map: std::collections::HashMap<[u32; 3], u32> =
            std::collections::HashMap::with_capacity(positions.len());
        let mut out_pos = Vec::with_capacity(positions.len());
        let mut remap = vec![u32::MAX; positions.len()];
        let mut used = vec![false; positions.len()];
        for &i in triangles.iter().flatten() {
            if let Some(u) = used.get_mut(i as usize) {
                *u = true;
            }
        }
        for (i, p) in positions.iter().enumerate() {
            if used[i] {
                remap[i] = *map
                    .entry(p.map(|c| (c + 0.0).to_bits()))
                    .or_insert_with(|| {
                        out_pos.push(*p);
                        (out_pos.len() - 1) as u32
                    });
            }
        }
        let triangles = triangles
            .iter()
            .map(|t| t.map(|i| remap.get(i as usize).copied().unwrap_or(u32::MAX)))
            .collect();
        Self {
            positions: out_pos,
            triangles,
        }
    }

    /// Axis-aligned bounds `(min, max)`; zeros for an empty mesh.
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        if self.positions.is_empty() {
            return ([0.0; 3], [0.0; 3]);
        }
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in &self.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }

    /// Signed volume by the divergence theorem (positive for outward winding).
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize].map(f64::from));
                a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0])
            })
            .sum::<f64>()
            / 6.0
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| glam::Vec3::from(self.positions[i as usize]).as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }
}
