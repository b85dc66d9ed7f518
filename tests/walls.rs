//! `check` judges the solid: its wall verdict is monotonic in the limit, the
//! same at any tessellation of one solid, thin everywhere for a solid
//! smaller than the limit, and its thinnest wall is the solid's.

use std::collections::HashMap;

use futurist::mesh::TriMesh;
use futurist::mesh::check::check;
use futurist::print::{PrintSettings, print_check};

mod common;

/// A closed cylinder along x: `n` sides, diameter `d`, length `len`.
fn rod(n: u32, d: f32, len: f32) -> TriMesh {
    let mut m = TriMesh::default();
    for end in [0.0, len] {
        for k in 0..n {
            let a = k as f32 / n as f32 * std::f32::consts::TAU;
            m.positions
                .push([end, 0.5 * d * a.cos(), 0.5 * d * a.sin()]);
        }
    }
    m.positions.push([0.0; 3]);
    m.positions.push([len, 0.0, 0.0]);
    let (c0, c1) = (2 * n, 2 * n + 1);
    for k in 0..n {
        let (a, b) = (k, (k + 1) % n);
        m.triangles.push([a, b, n + b]);
        m.triangles.push([a, n + b, n + a]);
        m.triangles.push([c0, b, a]);
        m.triangles.push([c1, n + a, n + b]);
    }
    m
}

/// Each triangle split in four at its edges' midpoints (shared, so the mesh
/// stays closed).
fn subdivide(m: &TriMesh) -> TriMesh {
    let mut out = TriMesh {
        positions: m.positions.clone(),
        triangles: Vec::new(),
    };
    let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
    let mut midpoint = |a: u32, b: u32, out: &mut TriMesh| {
        *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (p, q) = (out.positions[a as usize], out.positions[b as usize]);
            out.positions.push([0, 1, 2].map(|k| 0.5 * (p[k] + q[k])));
            out.positions.len() as u32 - 1
        })
    };
    for &[a, b, c] in &m.triangles {
        let (ab, bc, ca) = (
            midpoint(a, b, &mut out),
            midpoint(b, c, &mut out),
            midpoint(c, a, &mut out),
        );
        out.triangles
            .extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    out
}

/// Each triangle split in three at a point near one edge: two slivers.
fn slivers(m: &TriMesh) -> TriMesh {
    let mut out = TriMesh {
        positions: m.positions.clone(),
        triangles: Vec::new(),
    };
    for &[a, b, c] in &m.triangles {
        let (p, q, r) = (
            m.positions[a as usize],
            m.positions[b as usize],
            m.positions[c as usize],
        );
        out.positions
            .push([0, 1, 2].map(|k| 0.49 * p[k] + 0.49 * q[k] + 0.02 * r[k]));
        let s = out.positions.len() as u32 - 1;
        out.triangles.extend([[a, b, s], [b, c, s], [c, a, s]]);
    }
    out
}

fn scaled(mut m: TriMesh, f: f32) -> TriMesh {
    for p in &mut m.positions {
        *p = p.map(|v| v * f);
    }
    m
}

fn walls(m: &TriMesh, min_wall: f32) -> Option<f32> {
    let r = print_check(
        m,
        &PrintSettings {
            min_wall,
            bed: None,
            probe_voxel: None,
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert!(r.mesh.printable(), "{:?}", r.mesh.failure());
    r.thinnest_wall
}

const LIMITS: [f32; 8] = [0.1, 0.2, 0.3, 0.45, 0.6, 0.8, 1.2, 2.0];

/// Thin at every limit from the first one it is thin at.
fn assert_monotonic(m: &TriMesh, what: &str) -> Vec<Option<f32>> {
    let found: Vec<Option<f32>> = LIMITS.iter().map(|l| walls(m, *l)).collect();
    if let Some(first) = found.iter().position(Option::is_some) {
        assert!(
            found[first..].iter().all(Option::is_some),
            "{what}: thin at {} mm but not at every larger limit: {found:?}",
            LIMITS[first]
        );
    }
    found
}

fn tessellations(m: TriMesh) -> [(&'static str, TriMesh); 4] {
    let fine = subdivide(&subdivide(&m));
    let tiny = subdivide(&subdivide(&fine));
    let thin = slivers(&m);
    [
        ("coarse", m),
        ("subdivided", fine),
        ("tiny triangles", tiny),
        ("slivers", thin),
    ]
}

#[test]
fn a_plate_is_thin_from_its_thickness_up_at_any_tessellation() {
    for (what, m) in tessellations(TriMesh::cuboid([0.0; 3], [20.0, 20.0, 0.5])) {
        let found = assert_monotonic(&m, what);
        for (l, t) in LIMITS.iter().zip(&found) {
            if *l < 0.5 {
                assert!(t.is_none(), "{what}: a 0.5 mm plate thin at {l} mm: {t:?}");
            }
            if *l > 0.6 {
                let t = t.unwrap_or_else(|| panic!("{what}: a 0.5 mm plate passes {l} mm"));
                assert!((t - 0.5).abs() < 0.05, "{what} at {l} mm: {t} mm");
            }
        }
    }
}

#[test]
fn a_rod_is_thin_from_its_diameter_up_at_any_tessellation() {
    for sides in [16, 64] {
        for (what, m) in tessellations(rod(sides, 1.0, 20.0)) {
            let what = format!("{sides}-sided rod, {what}");
            let found = assert_monotonic(&m, &what);
            for (l, t) in LIMITS.iter().zip(&found) {
                if *l < 0.9 {
                    assert!(t.is_none(), "{what}: a 1 mm rod thin at {l} mm: {t:?}");
                }
                if *l > 1.1 {
                    let t = t.unwrap_or_else(|| panic!("{what}: a 1 mm rod passes {l} mm"));
                    assert!((t - 1.0).abs() < 0.15, "{what} at {l} mm: {t} mm");
                }
            }
        }
    }
}

/// A walking figure sculpted by futurist (8 copies of CesiumMan, 40 mm).
fn figure() -> TriMesh {
    let scene = futurist::scene::load_path(&common::data("CesiumMan/CesiumMan.glb")).unwrap();
    let settings = futurist::sculpt::Settings {
        technique: futurist::sculpt::Technique::Temporal(futurist::technique::temporal::Settings {
            steps: futurist::technique::temporal::Steps::Count(8),
            ..Default::default()
        }),
        size: 40.0,
        detail: futurist::sculpt::Detail::Resolution(160),
        ..common::geometry_only()
    };
    futurist::sculpt::sculpt(&scene, &settings, &futurist::progress::Progress::new())
        .unwrap()
        .mesh
}

#[test]
fn a_figure_gets_one_verdict_at_any_tessellation_and_is_monotonic() {
    let base = figure();
    let reference: Vec<Option<f32>> = LIMITS.iter().map(|l| walls(&base, *l)).collect();
    assert!(
        reference.iter().any(Option::is_some) && reference[0].is_none(),
        "{reference:?}"
    );
    for (what, m) in tessellations(base)
        .into_iter()
        .skip(1)
        .take(1)
        .chain([("slivers", slivers(&figure()))])
    {
        let found = assert_monotonic(&m, what);
        for ((l, a), b) in LIMITS.iter().zip(&reference).zip(&found) {
            assert_eq!(a.is_some(), b.is_some(), "{what} at {l} mm: {a:?} vs {b:?}");
            if let (Some(a), Some(b)) = (a, b) {
                assert!(
                    (a - b).abs() <= 0.35 * l.max(0.3),
                    "{what} at {l} mm: {a} vs {b}"
                );
            }
        }
    }
}

#[test]
fn a_figure_smaller_than_the_limit_is_thin_everywhere() {
    // The figure read in metres as millimetres: 2.5 mm tall.
    let m = figure();
    let (lo, hi) = m.bounds();
    let tiny = scaled(m, 2.5 / (hi[2] - lo[2]));
    let found = assert_monotonic(&tiny, "2.5 mm figure");
    for (l, t) in LIMITS.iter().zip(&found) {
        if *l >= 0.6 {
            let t = t.unwrap_or_else(|| panic!("a 2.5 mm figure passes {l} mm walls"));
            assert!(t < *l, "{t} at {l}");
        }
    }
    // A block smaller than the limit in one direction, and one in every
    // direction: no ball of the limit fits, so they are thin.
    for (hi, what) in [([10.0, 10.0, 0.3], "sheet"), ([0.3, 0.3, 0.3], "speck")] {
        let m = TriMesh::cuboid([0.0; 3], hi);
        assert!(check(&m).printable());
        let t = walls(&m, 0.8).unwrap_or_else(|| panic!("a {what} passes 0.8 mm walls"));
        assert!((t - 0.3).abs() < 0.05, "{what}: {t}");
    }
}

#[test]
fn check_hints_at_units_and_rescales() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tiny.stl");
    let m = TriMesh::cuboid([0.0; 3], [0.02, 0.02, 0.03]); // a 30 mm block in metres
    std::fs::write(&path, futurist::mesh::formats::MeshFormat::Stl.bytes(&m)).unwrap();
    let p = path.to_str().unwrap();
    let o = common::futurist(&["check", p]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("looks like it is in metres") && out.contains("--units m"),
        "{out}"
    );
    let o = common::futurist(&["check", p, "--json"]);
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        r["unit_hint"]
            .as_str()
            .unwrap()
            .contains("`units` m makes it 30 mm"),
        "the report names the setting by key: {r}"
    );
    assert_eq!(o.status.code(), Some(1), "{out}");
    let o = common::futurist(&["check", p, "--units", "m", "--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(r["unit_hint"].is_null(), "{r}");
    let v = r["mesh"]["volume"].as_f64().unwrap();
    assert!((v - 12_000.0).abs() < 1.0, "{v}");
    let png = dir.path().join("tiny.png");
    let o = common::futurist(&["render", p, "-o", png.to_str().unwrap(), "--pixels", "64"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--units m"),
        "render gives the hint too"
    );
    let o = common::futurist(&["check", p, "--scale", "0"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--scale"));
}

/// The probe as `check` runs it (settling what it can first) and measuring
/// every voxel give the same walls, voxel for voxel, and the same triangles
/// for the rays.
fn assert_settled_probe_is_exact(m: &TriMesh, min_wall: f32, what: &str) -> usize {
    use futurist::print::walls::{Measuring, probe_measuring, voxel_for};
    let (lo, hi) = m.bounds();
    let voxel = voxel_for(lo, hi, m.area(), min_wall);
    let all = probe_measuring(m, lo, hi, voxel, min_wall, Measuring::All);
    let open = probe_measuring(m, lo, hi, voxel, min_wall, Measuring::Open);
    assert_eq!(all.thinnest, open.thinnest, "{what} at {min_wall}");
    let first = |a: &[[f32; 3]], b: &[[f32; 3]]| a.iter().zip(b).position(|(p, q)| p != q);
    assert!(
        all.points == open.points,
        "{what} at {min_wall}: {} thin voxels measuring all, {} settled first, first apart at {:?}",
        all.points.len(),
        open.points.len(),
        first(&all.points, &open.points)
    );
    let apart = all
        .ray_from
        .iter()
        .zip(&open.ray_from)
        .filter(|(a, b)| a != b);
    assert_eq!(
        apart.count(),
        0,
        "{what} at {min_wall}: rays from other triangles"
    );
    all.points.len()
}

#[test]
fn settling_first_changes_no_wall() {
    let mut thin = 0;
    let figure = figure();
    let (lo, hi) = figure.bounds();
    let tiny = scaled(figure.clone(), 2.5 / (hi[2] - lo[2]));
    let mut shapes = vec![
        ("figure", figure.clone()),
        ("slivered figure", slivers(&figure)),
        ("2.5 mm figure", tiny),
        ("rod", rod(24, 0.5, 12.0)),
        ("plate", TriMesh::cuboid([0.0; 3], [20.0, 20.0, 0.5])),
    ];
    // A block with a fin, a sheet, a rod and a plate under it.
    let mut parts = TriMesh::default();
    for (lo, hi) in [
        ([0.0, 0.0, 0.0], [8.0, 8.0, 0.6]),
        ([1.5, 1.5, 2.0], [4.5, 4.5, 5.0]),
        ([6.0, 1.0, 1.5], [6.3, 7.0, 6.5]),
        ([4.0, 2.0, 3.0], [7.5, 4.0, 3.3]),
        ([2.0, 2.0, 0.6], [2.4, 2.4, 2.0]),
    ] {
        parts.append(&TriMesh::cuboid(lo, hi));
    }
    shapes.push(("block with fins", parts));
    for (what, m) in &shapes {
        for l in LIMITS {
            thin += assert_settled_probe_is_exact(m, l, what);
        }
    }
    // The comparison saw walls, not only their absence.
    assert!(thin > 1000, "{thin}");
}
