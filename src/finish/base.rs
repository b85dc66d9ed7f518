//! The base: a plinth under the sculpture and struts down to it from every
//! body that does not reach it.

use glam::Vec3;

use super::Finishing;
use super::bridge::tubes;
use crate::error::Result;
use crate::mesh::check::vertex_shells;
use crate::vdb::LevelSet;

/// Default plinth thickness (mm).
pub const DEFAULT_THICKNESS: f32 = 3.0;

/// What the base did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct BaseReport {
    /// Plinth thickness (mm).
    pub thickness_mm: f32,
    /// Struts from bodies' lowest points down to the plinth.
    pub struts: usize,
}

/// A plinth of `thickness` under the sculpture (z from `-thickness` to a
/// voxel above 0, the footprint plus a margin), and a vertical strut of
/// `radius` from the lowest point of every body that does not reach it.
///
/// # Errors
/// An OpenVDB failure.
pub fn base(state: &mut Finishing, thickness: f32, radius: f32, blend: f32) -> Result<BaseReport> {
    let (vox, hw) = (state.voxel(), state.level_set().half_width());
    let voxel = vox as f32;
    let mesh = state.mesh()?;
    let (lo, hi) = mesh.bounds();
    let margin = 2.0 * radius;
    let (x0, x1, y0, y1) = (
        lo[0] - margin,
        hi[0] + margin,
        lo[1] - margin,
        hi[1] + margin,
    );
    let (z0, z1) = (lo[2] - thickness, lo[2] + voxel);
    let pts: Vec<f32> = (0..8u32)
        .flat_map(|i| {
            [
                if i & 1 == 0 { x0 } else { x1 },
                if i & 2 == 0 { y0 } else { y1 },
                if i & 4 == 0 { z0 } else { z1 },
            ]
        })
        .collect();
    let tris: Vec<u32> = vec![
        0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6,
        1, 3, 5, 3, 7, 5,
    ];
    // Struts from each body's lowest vertex.
    let (all, shell_of) = vertex_shells(mesh);
    let mut struts = Vec::new();
    let mut lowest: Vec<Option<Vec3>> = vec![None; all.len()];
    for (v, &s) in shell_of.iter().enumerate() {
        if s == u32::MAX {
            continue;
        }
        let p = Vec3::from(mesh.positions[v]);
        let slot = &mut lowest[s as usize];
        if slot.is_none_or(|q| p.z < q.z) {
            *slot = Some(p);
        }
    }
    for (s, p) in lowest.iter().enumerate() {
        let Some(p) = p else { continue };
        if all.get(s).is_some_and(|sh| sh.volume > 0.0) && p.z > lo[2] + 2.0 * voxel {
            struts.push(vec![
                *p + Vec3::Z * radius * 0.5,
                Vec3::new(p.x, p.y, lo[2]),
            ]);
        }
    }
    state.union(
        LevelSet::from_mesh(&pts, &tris, vox, hw, &crate::progress::Progress::new())?,
        blend,
    )?;
    if !struts.is_empty() {
        state.union(tubes(&struts, radius, vox, hw)?, blend)?;
    }
    Ok(BaseReport {
        thickness_mm: thickness,
        struts: struts.len(),
    })
}
