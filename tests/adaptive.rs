//! The reduced mesh keeps every guarantee of the full one: a walk reduced
//! within 0.2 voxel (the ratio of 0.01 mm at 0.05 mm voxels) is closed,
//! 2-manifold, outward, free of crossings, as many bodies as the full mesh,
//! of nearly its volume, and within the tolerance of it both ways, measured
//! here by brute force (after both passes of the reduction); a recipe with the retired `adaptivity` is refused
//! naming what replaces it.

mod common;

use common::*;
use futurist::mesh::TriMesh;
use futurist::sculpt::{Detail, Settings, sculpt};
use glam::DVec3;

/// The farthest of `points` from `mesh` (brute force over triangles whose
/// boxes come within `reach`), `reach` when none does.
fn farthest(points: &[DVec3], mesh: &TriMesh, reach: f64) -> f64 {
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    let tris: Vec<[DVec3; 3]> = mesh.triangles.iter().map(|t| t.map(p)).collect();
    let boxes: Vec<(DVec3, DVec3)> = tris
        .iter()
        .map(|t| (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2])))
        .collect();
    points
        .iter()
        .map(|&q| {
            let r = DVec3::splat(reach);
            tris.iter()
                .zip(&boxes)
                .filter(|(_, b)| (q + r).cmpge(b.0).all() && (q - r).cmple(b.1).all())
                .map(|(t, _)| futurist::mesh::simplify::point_triangle(q, t[0], t[1], t[2]))
                .fold(reach, f64::min)
        })
        .fold(0.0, f64::max)
}

/// Vertices, triangle centroids and edge midpoints of `m`.
fn samples(m: &TriMesh) -> Vec<DVec3> {
    let p = |i: u32| DVec3::from(m.positions[i as usize].map(f64::from));
    let mut out: Vec<DVec3> = (0..m.positions.len() as u32).map(p).collect();
    for t in &m.triangles {
        let [a, b, c] = t.map(p);
        out.extend([
            (a + b + c) / 3.0,
            (a + b) / 2.0,
            (b + c) / 2.0,
            (c + a) / 2.0,
        ]);
    }
    out
}

#[test]
fn a_walk_reduced_within_a_fifth_of_a_voxel_keeps_every_guarantee() {
    let scene = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let (_, base) = every_technique(3, &Settings::default()).remove(0);
    let base = Settings {
        detail: Detail::Resolution(100),
        ..base
    };
    let progress = futurist::progress::Progress::new();
    let full = sculpt(&scene, &base, &progress).unwrap();
    assert!(
        full.report.reduction.is_none(),
        "a small mesh is written whole"
    );
    let tol = 0.2 * full.report.voxel_mm;
    let s = Settings {
        tolerance: Some(tol as f32),
        ..base
    };
    let red = sculpt(&scene, &s, &progress).unwrap();
    let r = red
        .report
        .reduction
        .clone()
        .expect("tolerance asks for a reduction");
    let (n_full, n_red) = (full.mesh.triangles.len(), red.mesh.triangles.len());
    assert_eq!(r.full_triangles, n_full);
    assert!(n_red < n_full * 9 / 10, "{n_red} of {n_full} triangles");
    // The second pass (the seams along the first's cube faces) is measured
    // here too.
    assert!(r.seam_blocks_reduced > 0, "{r:?}");
    let shells = assert_sculpture(&red, "reduced");
    let full_shells = assert_sculpture(&full, "full");
    assert_eq!(shells.bodies.len(), full_shells.bodies.len());
    assert_eq!(red.report.print.self_intersections, 0);
    assert_eq!(
        futurist::mesh::intersect::self_intersections(&red.mesh, 10),
        0
    );
    // No contact either: no corner on another triangle, as MeshLab's
    // self-intersection filter would select.
    let contact = futurist::mesh::simplify::CONTACT_VOXELS * full.report.voxel_mm;
    let touching = futurist::mesh::intersect::crossing_or_touching_pairs_within(
        &red.mesh,
        10,
        u64::MAX,
        contact,
    );
    assert_eq!(touching, Some(Vec::new()));
    let (v_full, v_red) = (full.report.mesh.volume, red.report.mesh.volume);
    assert!(
        (v_red - v_full).abs() < 0.005 * v_full,
        "{v_red} against {v_full}"
    );
    let tol = f64::from(tol as f32);
    let to_full = farthest(&samples(&red.mesh), &full.mesh, 2.0 * tol);
    let from_full = farthest(&samples(&full.mesh), &red.mesh, 2.0 * tol);
    assert!(to_full <= tol * (1.0 + 1e-6), "{to_full} > {tol}");
    assert!(from_full <= tol * (1.0 + 1e-6), "{from_full} > {tol}");
    assert!(r.to_full_mm <= tol && r.from_full_mm <= tol, "{r:?}");
}

#[test]
fn a_recipe_with_adaptivity_is_refused_naming_its_replacement() {
    let err = futurist::sculpt::recipe::Recipe::from_toml(
        "count = 3\nadaptivity = 0.5\n",
        std::path::Path::new(""),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.starts_with("line 2: 'adaptivity'")
            && err.contains("`tolerance` (mm) and `max_triangles`"),
        "{err}"
    );
}
