//! Meshing within a triangle budget.

use crate::error::{Error, Result};
use crate::mesh::TriMesh;
use crate::mesh::check::check;
use crate::vdb::LevelSet;

/// Meshes `ls`, reducing to at most `max_triangles` by raising OpenVDB's
/// adaptivity in steps; returns the mesh and the adaptivity used. Never
/// returns a mesh that fails the printability check.
///
/// # Errors
/// No adaptivity gives a printable mesh within the budget.
pub fn mesh_within(
    ls: &LevelSet,
    adaptivity: f64,
    max_triangles: Option<usize>,
) -> Result<(TriMesh, f64)> {
    let mesh = TriMesh::from_level_set(ls, adaptivity)?;
    let Some(limit) = max_triangles else {
        return Ok((mesh, adaptivity));
    };
    if mesh.triangles.len() <= limit {
        return Ok((mesh, adaptivity));
    }
    let mut a = adaptivity;
    let mut smallest = mesh.triangles.len();
    while a < 1.0 {
        a = (a + 0.1).min(1.0);
        let m = TriMesh::from_level_set(ls, a)?;
        smallest = smallest.min(m.triangles.len());
        if m.triangles.len() <= limit && check(&m).printable() {
            return Ok((m, a));
        }
    }
    Err(Error::Reduce { limit, smallest })
}
