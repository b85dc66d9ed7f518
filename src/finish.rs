//! Making one printable piece: tubes that bridge separate bodies, a base to
//! stand on, smooth (filleted) unions, and meshes within a triangle budget.
//!
//! Guarantees: bridging stops when the mesh has one body (or after three
//! rounds, saying how many remain); every mesh returned by [`mesh_within`] has
//! passed the printability check.

use glam::Vec3;

use crate::error::{Error, Result};
use crate::mesh::TriMesh;
use crate::mesh::check::{check, shells, vertex_shells};
use crate::vdb::LevelSet;

/// Unions `other` into `ls`, smoothly when `blend > 0` (both bands are widened
/// to the blend radius first and the result renormalised).
///
/// # Errors
/// An OpenVDB failure.
pub fn blend_in(ls: &mut LevelSet, other: LevelSet, blend: f32) -> Result<()> {
    if blend <= 0.0 {
        return ls.csg_union(other);
    }
    let hw = band_for(ls, blend)?;
    let wide_a = ls.rebuild(0.0, hw)?;
    let wide_b = other.rebuild(0.0, hw)?;
    let mut a = wide_a;
    a.smooth_union(&wide_b, blend)?;
    *ls = a.rebuild(0.0, ls.half_width())?;
    Ok(())
}

/// Half width (voxels) that covers a blend of `blend` world units.
///
/// # Errors
/// A blend wider than a 64-voxel band.
pub fn band_for(ls: &LevelSet, blend: f32) -> Result<f32> {
    let hw = ls.half_width() + (blend / ls.voxel_size() as f32).ceil() + 1.0;
    if hw > 64.0 {
        return Err(Error::Invalid(format!(
            "--blend {blend} mm is more than 60 voxels of {} mm; lower --blend or raise --voxel",
            ls.voxel_size()
        )));
    }
    Ok(hw)
}

/// Spheres of `radius` every `radius / 2` along each polyline.
fn tube_spheres(paths: &[Vec<Vec3>], radius: f32) -> Vec<[f32; 3]> {
    let step = 0.5 * radius;
    let mut out = Vec::new();
    for path in paths {
        let Some(&first) = path.first() else { continue };
        out.push(first.to_array());
        let mut carry = 0.0;
        for w in path.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = a.distance(b);
            let mut s = step - carry;
            while s <= len {
                out.push(a.lerp(b, s / len).to_array());
                s += step;
            }
            carry = len - (s - step);
        }
        if let Some(&last) = path.last() {
            out.push(last.to_array());
        }
    }
    out
}

/// A level set of tubes of `radius` along `paths`.
///
/// # Errors
/// No paths, or an OpenVDB failure.
pub fn tubes(paths: &[Vec<Vec3>], radius: f32, voxel: f64, half_width: f32) -> Result<LevelSet> {
    let centres = tube_spheres(paths, radius);
    if centres.is_empty() {
        return Err(Error::Invalid("no bridge paths".into()));
    }
    let radii = vec![radius; centres.len()];
    LevelSet::from_spheres(&centres, &radii, voxel, half_width)
}

/// What bridging did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct BridgeReport {
    /// Bodies before bridging.
    pub bodies_before: usize,
    /// Bodies after.
    pub bodies_after: usize,
    /// Tubes along motion paths.
    pub path_tubes: usize,
    /// Straight tubes between the nearest points of bodies left apart.
    pub gap_tubes: usize,
    /// Tube radius (mm).
    pub radius_mm: f32,
}

fn bodies(mesh: &TriMesh) -> Vec<crate::mesh::check::Shell> {
    shells(mesh)
        .into_iter()
        .filter(|s| s.volume > 0.0)
        .collect()
}

/// Straight segments joining bodies along a minimum spanning tree of their
/// centroids, each between the nearest sampled surface points of the pair.
fn gap_segments(mesh: &TriMesh) -> Vec<Vec<Vec3>> {
    let (all, shell_of) = vertex_shells(mesh);
    let mut verts: Vec<Vec<Vec3>> = vec![Vec::new(); all.len()];
    for (v, &s) in shell_of.iter().enumerate() {
        if s != u32::MAX {
            verts[s as usize].push(Vec3::from(mesh.positions[v]));
        }
    }
    let body_ids: Vec<usize> = (0..all.len()).filter(|&i| all[i].volume > 0.0).collect();
    if body_ids.len() < 2 {
        return Vec::new();
    }
    let samples: Vec<Vec<Vec3>> = body_ids
        .iter()
        .map(|&i| {
            let v = &verts[i];
            let stride = (v.len() / 400).max(1);
            v.iter().step_by(stride).copied().collect()
        })
        .collect();
    let centroid: Vec<Vec3> = body_ids
        .iter()
        .map(|&i| glam::DVec3::from(all[i].centroid).as_vec3())
        .collect();
    // Prim's algorithm on centroid distances.
    let n = body_ids.len();
    let mut in_tree = vec![false; n];
    let mut best = vec![(f32::INFINITY, 0usize); n];
    in_tree[0] = true;
    for j in 1..n {
        best[j] = (centroid[0].distance(centroid[j]), 0);
    }
    let mut out = Vec::new();
    for _ in 1..n {
        let Some(j) = (0..n)
            .filter(|&j| !in_tree[j])
            .min_by(|&a, &b| best[a].0.total_cmp(&best[b].0))
        else {
            break;
        };
        in_tree[j] = true;
        let i = best[j].1;
        let (mut pa, mut pb, mut d) = (Vec3::ZERO, Vec3::ZERO, f32::INFINITY);
        for &a in &samples[i] {
            for &b in &samples[j] {
                let e = a.distance_squared(b);
                if e < d {
                    (pa, pb, d) = (a, b, e);
                }
            }
        }
        out.push(vec![pa, pb]);
        for k in 0..n {
            if !in_tree[k] {
                let e = centroid[j].distance(centroid[k]);
                if e < best[k].0 {
                    best[k] = (e, j);
                }
            }
        }
    }
    out
}

/// Joins the bodies of `ls` into one with tubes of `radius`: first along the
/// motion `paths` (print mm), then, for bodies still apart, straight tubes
/// between their nearest points along a spanning tree.
///
/// # Errors
/// An OpenVDB failure.
pub fn bridge(
    ls: &mut LevelSet,
    paths: &[Vec<Vec3>],
    radius: f32,
    blend: f32,
    adaptivity: f64,
) -> Result<BridgeReport> {
    let voxel = ls.voxel_size();
    let hw = ls.half_width();
    let mut mesh = TriMesh::from_level_set(ls, adaptivity)?;
    let mut report = BridgeReport {
        bodies_before: bodies(&mesh).len(),
        radius_mm: radius,
        ..Default::default()
    };
    if report.bodies_before > 1 && !paths.is_empty() {
        blend_in(ls, tubes(paths, radius, voxel, hw)?, blend)?;
        report.path_tubes = paths.len();
        mesh = TriMesh::from_level_set(ls, adaptivity)?;
    }
    for _ in 0..3 {
        if bodies(&mesh).len() <= 1 {
            break;
        }
        let segs = gap_segments(&mesh);
        report.gap_tubes += segs.len();
        blend_in(ls, tubes(&segs, radius, voxel, hw)?, blend)?;
        mesh = TriMesh::from_level_set(ls, adaptivity)?;
    }
    report.bodies_after = bodies(&mesh).len();
    Ok(report)
}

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
pub fn base(
    ls: &mut LevelSet,
    thickness: f32,
    radius: f32,
    blend: f32,
    adaptivity: f64,
) -> Result<BaseReport> {
    let voxel = ls.voxel_size() as f32;
    let mesh = TriMesh::from_level_set(ls, adaptivity)?;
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
    let slab = LevelSet::from_mesh(&pts, &tris, ls.voxel_size(), ls.half_width())?;
    blend_in(ls, slab, blend)?;
    // Struts from each body's lowest vertex.
    let (all, shell_of) = vertex_shells(&mesh);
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
    if !struts.is_empty() {
        blend_in(
            ls,
            tubes(&struts, radius, f64::from(voxel), ls.half_width())?,
            blend,
        )?;
    }
    Ok(BaseReport {
        thickness_mm: thickness,
        struts: struts.len(),
    })
}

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
    Err(Error::Invalid(format!(
        "cannot reduce the mesh to --max-triangles {limit} and keep it printable (smallest printable try: {smallest} triangles); raise --max-triangles or lower --resolution"
    )))
}
