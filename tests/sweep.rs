//! The continuous sweep (`--technique sweep`) against analytic answers, and
//! on real models at default settings.

mod common;

use std::f64::consts::PI;

use common::*;
use futurist::progress::Progress;
use futurist::sculpt::{Sculpture, Settings, Technique, sculpt};
use futurist::synth::{Object, Shape, Track, glb};
use futurist::technique::{sweep, temporal};

fn sweep() -> Technique {
    Technique::Sweep(sweep::Settings::default())
}

fn run(objects: &[Object], s: &Settings) -> Sculpture {
    let scene = futurist::scene::load_slice(&glb(objects), None).unwrap();
    sculpt(&scene, s, &Progress::new()).unwrap()
}

/// The geometry-only sweep of `objects`.
fn swept(objects: &[Object]) -> Sculpture {
    run(
        objects,
        &Settings {
            technique: sweep(),
            ..geometry_only()
        },
    )
}

/// mm³ per m³ in the report's print frame.
fn cubic_scale(s: &Sculpture) -> f64 {
    f64::from(s.report.frame.scale).powi(3)
}

fn capsule(r: f64, l: f64) -> f64 {
    PI * r * r * l + 4.0 / 3.0 * PI * r.powi(3)
}

#[test]
fn a_translating_sphere_sweeps_a_capsule() {
    let (r, l) = (0.1f32, 1.0f32);
    let s = swept(&[moving_sphere(r, &[(0.0, [0.0; 3]), (1.0, [l, 0.0, 0.0])])]);
    let sh = assert_sculpture(&s, "capsule");
    assert_no_dust(&sh, "capsule");
    assert_eq!(sh.bodies.len(), 1, "{sh:?}");
    let expected = capsule(r.into(), l.into()) * cubic_scale(&s);
    let v = s.report.mesh.volume;
    assert!(
        (v - expected).abs() < 0.02 * expected,
        "{v} mm³ for the capsule's {expected}"
    );
    // Linear keys: the two ends are all the samples there need be.
    let rep = s.report.sweep.as_ref().unwrap();
    assert_eq!((rep.samples, rep.intervals, rep.jumps), (2, 1, 0));
    // The ball moves 1 m in 1 s: the fastest point, in print mm per second.
    let speed = f64::from(s.report.frame.scale);
    assert!((f64::from(rep.fastest_mm_per_s) - speed).abs() < 1e-3 * speed);
}

/// Ease in and out: slow at the ends, nine tenths of the path in the middle
/// fifth of the time. Snapshots at equal times leave gaps; the sweep is the
/// same capsule as at constant speed.
#[test]
fn an_eased_motion_sweeps_the_same_capsule_without_gaps() {
    let (r, l) = (0.1f32, 1.0f32);
    let keys: Vec<(f32, [f32; 3])> = [(0.0, 0.0), (0.4, 0.05), (0.5, 0.5), (0.6, 0.95), (1.0, 1.0)]
        .iter()
        .map(|&(t, x)| (t, [x * l, 0.0, 0.0]))
        .collect();
    let ball = moving_sphere(r, &keys);
    let traced = swept(std::slice::from_ref(&ball));
    let sh = assert_sculpture(&traced, "eased capsule");
    assert_no_dust(&sh, "eased capsule");
    assert_eq!(sh.bodies.len(), 1, "{sh:?}");
    let expected = capsule(r.into(), l.into()) * cubic_scale(&traced);
    let v = traced.report.mesh.volume;
    assert!((v - expected).abs() < 0.02 * expected, "{v} vs {expected}");
    let constant = swept(&[moving_sphere(r, &[(0.0, [0.0; 3]), (1.0, [l, 0.0, 0.0])])]);
    let c = constant.report.mesh.volume;
    assert!((v - c).abs() < 0.005 * c, "eased {v} vs constant speed {c}");
    // As many snapshots at equal times as the sweep took samples: apart.
    let samples = traced.report.sweep.as_ref().unwrap().samples;
    let snaps = run(
        &[ball],
        &Settings {
            technique: Technique::Temporal(temporal::Settings {
                steps: temporal::Steps::Count(samples),
                ..Default::default()
            }),
            bridge: None,
            ..geometry_only()
        },
    );
    assert!(
        snaps.report.mesh.bodies > 1,
        "{samples} snapshots should leave gaps"
    );
}

/// A bar turning a quarter turn about a vertical axis through the middle
/// of one end: a quarter of a disc, with the bar's halves standing out
/// beyond it at both ends, exactly the union of the bar's positions.
#[test]
fn a_bar_turning_a_quarter_turn_sweeps_a_quarter_disc_with_its_ends() {
    let (len, w, h) = (1.0f64, 0.2f64, 0.2f64);
    let mut bar = Shape::cuboid([len as f32 / 2.0, h as f32 / 2.0, w as f32 / 2.0]);
    for p in &mut bar.positions {
        p[0] += len as f32 / 2.0;
    }
    let turn = |deg: f32| {
        let half = deg.to_radians() / 2.0;
        [0.0, half.sin(), 0.0, half.cos()]
    };
    let object = Object {
        name: "bar".into(),
        shape: bar,
        translation: [0.0; 3],
        track: Some(Track {
            times: vec![0.0, 1.0],
            translations: None,
            rotations: Some(vec![turn(0.0), turn(90.0)]),
            interpolation: "LINEAR",
        }),
    };
    let s = swept(&[object]);
    let sh = assert_sculpture(&s, "quarter turn");
    assert_no_dust(&sh, "quarter turn");
    assert_eq!(sh.bodies.len(), 1, "{sh:?}");
    let expected = turned_rectangle_area(len, w / 2.0, PI / 2.0) * h * cubic_scale(&s);
    let v = s.report.mesh.volume;
    assert!((v - expected).abs() < 0.02 * expected, "{v} vs {expected}");
    // A turn is not linear: the sweep sampled it.
    let rep = s.report.sweep.as_ref().unwrap();
    assert!(rep.samples > 2, "{rep:?}");
}

/// Area swept by the rectangle `[0, len] x [-half, half]` turning by
/// `angle` about the origin (the middle of its short side), in polar terms:
/// `1/2 ∫ max over the turn of ρ(φ - θ)² dφ`, where ρ is the rectangle's
/// reach from the origin in direction φ.
fn turned_rectangle_area(len: f64, half: f64, angle: f64) -> f64 {
    let reach = |phi: f64| {
        if phi.abs() >= PI / 2.0 {
            0.0
        } else {
            (len / phi.cos()).min(half / phi.sin().abs().max(1e-300))
        }
    };
    let corner = (half / len).atan();
    let n = 200_000;
    let (lo, hi) = (-PI / 2.0, PI / 2.0 + angle);
    let dphi = (hi - lo) / f64::from(n);
    let mut area = 0.0;
    for k in 0..n {
        let phi = lo + (f64::from(k) + 0.5) * dphi;
        // ρ rises from ℓ at 0 to the corner and falls after it: its largest
        // value over [φ - angle, φ] is at an end or at a corner inside.
        let (a, b) = (phi - angle, phi);
        let mut m = reach(a).max(reach(b));
        if (a..=b).contains(&corner) || (a..=b).contains(&-corner) {
            m = m.max(reach(corner));
        }
        area += 0.5 * m * m * dphi;
    }
    area
}

#[test]
fn the_quarter_turn_formula_has_the_known_limits() {
    // No turn: the rectangle itself.
    let a = turned_rectangle_area(1.0, 0.1, 0.0);
    assert!((a - 0.2).abs() < 1e-4, "{a}");
    // A thin bar: a quarter disc.
    let a = turned_rectangle_area(1.0, 1e-4, PI / 2.0);
    assert!((a - PI / 4.0).abs() < 1e-3, "{a}");
}

/// A STEP key is a jump: the ball is at both places, never between.
#[test]
fn a_step_key_is_not_swept_across() {
    let mut ball = moving_sphere(0.1, &[(0.0, [0.0; 3]), (1.0, [1.0, 0.0, 0.0])]);
    if let Some(t) = ball.track.as_mut() {
        t.interpolation = "STEP";
    }
    let s = run(
        &[ball],
        &Settings {
            technique: sweep(),
            bridge: None,
            ..geometry_only()
        },
    );
    let sh = assert_sculpture(&s, "step");
    assert_eq!(sh.bodies.len(), 2, "{sh:?}");
    let rep = s.report.sweep.as_ref().unwrap();
    assert_eq!(rep.jumps, 1, "{rep:?}");
    let one = Shape::icosphere(0.1, 4).volume() * cubic_scale(&s);
    let v = s.report.mesh.volume;
    assert!(
        (v - 2.0 * one).abs() < 0.02 * 2.0 * one,
        "{v} vs {}",
        2.0 * one
    );
}

#[test]
fn the_same_sweep_twice_is_the_same_mesh() {
    let keys = [
        (0.0, [0.0; 3]),
        (0.5, [0.3, 0.2, 0.0]),
        (1.0, [1.0, 0.0, 0.1]),
    ];
    let s = Settings {
        technique: sweep(),
        detail: futurist::sculpt::Detail::Resolution(120),
        ..Settings::default()
    };
    let a = run(&[moving_sphere(0.1, &keys)], &s);
    let b = run(&[moving_sphere(0.1, &keys)], &s);
    assert_eq!(a.mesh.positions, b.mesh.positions);
    assert_eq!(a.mesh.triangles, b.mesh.triangles);
}

/// Real models at default settings: written, printable, one body, no dust.
fn real(file: &str) -> Sculpture {
    let scene = futurist::scene::load_path(&data(file)).unwrap();
    let s = sculpt(
        &scene,
        &Settings {
            technique: sweep(),
            ..Settings::default()
        },
        &Progress::new(),
    )
    .unwrap_or_else(|e| panic!("{file}: {e}"));
    let sh = assert_sculpture(&s, file);
    assert_no_dust(&sh, file);
    assert_eq!(sh.bodies.len(), 1, "{file}: {sh:?}");
    assert!(sh.cavities.is_empty(), "{file}: {sh:?}");
    let dir = tempfile::tempdir().unwrap();
    s.write(&dir.path().join("sweep.stl"))
        .unwrap_or_else(|e| panic!("{file}: {e}"));
    s
}

#[test]
fn cesium_man_walk_swept() {
    let s = real("CesiumMan/CesiumMan.glb");
    let rep = s.report.sweep.as_ref().unwrap();
    assert!(rep.samples > 10 && rep.jumps == 0, "{rep:?}");
    // The whole walk holds every pose of it: more than any one copy.
    assert!(s.report.mesh.volume > 20_000.0, "{}", s.report.mesh.volume);
}

#[test]
fn fox_run_swept() {
    real("Fox/Fox.glb");
}

#[test]
fn morph_targets_swept() {
    real("MorphStressTest/MorphStressTest.gltf");
}

/// Volume of the convex hull of balls of radii `r0` and `r1` with centres
/// `l` apart (`|r1 - r0| < l`): the tangent cone's frustum and the two caps.
fn hull_of_two_balls(r0: f64, r1: f64, l: f64) -> f64 {
    let s = (r1 - r0) / l;
    let c = (1.0 - s * s).sqrt();
    let (x0, x1) = (-r0 * s, l - r1 * s);
    let (y0, y1) = (r0 * c, r1 * c);
    let frustum = PI / 3.0 * (x1 - x0) * (y0 * y0 + y0 * y1 + y1 * y1);
    let cap = |r: f64, h: f64| PI * h * h * (3.0 * r - h) / 3.0;
    frustum + cap(r1, r1 * (1.0 + s)) + cap(r0, r0 * (1.0 - s))
}

#[test]
fn a_tapered_sweep_of_a_ball_is_the_hull_of_its_end_balls() {
    assert!((hull_of_two_balls(0.1, 0.1, 1.0) - capsule(0.1, 1.0)).abs() < 1e-12);
    let (r, l) = (0.1f32, 1.0f32);
    let ball = moving_sphere(r, &[(0.0, [0.0; 3]), (1.0, [l, 0.0, 0.0])]);
    let plain = swept(std::slice::from_ref(&ball));
    let k = f64::from(plain.report.frame.scale); // mm per m
    let taper_mm = 0.5 * f64::from(r) * k; // half the radius at the start
    for (to, r0, r1) in [
        (sweep::TaperTo::Start, 0.5 * f64::from(r), f64::from(r)),
        (sweep::TaperTo::End, f64::from(r), 0.5 * f64::from(r)),
    ] {
        let s = run(
            std::slice::from_ref(&ball),
            &Settings {
                technique: Technique::Sweep(sweep::Settings {
                    taper: taper_mm as f32,
                    taper_to: to,
                    ..Default::default()
                }),
                ..geometry_only()
            },
        );
        let sh = assert_sculpture(&s, "tapered");
        assert_eq!(sh.bodies.len(), 1);
        let expected = hull_of_two_balls(r0, r1, l.into()) * k.powi(3);
        let v = s.report.mesh.volume;
        assert!(
            (v - expected).abs() < 0.02 * expected,
            "{to:?}: {v} vs {expected}"
        );
        // Thin at the end asked for: the bounding box's thin side there.
        let m = &s.report.mesh;
        assert!((f64::from(m.bbox_max[2] - m.bbox_min[2]) - 2.0 * f64::from(r) * k).abs() < 0.5);
        assert!(s.report.warnings.iter().all(|w| !w.contains("clamped")));
    }
}

#[test]
fn a_taper_deeper_than_the_solid_keeps_a_printable_core_and_says_so() {
    let (r, l) = (0.1f32, 1.0f32);
    let ball = moving_sphere(r, &[(0.0, [0.0; 3]), (1.0, [l, 0.0, 0.0])]);
    let min_wall = 2.0f32;
    let s = run(
        &[ball],
        &Settings {
            technique: Technique::Sweep(sweep::Settings {
                taper: 100.0, // more than the ball's radius (about 8 mm)
                ..Default::default()
            }),
            print: futurist::print::PrintSettings {
                min_wall,
                bed: None,
                probe_voxel: None,
            },
            ..Settings::default()
        },
    );
    let sh = assert_sculpture(&s, "over-tapered");
    assert_no_dust(&sh, "over-tapered");
    assert_eq!(sh.bodies.len(), 1, "{sh:?}");
    let k = f64::from(s.report.frame.scale);
    // The start keeps a core of half the wall: a cone from it to the ball.
    let expected = hull_of_two_balls(0.5 * f64::from(min_wall) / k, r.into(), l.into()) * k.powi(3);
    let v = s.report.mesh.volume;
    assert!((v - expected).abs() < 0.03 * expected, "{v} vs {expected}");
    assert!(
        s.report
            .warnings
            .iter()
            .any(|w| w.contains("`taper` 100 mm clamped to keep walls of `min_wall`")),
        "{:?}",
        s.report.warnings
    );
    assert!(s.report.sweep.as_ref().unwrap().taper_clamped > 0);
}

/// The sweep composes with the rest of the pipeline: parts by joint, a
/// blend, bridging, a base, every output format, a preview, a report and a
/// recipe that reproduces it.
#[test]
fn the_sweep_composes_with_parts_blend_bridge_base_and_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let d = |f: &str| dir.path().join(f).display().to_string();
    let input = data("RiggedSimple/RiggedSimple.glb").display().to_string();
    let mut args = vec![
        "sculpt",
        &input,
        "--technique",
        "sweep",
        "--parts",
        "joints",
        "--blend",
        "0.8",
        "--bridge",
        "--base",
        "--taper",
        "1",
        "--resolution",
        "100",
    ];
    let outs: Vec<String> = ["stl", "3mf", "glb", "ply", "obj"]
        .iter()
        .map(|e| d(&format!("swept.{e}")))
        .collect();
    for o in &outs {
        args.extend(["-o", o]);
    }
    let (preview, report, recipe) = (d("swept.png"), d("swept.json"), d("swept.toml"));
    args.extend([
        "--preview",
        &preview,
        "--report",
        &report,
        "--save-recipe",
        &recipe,
    ]);
    let out = futurist(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("swept ") && stdout.contains("fastest point"),
        "{stdout}"
    );
    for o in &outs {
        if o.ends_with(".glb") {
            // Read back as a scene: one closed part.
            let scene = futurist::scene::load_path(o.as_ref()).unwrap();
            assert_eq!(scene.parts.len(), 1, "{o}");
            assert!(scene.meshes[0].repair.was_closed(), "{o}");
            continue;
        }
        let m =
            futurist::mesh::check::check(&futurist::mesh::formats::read_mesh(o.as_ref()).unwrap());
        assert!(m.printable(), "{o}: {:?}", m.failure());
        assert_eq!(m.bodies, 1, "{o}");
    }
    assert!(std::fs::metadata(&preview).unwrap().len() > 1000);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let r = &r["report"];
    assert!(
        r["sweep"]["samples"].as_u64().unwrap() > 2,
        "{}",
        r["sweep"]
    );
    assert!(r["parts"].as_array().unwrap().len() > 1, "a sweep per part");
    assert!(r["base"].is_object() && r["bridge"].is_object());
    // The saved recipe makes the same sculpture.
    let again = d("again.stl");
    let out = futurist(&["sculpt", "--recipe", &recipe, "-o", &again, "-q"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::read(&again).unwrap(),
        std::fs::read(&outs[0]).unwrap()
    );
}

#[test]
fn bad_sweep_settings_are_refused_in_one_line() {
    let input = data("Fox/Fox.glb").display().to_string();
    for (flags, says) in [
        (
            vec!["--sweep-tolerance", "0"],
            "--sweep-tolerance must be positive",
        ),
        (vec!["--taper=-1"], "--taper"),
        (vec!["--differentiate"], "not sweep"),
        (vec!["--max-copies", "3"], "--max-copies"),
    ] {
        let mut args = vec![
            "sculpt",
            &input,
            "--technique",
            "sweep",
            "-o",
            "/tmp/never.stl",
        ];
        args.extend(flags.iter().copied());
        let out = futurist(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{flags:?}: {err}");
        assert!(
            err.contains(says) && err.trim().lines().count() == 1,
            "{flags:?}: {err}"
        );
        assert!(!std::path::Path::new("/tmp/never.stl").exists());
    }
}
