//! The guaranteed mesher (`mesh::solid`): exhaustive cell configurations,
//! seeded random fields, analytic level sets, dust and cavities.
//!
//! Every mesh is checked the same way ([`assert_guarantees`]): printable (or
//! empty when nothing is inside), unchanged by welding, every shell's Euler
//! characteristic 2 - 2g with g >= 0, every vertex strictly inside a cell,
//! and the report's bodies and cavities are the mesh's positive and negative
//! shells.

mod common;

use futurist::mesh::TriMesh;
use futurist::mesh::check::{check, vertex_shells};
use futurist::mesh::field::Field;
use futurist::mesh::solid::{CleanReport, CleanSettings, mesh_clean, mesh_field};
use futurist::mesh::wellcomposed::critical_cells;
use futurist::technique::exploded::Rng; // SplitMix64
use futurist::vdb::LevelSet;

fn floor0() -> CleanSettings {
    CleanSettings {
        floor_mm3: 0.0,
        keep_cavities: false,
    }
}

/// Asserts everything the mesher promises about `mesh` made from `field`.
fn assert_guarantees(what: &str, mesh: &TriMesh, field: &Field, report: &CleanReport) {
    assert!(
        critical_cells(field).is_empty(),
        "{what}: critical cells left"
    );
    if report.bodies == 0 {
        assert!(
            mesh.triangles.is_empty(),
            "{what}: triangles with nothing inside"
        );
        return;
    }
    let r = check(mesh);
    assert!(r.printable(), "{what}: {:?}", r.failure());
    assert_eq!(r.bodies, report.bodies, "{what}: bodies");
    assert_eq!(r.cavities, report.cavities_kept, "{what}: cavities");
    assert_eq!(
        r.shells,
        report.bodies + report.cavities_kept,
        "{what}: shells"
    );
    let w = TriMesh::welded(&mesh.positions, &mesh.triangles);
    assert_eq!(
        (w.positions.len(), w.triangles.len()),
        (mesh.positions.len(), mesh.triangles.len()),
        "{what}: welding changed the mesh"
    );
    // Euler characteristic per shell: V - E + F = 2 - 2g, E = 3F / 2.
    let (shells, of_vertex) = vertex_shells(mesh);
    let mut v = vec![0i64; shells.len()];
    for &s in &of_vertex {
        v[s as usize] += 1;
    }
    for (i, s) in shells.iter().enumerate() {
        let f = s.triangles as i64;
        assert_eq!(f % 2, 0, "{what}: odd face count");
        let chi = v[i] - 3 * f / 2 + f;
        assert!(chi <= 2 && chi % 2 == 0, "{what}: shell {i} has χ = {chi}");
    }
    // Every vertex strictly inside a cell (clamped to [0.02, 0.98]; f32
    // rounding far from the origin takes up to 0.008 of that).
    // And that cell is a surface cell (its eight voxels not all on one side),
    // a different one for every vertex.
    let vs = field.voxel_size();
    let mut cells = std::collections::HashSet::new();
    for p in &mesh.positions {
        for &c in p {
            let f = (f64::from(c) / vs).rem_euclid(1.0);
            assert!(
                (0.01..=0.99).contains(&f),
                "{what}: vertex {p:?} on a cell boundary"
            );
        }
        let cell = p.map(|c| (f64::from(c) / vs).floor() as i32);
        let inside = (0..8)
            .filter(|k| {
                field.inside([
                    cell[0] + (k & 1),
                    cell[1] + ((k >> 1) & 1),
                    cell[2] + ((k >> 2) & 1),
                ])
            })
            .count();
        assert!(
            (1..8).contains(&inside),
            "{what}: vertex {p:?} in a cell without a crossing"
        );
        assert!(cells.insert(cell), "{what}: two vertices in cell {cell:?}");
    }
}

/// Meshes dense values (x-major) with floor 0 and checks the guarantees.
fn run_dense(what: &str, dims: [usize; 3], values: &[f32], voxel: f64) -> (TriMesh, CleanReport) {
    run_dense_at(what, [0, 0, 0], dims, values, voxel)
}

fn run_dense_at(
    what: &str,
    origin: [i32; 3],
    dims: [usize; 3],
    values: &[f32],
    voxel: f64,
) -> (TriMesh, CleanReport) {
    let mut field = Field::from_dense(origin, dims, values, voxel, 3.0 * voxel as f32).unwrap();
    let (mesh, report) = mesh_field(&mut field, &floor0());
    assert_guarantees(what, &mesh, &field, &report);
    (mesh, report)
}

/// Inside/outside values for a bit pattern, with magnitudes from `rng`
/// (`None`: all ±1; outside values may be exactly 0).
fn pattern(bits: u32, n: usize, rng: &mut Option<Rng>) -> Vec<f32> {
    (0..n)
        .map(|i| {
            let inside = (bits >> i) & 1 == 1;
            let mag = match rng {
                None => 1.0,
                Some(r) => {
                    let u = r.unit();
                    if !inside && u < 0.15 { 0.0 } else { 0.001 + u }
                }
            };
            if inside { -mag } else { mag }
        })
        .collect()
}

#[test]
fn all_256_configurations_of_one_cell() {
    for m in 0..256u32 {
        for seed in [None, Some(1), Some(2), Some(3)] {
            let mut rng = seed.map(Rng::new);
            let vals = pattern(m, 8, &mut rng);
            let (_, r) = run_dense(&format!("cell {m:08b} {seed:?}"), [2, 2, 2], &vals, 1.0);
            assert_eq!(r.bodies, usize::from(m != 0), "cell {m:08b}");
        }
    }
}

#[test]
fn all_4096_configurations_of_two_adjacent_cells() {
    for m in 0..4096u32 {
        for seed in [None, Some(u64::from(m) + 7)] {
            let mut rng = seed.map(Rng::new);
            let vals = pattern(m, 12, &mut rng);
            for dims in [[2, 2, 3], [3, 2, 2]] {
                run_dense(
                    &format!("cells {m:012b} {dims:?} {seed:?}"),
                    dims,
                    &vals,
                    0.5,
                );
            }
        }
    }
}

#[test]
fn seeded_random_fields() {
    let mut rng = Rng::new(2024);
    for case in 0..3000 {
        let n = 6 + (rng.next_u64() % 5) as usize;
        let dims = [
            n,
            6 + (rng.next_u64() % 5) as usize,
            6 + (rng.next_u64() % 5) as usize,
        ];
        let len = dims[0] * dims[1] * dims[2];
        let kind = case % 3;
        let vals: Vec<f32> = match kind {
            // White noise, biased so that some grids are mostly inside.
            0 => {
                let bias = rng.unit() - 0.5;
                (0..len).map(|_| rng.unit() - 0.5 + bias).collect()
            }
            // Unions of random balls (some tiny, some touching).
            1 => {
                let balls: Vec<([f32; 3], f32)> = (0..1 + rng.next_u64() % 5)
                    .map(|_| {
                        (
                            [0, 1, 2].map(|k| rng.unit() * dims[k] as f32),
                            0.3 + rng.unit() * 3.0,
                        )
                    })
                    .collect();
                (0..len)
                    .map(|i| {
                        let p = [
                            i / (dims[1] * dims[2]),
                            (i / dims[2]) % dims[1],
                            i % dims[2],
                        ]
                        .map(|c| c as f32);
                        balls
                            .iter()
                            .map(|(c, r)| {
                                ((p[0] - c[0]).powi(2)
                                    + (p[1] - c[1]).powi(2)
                                    + (p[2] - c[2]).powi(2))
                                .sqrt()
                                    - r
                            })
                            .fold(f32::INFINITY, f32::min)
                    })
                    .collect()
            }
            // Checkerboards of period 1 or 2, with a random hole pattern.
            _ => {
                let period = 1 + (rng.next_u64() % 2) as usize;
                (0..len)
                    .map(|i| {
                        let p = [
                            i / (dims[1] * dims[2]),
                            (i / dims[2]) % dims[1],
                            i % dims[2],
                        ];
                        let on = (p[0] / period + p[1] / period + p[2] / period).is_multiple_of(2);
                        if on && rng.unit() < 0.9 { -0.5 } else { 0.5 }
                    })
                    .collect()
            }
        };
        let voxel = [1.0, 0.25, 0.1][case % 3];
        run_dense(
            &format!("random case {case} kind {kind} dims {dims:?}"),
            dims,
            &vals,
            voxel,
        );
    }
}

#[test]
fn nan_infinities_and_signed_zeros_are_meshed_too() {
    let mut rng = Rng::new(31);
    for case in 0..200 {
        let dims = [8, 9, 7];
        let vals: Vec<f32> = (0..8 * 9 * 7)
            .map(|_| match rng.next_u64() % 20 {
                0 => f32::NAN,
                1 => f32::INFINITY,
                2 => f32::NEG_INFINITY,
                3 => 0.0,
                4 => -0.0,
                5 => f32::MAX,
                6 => -f32::MAX,
                _ => rng.unit() - 0.5,
            })
            .collect();
        run_dense(&format!("special values {case}"), dims, &vals, 0.3);
    }
}

#[test]
fn far_from_the_origin_vertices_stay_distinct_in_f32() {
    use futurist::mesh::field::MAX_COORD;
    let mut rng = Rng::new(99);
    let dims = [12, 12, 12];
    let vals: Vec<f32> = (0..12 * 12 * 12).map(|_| rng.unit() - 0.4).collect();
    for origin in [
        [MAX_COORD - 40, -MAX_COORD + 8, 0],
        [-MAX_COORD, MAX_COORD - 12, MAX_COORD - 100],
    ] {
        for voxel in [1.0, 0.1, 0.37] {
            run_dense_at(
                &format!("noise at {origin:?}, voxel {voxel}"),
                origin,
                dims,
                &vals,
                voxel,
            );
        }
    }
    let far = [MAX_COORD, 0, 0];
    assert!(Field::from_dense(far, dims, &vals, 1.0, 3.0).is_err());
}

#[test]
fn same_field_same_bytes() {
    let mut rng = Rng::new(5);
    let dims = [30, 20, 25];
    let vals: Vec<f32> = (0..dims.iter().product::<usize>())
        .map(|_| rng.unit() - 0.45)
        .collect();
    let (a, ra) = run_dense("noise a", dims, &vals, 0.5);
    let (b, rb) = run_dense("noise b", dims, &vals, 0.5);
    assert_eq!(a, b);
    assert_eq!((ra.flips, ra.bodies), (rb.flips, rb.bodies));
    // And on one thread.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (c, _) = one.install(|| run_dense("noise, one thread", dims, &vals, 0.5));
    assert_eq!(a, c);
}

fn ball(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
}

/// A closed torus about the z axis, centred at `c`, in the plane of axes
/// (`a`, `b`) with the tube along the remaining one.
fn torus(c: [f32; 3], big: f32, small: f32, swap_yz: bool) -> (Vec<f32>, Vec<u32>) {
    let (nu, nv) = (96u32, 48u32);
    let mut pts = Vec::new();
    for i in 0..nu {
        let u = i as f32 / nu as f32 * std::f32::consts::TAU;
        for j in 0..nv {
            let v = j as f32 / nv as f32 * std::f32::consts::TAU;
            let (x, y, z) = (
                (big + small * v.cos()) * u.cos(),
                (big + small * v.cos()) * u.sin(),
                small * v.sin(),
            );
            let (y, z) = if swap_yz { (z, y) } else { (y, z) };
            pts.extend_from_slice(&[c[0] + x, c[1] + y, c[2] + z]);
        }
    }
    let mut tris = Vec::new();
    let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c2, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            tris.extend_from_slice(&[a, b, c2, a, c2, d]);
        }
    }
    (pts, tris)
}

fn mesh_ls(what: &str, ls: &mut LevelSet, s: &CleanSettings) -> (TriMesh, CleanReport) {
    let (mesh, report) = mesh_clean(ls, s).unwrap();
    let field = Field::from_level_set(ls).unwrap();
    assert_guarantees(what, &mesh, &field, &report);
    assert_eq!(
        futurist::mesh::intersect::self_intersections(&mesh, 1000),
        0,
        "{what}: self-intersections"
    );
    // The level set now holds what was meshed: meshing it again changes nothing.
    let mut again = ls.try_clone().unwrap();
    let (mesh2, report2) = mesh_clean(&mut again, s).unwrap();
    assert_eq!(
        (report2.flips, report2.dust_removed, report2.cavities_filled),
        (0, 0, 0),
        "{what}: written back"
    );
    assert_eq!(mesh2, mesh, "{what}: remeshing the written-back level set");
    (mesh, report)
}

#[test]
fn a_sphere_has_its_volume() {
    let r = 20.0f32;
    let mut ls = LevelSet::from_spheres(&[[1.3, -2.1, 0.7]], &[r], 0.5, 3.0).unwrap();
    let vdb = ls.volume().unwrap();
    let (leaves, inside_tiles, _) = Field::from_level_set(&ls).unwrap().block_counts();
    assert!(
        leaves > 0 && inside_tiles > 0,
        "the test should cover inside tiles"
    );
    let (mesh, report) = mesh_ls("sphere", &mut ls, &CleanSettings::default());
    assert_eq!(
        (report.bodies, report.flips, report.dust_removed),
        (1, 0, 0)
    );
    let v = mesh.signed_volume();
    let exact = ball(f64::from(r));
    assert!((v - exact).abs() / exact < 0.01, "{v} vs {exact}");
    assert!((v - vdb).abs() / vdb < 0.01, "{v} vs OpenVDB {vdb}");
}

#[test]
fn two_spheres_touching_at_a_point() {
    let r = 6.0f32;
    // Touching at the origin, which is a voxel centre, an edge and a corner.
    for (d, voxel) in [
        ([1.0f32, 0.0, 0.0], 0.5),
        ([1.0, 1.0, 0.0], 0.5),
        ([1.0, 1.0, 1.0], 0.37),
    ] {
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let c = d.map(|v| v / n * r);
        let mut ls = LevelSet::from_spheres(&[c, c.map(|v| -v)], &[r, r], voxel, 3.0).unwrap();
        let (mesh, report) = mesh_ls(&format!("touching along {d:?}"), &mut ls, &floor0());
        let v = mesh.signed_volume();
        let exact = 2.0 * ball(f64::from(r));
        assert!((v - exact).abs() / exact < 0.03, "{d:?}: {v} vs {exact}");
        assert!(report.bodies <= 2);
    }
    // Two icospheres through LevelSet::from_mesh, one the point reflection of
    // the other through a shared vertex: they touch at that point only.
    let s = futurist::synth::Shape::icosphere(6.0, 4);
    let mut flips = 0;
    for (vi, voxel, off) in [
        (0usize, 0.5f64, [0.0f32; 3]),
        (5, 0.3, [0.0; 3]),
        (17, 0.41, [0.25, 0.25, 0.25]),
    ] {
        let v0 = s.positions[vi];
        let mut pts: Vec<f32> = Vec::new();
        for sign in [1.0f32, -1.0] {
            for p in &s.positions {
                pts.extend((0..3).map(|k| sign * (p[k] - v0[k]) + off[k]));
            }
        }
        let n = s.positions.len() as u32;
        let mut tris = s.indices.clone();
        for t in s.indices.chunks(3) {
            tris.extend_from_slice(&[t[0] + n, t[2] + n, t[1] + n]);
        }
        let mut ls = LevelSet::from_mesh(
            &pts,
            &tris,
            voxel,
            3.0,
            &futurist::progress::Progress::new(),
        )
        .unwrap();
        let (mesh, report) = mesh_ls(&format!("icospheres touching at v{vi}"), &mut ls, &floor0());
        let exact = 2.0 * s.volume();
        assert!((mesh.signed_volume() - exact).abs() / exact < 0.03);
        flips += report.flips;
    }
    assert!(
        flips > 0,
        "touching spheres needed no repair: the test lost its point"
    );
}

#[test]
fn two_overlapping_tori_and_a_csg_difference() {
    let (p1, t1) = torus([0.0, 0.0, 0.0], 10.0, 3.0, false);
    let join = |p2: &[f32], t2: &[u32]| {
        let mut pts = p1.clone();
        let off = (p1.len() / 3) as u32;
        pts.extend_from_slice(p2);
        let mut tris = t1.clone();
        tris.extend(t2.iter().map(|i| i + off));
        (pts, tris)
    };
    // One-pass rasterisations: two coplanar tori crossing twice (one body),
    // and two linked like a chain (two bodies, close but apart).
    for (what, c, swap, bodies) in [
        ("crossing tori", [12.0f32, 0.0, 0.0], false, 1usize),
        ("linked tori", [10.0, 0.0, 0.0], true, 2),
    ] {
        let (p2, t2) = torus(c, 10.0, 3.0, swap);
        let (pts, tris) = join(&p2, &t2);
        let mut ls =
            LevelSet::from_mesh(&pts, &tris, 0.4, 3.0, &futurist::progress::Progress::new())
                .unwrap();
        let (mesh, report) = mesh_ls(what, &mut ls, &floor0());
        assert_eq!(report.bodies, bodies, "{what}");
        assert_eq!(check(&mesh).shells, bodies, "{what}");
    }
    // CSG: a box minus a torus, a sphere minus a smaller offset sphere.
    let (cp, ct) = {
        let s = futurist::synth::Shape::cuboid([14.0, 14.0, 2.0]);
        (
            s.positions.into_iter().flatten().collect::<Vec<f32>>(),
            s.indices,
        )
    };
    let mut a =
        LevelSet::from_mesh(&cp, &ct, 0.4, 3.0, &futurist::progress::Progress::new()).unwrap();
    a.csg_difference(
        LevelSet::from_mesh(&p1, &t1, 0.4, 3.0, &futurist::progress::Progress::new()).unwrap(),
    )
    .unwrap();
    mesh_ls("box minus torus", &mut a, &floor0());
    let mut b = LevelSet::from_spheres(&[[0.0; 3]], &[8.0], 0.4, 3.0).unwrap();
    b.csg_difference(LevelSet::from_spheres(&[[7.9, 0.0, 0.0]], &[4.0], 0.4, 3.0).unwrap())
        .unwrap();
    mesh_ls("sphere minus sphere", &mut b, &floor0());
}

#[test]
fn dust_is_removed_and_reported() {
    let mut ls =
        LevelSet::from_spheres(&[[0.0; 3], [30.0, 0.0, 0.0]], &[10.0, 0.8], 0.25, 3.0).unwrap();
    let s = CleanSettings {
        floor_mm3: 10.0,
        keep_cavities: false,
    };
    let (mesh, report) = mesh_ls("sphere and dust", &mut ls, &s);
    assert_eq!((report.bodies, report.dust_removed), (1, 1));
    let dust = ball(0.8);
    assert!(
        (report.dust_volume - dust).abs() < 0.5 * dust,
        "{}",
        report.dust_volume
    );
    assert!(mesh.bounds().1[0] < 11.0, "the dust is gone from the mesh");
    // With floor 0 it stays.
    let mut ls =
        LevelSet::from_spheres(&[[0.0; 3], [30.0, 0.0, 0.0]], &[10.0, 0.8], 0.25, 3.0).unwrap();
    let (_, report) = mesh_ls("sphere and kept dust", &mut ls, &floor0());
    assert_eq!((report.bodies, report.dust_removed), (2, 0));
}

/// The sphere of radius 12 with a hollow of radius 8 (0.3 mm voxels).
fn hollow_sphere() -> LevelSet {
    let mut ls = LevelSet::from_spheres(&[[0.0; 3]], &[12.0], 0.3, 3.0).unwrap();
    ls.csg_difference(LevelSet::from_spheres(&[[0.0; 3]], &[8.0], 0.3, 3.0).unwrap())
        .unwrap();
    ls
}

#[test]
fn a_filled_cavity_written_back_as_tiles_is_the_same_grid_as_voxel_by_voxel() {
    let mut ls = hollow_sphere();
    let mut field = Field::from_level_set(&ls).unwrap();
    let (_, report) = mesh_field(&mut field, &CleanSettings::default());
    assert_eq!(report.cavities_filled, 1);
    let changes = field.changes().clone();
    assert!(
        changes.tiles.len() > 20,
        "the cavity's middle is whole tiles"
    );
    assert_eq!(report.voxels_written, changes.voxel_count());
    changes.write_into(&mut ls).unwrap();
    // The simple twin: each tile's 512 voxels written one by one, first.
    let voxel = |o: [i32; 3], l: i32| [o[0] + (l >> 6), o[1] + (l >> 3 & 7), o[2] + (l & 7)];
    let tiles = changes.tiles.iter();
    let each: Vec<([i32; 3], f32, bool)> = tiles
        .flat_map(|&(o, v)| (0..512).map(move |l| (voxel(o, l), v, false)))
        .chain(changes.voxels.iter().copied())
        .collect();
    let mut twin = hollow_sphere();
    twin.set_values(&[], &each).unwrap();
    let (a, b) = (ls.leaves().unwrap(), twin.leaves().unwrap());
    assert_eq!(a.origins, b.origins);
    assert_eq!(a.active, b.active);
    assert!(
        a.values
            .iter()
            .zip(&b.values)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    let probes: Vec<[i32; 3]> = (-30..=30).step_by(3).map(|x| [x, x / 2, 0]).collect();
    assert_eq!(
        ls.inside_at(&probes).unwrap(),
        twin.inside_at(&probes).unwrap()
    );
    // 5 mm from the middle (17 voxels), in what was the cavity: inside now.
    let cavity = [[0, 0, 0], [17, 0, 0], [0, -17, 0], [0, 0, 17], [10, 10, 10]];
    assert!(ls.inside_at(&cavity).unwrap().iter().all(|&i| i));
    let bad = [([1, 0, 0], -0.9f32)];
    assert!(ls.set_values(&bad, &[]).is_err(), "a tile off the blocks");
    let nan = [([8, 0, 0], f32::NAN)];
    assert!(ls.set_values(&nan, &[]).is_err(), "a tile of no value");
}

#[test]
fn a_hollow_sphere_is_filled_unless_cavities_are_kept() {
    let hollow = hollow_sphere;
    let (filled, report) = mesh_ls("hollow, filled", &mut hollow(), &CleanSettings::default());
    assert_eq!(
        (report.bodies, report.cavities_filled, report.cavities_kept),
        (1, 1, 0)
    );
    let cavity = ball(8.0);
    assert!((report.cavities_filled_volume - cavity).abs() < 0.05 * cavity);
    assert!((filled.signed_volume() - ball(12.0)).abs() < 0.02 * ball(12.0));
    let keep = CleanSettings {
        keep_cavities: true,
        ..Default::default()
    };
    let (kept, report) = mesh_ls("hollow, kept", &mut hollow(), &keep);
    assert_eq!(
        (report.bodies, report.cavities_filled, report.cavities_kept),
        (1, 0, 1)
    );
    assert_eq!(check(&kept).cavities, 1);
    let shell = ball(12.0) - ball(8.0);
    assert!((kept.signed_volume() - shell).abs() < 0.03 * shell);
    // A cavity under the floor is filled even when cavities are kept.
    let floor = CleanSettings {
        keep_cavities: true,
        floor_mm3: 3000.0, // cavity about 2145, body about 5094
    };
    let (_, report) = mesh_ls("hollow, small cavity", &mut hollow(), &floor);
    assert_eq!(
        (report.bodies, report.cavities_filled, report.cavities_kept),
        (1, 1, 0)
    );
    // A floor above the body's volume removes everything.
    let mut ls = hollow();
    let all = CleanSettings {
        floor_mm3: 1e5,
        ..Default::default()
    };
    let (mesh, report) = mesh_clean(&mut ls, &all).unwrap();
    assert_eq!(
        (report.bodies, report.dust_removed, mesh.triangles.len()),
        (0, 1, 0)
    );
}
