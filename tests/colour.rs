//! Time as colour (`--colour time`) and time bands (`--colour bands N`):
//! the times follow the motion, the bands partition the solid exactly.

mod common;

use common::*;
use futurist::colour::Colouring;
use futurist::mesh::TriMesh;
use futurist::mesh::check::check;
use futurist::progress::Progress;
use futurist::sculpt::{Sculpture, Settings, Technique, sculpt};
use futurist::synth::{Object, glb};
use futurist::technique::{elastic, exploded, spatial, sweep, temporal};
use futurist::vdb::LevelSet;

fn run(objects: &[Object], s: &Settings) -> Sculpture {
    let scene = futurist::scene::load_slice(&glb(objects), None).unwrap();
    sculpt(&scene, s, &Progress::new()).unwrap()
}

/// A ball of radius 0.1 m moving 1 m along +x in a second.
fn rolling() -> Vec<Object> {
    vec![moving_sphere(
        0.1,
        &[(0.0, [0.0; 3]), (1.0, [1.0, 0.0, 0.0])],
    )]
}

fn temporal(n: usize) -> Technique {
    Technique::Temporal(temporal::Settings {
        steps: temporal::Steps::Count(n),
        ..temporal::Settings::default()
    })
}

/// Spearman's rank correlation of two samples.
fn rank_correlation(a: &[f64], b: &[f64]) -> f64 {
    fn ranks(v: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
        let mut r = vec![0.0; v.len()];
        let mut k = 0;
        while k < idx.len() {
            let mut e = k;
            while e + 1 < idx.len() && v[idx[e + 1]] == v[idx[k]] {
                e += 1;
            }
            for &i in &idx[k..=e] {
                r[i] = (k + e) as f64 / 2.0;
            }
            k = e + 1;
        }
        r
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let n = a.len() as f64;
    let mean = (n - 1.0) / 2.0;
    let cov: f64 = ra
        .iter()
        .zip(&rb)
        .map(|(x, y)| (x - mean) * (y - mean))
        .sum();
    let var = |r: &[f64]| r.iter().map(|x| (x - mean).powi(2)).sum::<f64>();
    cov / (var(&ra) * var(&rb)).sqrt()
}

/// Asserts that the times of `s`'s vertices rise with x.
fn assert_times_follow_x(s: &Sculpture, what: &str) {
    let times = s.times.as_ref().expect("times");
    assert_eq!(times.len(), s.mesh.positions.len(), "{what}");
    let x: Vec<f64> = s.mesh.positions.iter().map(|p| f64::from(p[0])).collect();
    let t: Vec<f64> = times.iter().map(|&t| f64::from(t)).collect();
    let rho = rank_correlation(&x, &t);
    assert!(rho > 0.95, "{what}: rank correlation {rho}");
    let (lo, hi) = s.report.colour.as_ref().unwrap().vertex_times_s.unwrap();
    assert!(
        lo >= -1e-4 && hi <= 1.0 + 1e-4 && hi - lo > 0.9,
        "{what}: {lo}..{hi}"
    );
}

#[test]
fn a_ball_moving_along_x_gets_times_rising_with_x() {
    for (what, technique) in [
        ("temporal", temporal(8)),
        ("sweep", Technique::Sweep(sweep::Settings::default())),
        (
            "exploded",
            Technique::Exploded(exploded::Settings {
                copies: 3,
                ..exploded::Settings::default()
            }),
        ),
        (
            "spatial",
            Technique::Spatial(spatial::Settings {
                spacing: spatial::Spacing::Relative(0.5),
                ..spatial::Settings::default()
            }),
        ),
    ] {
        let s = run(
            &rolling(),
            &Settings {
                technique,
                colour: Colouring::Time,
                ..geometry_only()
            },
        );
        assert_sculpture(&s, what);
        assert_times_follow_x(&s, what);
    }
    // The same job twice: the same times.
    let s = |_| {
        run(
            &rolling(),
            &Settings {
                colour: Colouring::Time,
                ..geometry_only()
            },
        )
        .times
    };
    assert_eq!(s(0), s(1));
}

#[test]
fn elasticity_colours_the_lagging_back_with_earlier_times() {
    let s = run(
        &rolling(),
        &Settings {
            technique: Technique::Elastic(elastic::Settings {
                stretch: 0.3,
                ..elastic::Settings::default()
            }),
            colour: Colouring::Time,
            detail: futurist::sculpt::Detail::Resolution(150),
            ..geometry_only()
        },
    );
    assert_sculpture(&s, "elastic");
    let times = s.times.as_ref().unwrap();
    // The front (largest x) is at the sculpture's time, the tail lags.
    let (mut front, mut back) = ((f32::MIN, 0.0), (f32::MAX, 0.0));
    for (p, &t) in s.mesh.positions.iter().zip(times) {
        if p[0] > front.0 {
            front = (p[0], t);
        }
        if p[0] < back.0 {
            back = (p[0], t);
        }
    }
    assert!((front.1 - 1.0).abs() < 0.02, "front at {}", front.1);
    assert!(back.1 < 0.8, "tail at {}", back.1);
    let x: Vec<f64> = s.mesh.positions.iter().map(|p| f64::from(p[0])).collect();
    let t: Vec<f64> = times.iter().map(|&t| f64::from(t)).collect();
    assert!(rank_correlation(&x, &t) > 0.5);
}

/// The level set of a closed mesh, at `voxel`, inside by winding number
/// (a band's cavities, where another band sits, stay outside).
fn level_set(m: &TriMesh, voxel: f64) -> LevelSet {
    let points: Vec<f32> = m.positions.iter().flatten().copied().collect();
    let tris: Vec<u32> = m.triangles.iter().flatten().copied().collect();
    let solid = futurist::compose::Solid {
        points,
        triangles: tris,
        closed: true,
        swept: true,
        ..Default::default()
    };
    let s = futurist::compose::Settings {
        voxel,
        half_width: 3.0,
        shell: 1.0,
        strategy: futurist::compose::Strategy::Winding,
        blend: 0.0,
        differentiate: None,
    };
    futurist::compose::union_all(&[solid], &s, &Progress::new()).unwrap()
}

/// Asserts the bands of `s` partition its solid: each printable, volumes
/// summing to the whole within 0.5 %, no two overlapping by more than a
/// tenth of a voxel over their area; returns the bands' volumes.
fn assert_partition(s: &Sculpture, what: &str) -> Vec<f64> {
    assert!(s.bands.len() >= 2, "{what}: {} bands", s.bands.len());
    let voxel = s.report.voxel_mm;
    let mut volumes = Vec::new();
    for (i, b) in s.bands.iter().enumerate() {
        let c = check(&b.mesh);
        assert!(c.printable(), "{what} band {}: {:?}", i + 1, c.failure());
        assert!(
            b.print.printable(),
            "{what} band {}: {:?}",
            i + 1,
            b.print.problems
        );
        assert!(c.volume > 0.0);
        volumes.push(c.volume);
    }
    let whole = s.report.mesh.volume;
    let sum: f64 = volumes.iter().sum();
    assert!(
        (sum - whole).abs() < 0.005 * whole,
        "{what}: bands {volumes:?} sum to {sum} mm³, the whole is {whole}"
    );
    let sets: Vec<LevelSet> = s.bands.iter().map(|b| level_set(&b.mesh, voxel)).collect();
    for i in 0..sets.len() {
        for j in i + 1..sets.len() {
            let mut both = sets[i].try_clone().unwrap();
            both.csg_intersection(sets[j].try_clone().unwrap()).unwrap();
            // Inside voxels counted (a smoothed volume would count half of
            // every voxel the shared boundary passes through).
            let field = futurist::mesh::field::Field::from_level_set(&both).unwrap();
            let labels = futurist::mesh::components::label(&field);
            let inside: u64 = labels
                .components
                .iter()
                .filter(|c| c.inside)
                .map(|c| c.voxels)
                .sum();
            let overlap = inside as f64 * voxel.powi(3);
            let area = s.bands[i].mesh.area().min(s.bands[j].mesh.area());
            eprintln!(
                "{what}: bands {} and {}: overlap {overlap:.3} mm³ = {:.4} voxel x {area:.0} mm²; repair voxels {} {}",
                i + 1,
                j + 1,
                overlap / (voxel * area),
                s.bands[i].repair_voxels,
                s.bands[j].repair_voxels
            );
            assert!(
                overlap < 0.05 * voxel * area,
                "{what}: bands {} and {} overlap by {overlap} mm³ ({area} mm² of area)",
                i + 1,
                j + 1
            );
        }
    }
    volumes
}

#[test]
fn bands_of_a_moving_ball_partition_it_in_time_order() {
    for (what, technique) in [
        ("temporal", temporal(8)),
        ("sweep", Technique::Sweep(sweep::Settings::default())),
    ] {
        let s = run(
            &rolling(),
            &Settings {
                technique,
                colour: Colouring::Bands(4),
                ..Settings::default()
            },
        );
        assert_sculpture(&s, what);
        assert_eq!(s.bands.len(), 4, "{what}");
        assert_partition(&s, what);
        // In time order along the motion: each band's middle further along x.
        let mid: Vec<f32> = s
            .bands
            .iter()
            .map(|b| {
                let (lo, hi) = b.mesh.bounds();
                0.5 * (lo[0] + hi[0])
            })
            .collect();
        assert!(mid.windows(2).all(|w| w[0] < w[1]), "{what}: {mid:?}");
        let rep = &s.report.colour.as_ref().unwrap().bands;
        assert_eq!(rep.len(), 4);
        assert!((rep[0].from_s, rep[3].to_s) == (0.0, 1.0), "{rep:?}");
    }
}

#[test]
fn bands_of_a_walking_figure_partition_it() {
    let scene = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let s = sculpt(
        &scene,
        &Settings {
            technique: temporal(8),
            detail: futurist::sculpt::Detail::Resolution(200),
            colour: Colouring::Bands(3),
            ..Settings::default()
        },
        &Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "CesiumMan");
    assert_partition(&s, "CesiumMan");
}

#[test]
fn bands_of_elasticity_are_refused() {
    let scene = futurist::scene::load_slice(&glb(&rolling()), None).unwrap();
    let e = sculpt(
        &scene,
        &Settings {
            technique: Technique::Elastic(elastic::Settings::default()),
            colour: Colouring::Bands(3),
            ..geometry_only()
        },
        &Progress::new(),
    );
    let msg = e.err().expect("refused").to_string();
    assert!(
        msg.contains("use colour time") && !msg.contains('\n'),
        "{msg}"
    );
}

/// Asserts that the command succeeded, showing its errors if not.
fn assert_ran(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_command_line_writes_colours_and_bands_and_refuses_colour_in_stl() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("ball.glb");
    std::fs::write(&input, glb(&rolling())).unwrap();
    let at = |f: &str| dir.path().join(f).display().to_string();
    let input = input.display().to_string();
    // Colour into STL: refused before any work, nothing written.
    let out = futurist(&["sculpt", &input, "-o", &at("c.stl"), "--colour", "time"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("STL holds no colour")
            && err.contains("or use --colour bands N")
            && err.lines().count() == 1,
        "{err}"
    );
    assert!(!dir.path().join("c.stl").exists());
    // A palette that does not exist: refused before any work.
    let out = futurist(&[
        "sculpt",
        &input,
        "-o",
        &at("c.ply"),
        "--colour",
        "time",
        "--palette",
        "rainbow",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--palette"));
    // Colour by time into PLY and GLB, with a coloured preview.
    let out = futurist(&[
        "sculpt",
        &input,
        "-o",
        &at("c.ply"),
        "-o",
        &at("c.glb"),
        "--colour",
        "time",
        "--palette",
        "#000000,#ffffff",
        "--preview",
        &at("c.png"),
        "--min-wall",
        "0",
    ]);
    assert_ran(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("coloured by time"), "{text}");
    // The GLB's colours, read by the gltf crate: grey rising with x.
    let g = gltf::Gltf::from_slice(&std::fs::read(at("c.glb")).unwrap()).unwrap();
    let blob = g.blob.clone().unwrap();
    let prim = g
        .document
        .meshes()
        .next()
        .unwrap()
        .primitives()
        .next()
        .unwrap();
    let reader = prim.reader(|_| Some(&blob[..]));
    let pos: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let grey: Vec<f64> = reader
        .read_colors(0)
        .expect("COLOR_0")
        .into_rgb_f32()
        .map(|c| f64::from(c[0]))
        .collect();
    assert_eq!(pos.len(), grey.len());
    // glTF's +Y up, metres: the motion's x is still x.
    let x: Vec<f64> = pos.iter().map(|p| f64::from(p[0])).collect();
    assert!(rank_correlation(&x, &grey) > 0.95);
    // Bands: a 3MF of parts and one STL per band beside the whole.
    let out = futurist(&[
        "sculpt",
        &input,
        "-o",
        &at("b.3mf"),
        "-o",
        &at("b.stl"),
        "--colour",
        "bands",
        "3",
        "--min-wall",
        "0",
    ]);
    assert_ran(&out);
    let parts =
        futurist::mesh::formats::read_mesh_parts(std::path::Path::new(&at("b.3mf"))).unwrap();
    assert_eq!(parts.len(), 3);
    let whole = futurist::mesh::formats::read_mesh(std::path::Path::new(&at("b.stl"))).unwrap();
    let sum: f64 = parts.iter().map(|p| check(&p.1).volume).sum();
    let v = check(&whole).volume;
    assert!((sum - v).abs() < 0.005 * v, "{sum} against {v}");
    for k in 1..=3 {
        let band = futurist::mesh::formats::read_mesh(std::path::Path::new(&at(&format!(
            "b_band{k}.stl"
        ))))
        .unwrap();
        let (c, p) = (check(&band), check(&parts[k - 1].1));
        assert!(c.printable() && p.printable(), "band {k}");
        assert_eq!(
            c.triangles, p.triangles,
            "band {k}: the STL and the 3MF part differ"
        );
        assert!((c.volume - p.volume).abs() < 1e-3 * c.volume, "band {k}");
    }
    let out = futurist(&["check", &at("b.3mf"), "--min-wall", "0"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}
