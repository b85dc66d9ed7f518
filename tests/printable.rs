//! One printable piece: bridging, base, smooth union, print checks, formats.

mod common;

use common::*;
use futurist::mesh::TriMesh;
use futurist::mesh::check::check;
use futurist::mesh::formats::{MeshFormat, read_mesh};
use futurist::print::{PrintSettings, print_check};
use futurist::sculpt::{Detail, Settings, Technique, sculpt};
use futurist::synth::{Shape, glb};
use futurist::technique::spatial::{self, Spacing};
use futurist::technique::temporal::{self, Steps};

fn temporal(n: usize) -> Technique {
    Technique::Temporal(temporal::Settings {
        steps: Steps::Count(n),
        ..Default::default()
    })
}

#[test]
fn bridging_joins_separate_copies_into_one_body() {
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            0.05,
            &[(0.0, [0.0; 3]), (1.0, [1.0, 0.3, 0.0])],
        )]),
        None,
    )
    .unwrap();
    let spatial = Technique::Spatial(spatial::Settings {
        spacing: Spacing::Mm(20.0),
        ..Default::default()
    });
    let base = Settings {
        technique: spatial,
        detail: Detail::Resolution(250),
        ..Settings::default()
    };
    let apart = sculpt(
        &scene,
        &Settings {
            bridge: None,
            ..base.clone()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert!(apart.report.mesh.bodies > 1);
    // Joined by default, with tubes of the default radius.
    let radius = 1.5f32;
    let joined = sculpt(&scene, &base, &futurist::progress::Progress::new()).unwrap();
    assert_eq!(joined.report.bridge.as_ref().unwrap().radius_mm, radius);
    let m = &joined.report.mesh;
    assert_eq!(m.bodies, 1, "{:?}", joined.report.bridge);
    assert!(
        joined.report.print.printable(),
        "{:?}",
        joined.report.print.problems
    );
    // The volume grows by about the tubes: at most pi r^2 times the path between copies.
    let path = joined.report.paths[0].length_mm as f64;
    let tube = std::f64::consts::PI * f64::from(radius).powi(2) * path;
    let grown = m.volume - apart.report.mesh.volume;
    assert!(
        grown > 0.0 && grown < 1.2 * tube,
        "grew {grown} mm³, tubes at most {tube}"
    );
    // Tubes along surface points' paths join them too.
    let surface = sculpt(
        &scene,
        &Settings {
            bridge: Some(radius),
            bridge_from: futurist::sculpt::BridgeFrom::Surface,
            ..base.clone()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_eq!(surface.report.mesh.bodies, 1, "{:?}", surface.report.bridge);
    for b in [&surface, &joined].map(|s| s.report.bridge.as_ref().unwrap()) {
        assert!(b.path_tubes >= 1, "{b:?}");
    }
    // A base: still one body, standing on a plinth of the given thickness.
    let based = sculpt(
        &scene,
        &Settings {
            bridge: Some(radius),
            base: Some(3.0),
            ..base
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let b = &based.report.mesh;
    assert_eq!(b.bodies, 1);
    assert!(
        ((b.bbox_max[2] - b.bbox_min[2]) - (m.bbox_max[2] - m.bbox_min[2]) - 3.0).abs() < 0.6,
        "{b:?}"
    );
}

#[test]
fn bridging_joins_exploded_pieces() {
    let scene = futurist::scene::load_path(&data("RiggedFigure/RiggedFigure.glb")).unwrap();
    let e = futurist::technique::exploded::Settings {
        copies: 2,
        ..Default::default()
    };
    let s = sculpt(
        &scene,
        &Settings {
            technique: Technique::Exploded(e),
            bridge: Some(1.0),
            detail: Detail::Resolution(200),
            ..Settings::default()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let r = s.report.bridge.as_ref().unwrap();
    assert!(r.bodies_before > 1);
    assert_eq!(s.report.mesh.bodies, 1, "{r:?}");
    assert_sculpture(&s, "printable #1");
}

/// A ball of radius `r` standing at `at`.
fn still(name: &str, r: f32, at: [f32; 3]) -> futurist::synth::Object {
    futurist::synth::Object {
        name: name.into(),
        shape: Shape::icosphere(r, 3),
        translation: at,
        track: None,
    }
}

/// A ball moving 1 m in 1 s, its copies apart.
fn moving_ball(r: f32) -> futurist::scene::Scene {
    futurist::scene::load_slice(
        &glb(&[moving_sphere(r, &[(0.0, [0.0; 3]), (1.0, [1.0, 0.0, 0.0])])]),
        None,
    )
    .unwrap()
}

/// InterpolationTest's ten cubes never touch: joined by default into one
/// piece with nine straight tubes, ten bodies with `bridge: None`, and the
/// summary line says which.
#[test]
fn a_scene_of_objects_that_never_touch_is_joined_into_one_piece() {
    let scene =
        futurist::scene::load_path(&data("InterpolationTest/InterpolationTest.glb")).unwrap();
    let s = Settings {
        detail: Detail::Resolution(80),
        ..Settings::default()
    };
    let progress = futurist::progress::Progress::new();
    let joined = sculpt(&scene, &s, &progress).unwrap();
    let sh = assert_sculpture(&joined, "ten cubes joined");
    assert_eq!(sh.bodies.len(), 1, "{:?}", joined.report.bridge);
    let b = joined.report.bridge.as_ref().unwrap();
    assert_eq!((b.bodies_before, b.bodies_after, b.gap_tubes), (10, 1, 9));
    assert!(!b.on_base && joined.report.base.is_none());
    assert_eq!(
        joined.report.joining().as_deref(),
        Some("joined 10 bodies into one with 9 straight tubes")
    );
    let apart = sculpt(&scene, &Settings { bridge: None, ..s }, &progress).unwrap();
    assert_eq!(assert_sculpture(&apart, "ten cubes apart").bodies.len(), 10);
    assert_eq!(
        apart.report.joining().as_deref(),
        Some("10 separate bodies kept apart (`pieces`): not one piece")
    );
    // Nine tubes of 1.5 mm between the cubes add volume, and no more than
    // nine tubes as long as the sculpture could.
    let grown = joined.report.mesh.volume - apart.report.mesh.volume;
    let most = 9.0 * std::f64::consts::PI * 1.5f64.powi(2) * 100.0;
    assert!(grown > 0.0 && grown < most, "grew {grown} mm³");
}

/// Tubes too thin for the voxel cannot join the copies: the sculpture is
/// stood on a base, a strut from every copy above it, one piece.
#[test]
fn bodies_tubes_cannot_join_stand_on_a_base() {
    let s = Settings {
        technique: temporal(3),
        detail: Detail::Resolution(60),
        bridge: Some(0.05),
        ..Settings::default()
    };
    let based = sculpt(&moving_ball(0.1), &s, &futurist::progress::Progress::new()).unwrap();
    assert_sculpture(&based, "on a base");
    let b = based.report.bridge.as_ref().unwrap();
    assert!(b.on_base && b.bodies_before == 3, "{b:?}");
    assert_eq!((b.bodies_after, based.report.mesh.bodies), (1, 1), "{b:?}");
    let base = based.report.base.as_ref().unwrap();
    assert_eq!(base.thickness_mm, futurist::finish::base::DEFAULT_THICKNESS);
    let line = based.report.joining().unwrap();
    assert!(
        line.starts_with("joined 3 bodies into one with ")
            && line.ends_with("where tubes could not reach"),
        "{line}"
    );
}

/// A speck under the dust floor far from the ball is removed, not bridged:
/// one body before bridging, no tubes, and the bounding box the ball's.
#[test]
fn a_speck_of_dust_is_removed_not_bridged() {
    let scene = futurist::scene::load_slice(
        &glb(&[
            still("ball", 0.1, [0.0; 3]),
            still("speck", 0.006, [1.0, 0.0, 0.0]),
        ]),
        None,
    )
    .unwrap();
    let s = sculpt(
        &scene,
        &Settings {
            technique: temporal(1),
            ..Settings::default()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "speck");
    assert!(
        s.report.cleaning.dust_removed >= 1,
        "{:?}",
        s.report.cleaning
    );
    let b = s.report.bridge.as_ref().unwrap();
    assert_eq!(
        (b.bodies_before, b.path_tubes, b.gap_tubes),
        (1, 0, 0),
        "{b:?}"
    );
    assert_eq!(s.report.joining(), None);
    let m = &s.report.mesh;
    // The frame fits the ball and the speck: 1.106 m to 100 mm.
    let ball = 2.0 * 0.1 * 100.0 / 1.106;
    assert!((m.bbox_max[0] - m.bbox_min[0]) < ball + 1.0, "{m:?}");
}

/// The command line joins by default and says so; `--pieces` and a
/// recipe's `bridge = false` keep the copies apart and say how many;
/// `--bridge` with `--pieces` is refused.
#[test]
fn the_command_line_joins_by_default_and_pieces_keeps_apart() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("ball.glb");
    std::fs::write(
        &input,
        glb(&[moving_sphere(
            0.1,
            &[(0.0, [0.0; 3]), (1.0, [1.0, 0.0, 0.0])],
        )]),
    )
    .unwrap();
    let stl = dir.path().join("out.stl");
    let (i, o) = (input.to_str().unwrap(), stl.to_str().unwrap());
    let run = |extra: &[&str]| {
        let mut args = vec!["sculpt", i, "-o", o, "--count", "3", "--resolution", "60"];
        args.extend(extra);
        let out = futurist(&args);
        assert!(out.status.success(), "{extra:?}: {out:?}");
        String::from_utf8(out.stdout).unwrap()
    };
    let joined = run(&[]);
    assert!(
        joined.contains("joined 3 bodies into one with 2 motion tubes\n"),
        "{joined}"
    );
    assert!(joined.contains(", 1 body, "), "{joined}");
    let apart = run(&["--pieces"]);
    assert!(
        apart.contains("3 separate bodies kept apart (--pieces): not one piece"),
        "{apart}"
    );
    assert!(apart.contains(", 3 bodies, "), "{apart}");
    let recipe = dir.path().join("r.toml");
    std::fs::write(&recipe, "bridge = false\n").unwrap();
    assert!(run(&["--recipe", recipe.to_str().unwrap()]).contains(", 3 bodies, "));
    assert!(run(&["--recipe", recipe.to_str().unwrap(), "--bridge"]).contains(", 1 body, "));
    let both = futurist(&["sculpt", i, "-o", o, "--bridge", "--pieces"]);
    assert_eq!(both.status.code(), Some(2), "{both:?}");
    let schema = futurist(&["settings", "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&schema.stdout).unwrap();
    let bridge = json["settings"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["key"] == "bridge")
        .unwrap();
    assert_eq!(bridge["defaults"]["temporal"], true);
    assert_eq!(bridge["negation"], "pieces");
}

/// Radius of the mesh's cross-section at x = `x`: the farthest vertex from the x axis near that plane.
fn neck(mesh: &TriMesh, x: f32, centre: [f32; 3], voxel: f32) -> f32 {
    mesh.positions
        .iter()
        .filter(|p| (p[0] - x).abs() < voxel)
        .map(|p| ((p[1] - centre[1]).powi(2) + (p[2] - centre[2]).powi(2)).sqrt())
        .fold(0.0, f32::max)
}

#[test]
fn smooth_union_neck_grows_with_the_blend_radius() {
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            0.1,
            &[(0.0, [0.0; 3]), (1.0, [0.17, 0.0, 0.0])],
        )]),
        None,
    )
    .unwrap();
    let run = |blend: f32| {
        sculpt(
            &scene,
            &Settings {
                technique: temporal(2),
                blend,
                detail: Detail::Resolution(250),
                ..Settings::default()
            },
            &futurist::progress::Progress::new(),
        )
        .unwrap()
    };
    let sharp = run(0.0);
    let zero = sculpt(
        &scene,
        &Settings {
            technique: temporal(2),
            detail: Detail::Resolution(250),
            ..Settings::default()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert!(
        (sharp.report.mesh.volume - zero.report.mesh.volume).abs() / zero.report.mesh.volume
            < 0.005
    );
    let (lo, hi) = (sharp.report.mesh.bbox_min, sharp.report.mesh.bbox_max);
    let mid = 0.5 * (lo[0] + hi[0]);
    let centre = [mid, 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
    let v = sharp.report.voxel_mm as f32;
    let mut necks = vec![neck(&sharp.mesh, mid, centre, v)];
    // Sharp neck: sqrt(r^2 - (d/2)^2), r and d in mm.
    let k = 100.0 / 0.37;
    let want = ((0.1f32 * k).powi(2) - (0.085f32 * k).powi(2)).sqrt();
    assert!(
        (necks[0] - want).abs() < 2.0 * v,
        "sharp neck {} vs {want}",
        necks[0]
    );
    for blend in [3.0f32, 6.0] {
        let s = run(blend);
        assert_sculpture(&s, "printable #2");
        necks.push(neck(&s.mesh, mid, centre, v));
    }
    assert!(
        necks[0] < necks[1] && necks[1] < necks[2],
        "necks {necks:?}"
    );
}

fn cube(lo: [f32; 3], hi: [f32; 3]) -> TriMesh {
    let shape = Shape::cuboid([
        0.5 * (hi[0] - lo[0]),
        0.5 * (hi[1] - lo[1]),
        0.5 * (hi[2] - lo[2]),
    ]);
    let c = [
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        0.5 * (lo[2] + hi[2]),
    ];
    TriMesh {
        positions: shape
            .positions
            .iter()
            .map(|p| [p[0] + c[0], p[1] + c[1], p[2] + c[2]])
            .collect(),
        triangles: shape
            .indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
    }
}

fn run_check(
    dir: &std::path::Path,
    name: &str,
    mesh: &TriMesh,
) -> (Option<i32>, serde_json::Value) {
    let p = dir.join(name);
    std::fs::write(&p, MeshFormat::Stl.bytes(mesh)).unwrap();
    let o = futurist(&["check", p.to_str().unwrap(), "--json"]);
    (o.status.code(), serde_json::from_slice(&o.stdout).unwrap())
}

#[test]
fn check_reports_each_known_fault() {
    let dir = tempfile::tempdir().unwrap();
    let good = cube([0.0; 3], [20.0; 3]);
    let (code, r) = run_check(dir.path(), "good.stl", &good);
    assert_eq!(code, Some(0), "{r}");
    let mut open = good.clone();
    open.triangles.truncate(10);
    let (code, r) = run_check(dir.path(), "open.stl", &open);
    assert_eq!(code, Some(1));
    assert!(r["mesh"]["boundary_edges"].as_u64().unwrap() > 0);
    let mut flipped = good.clone();
    flipped.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    let (code, r) = run_check(dir.path(), "flipped.stl", &flipped);
    assert_eq!(code, Some(1));
    assert!(
        r["problems"][0].as_str().unwrap().contains("outward"),
        "{r}"
    );
    let mut two = good.clone();
    let other = cube([10.0; 3], [30.0; 3]);
    let n = two.positions.len() as u32;
    two.positions.extend(other.positions);
    two.triangles
        .extend(other.triangles.iter().map(|t| t.map(|v| v + n)));
    let (code, r) = run_check(dir.path(), "overlap.stl", &two);
    assert_eq!(code, Some(1));
    assert!(r["self_intersections"].as_u64().unwrap() > 0, "{r}");
    // A sheet thinner than the voxel probe's grid (min_wall / 3): the rays see it.
    let plate = cube([0.0; 3], [20.0, 20.0, 0.2]);
    let (code, r) = run_check(dir.path(), "plate.stl", &plate);
    assert_eq!(code, Some(1));
    let t = r["thinnest_wall"].as_f64().unwrap();
    assert!((t - 0.2).abs() < 1e-3, "plate reported {t} mm");
    assert!(
        r["problems"][0]
            .as_str()
            .unwrap()
            .contains("walls down to 0.20 mm, thinner than `min_wall` 0.8 mm"),
        "{r}"
    );
    let o = futurist(&["check", dir.path().join("plate.stl").to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("problem: walls down to 0.20 mm, thinner than --min-wall 0.8 mm"),
        "{out}"
    );
    // The bed.
    let o = futurist(&[
        "check",
        dir.path().join("good.stl").to_str().unwrap(),
        "--bed",
        "10x10x10",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("does not fit"));
}

#[test]
fn futurist_outputs_pass_check() {
    let man = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let fox = futurist::scene::load_path(&data("Fox/Fox.glb")).unwrap();
    let cases = [
        (
            &man,
            Settings {
                technique: temporal(8),
                ..Settings::default()
            },
        ),
        (
            &man,
            Settings {
                technique: temporal(6),
                differentiate: Some(futurist::compose::Differentiate {
                    gap: 0.5,
                    ..Default::default()
                }),
                ..Settings::default()
            },
        ),
        (
            &fox,
            Settings {
                clip: Some("Walk".into()),
                technique: Technique::Exploded(futurist::technique::exploded::Settings {
                    copies: 3,
                    ..Default::default()
                }),
                ..Settings::default()
            },
        ),
    ];
    for (i, (scene, settings)) in cases.into_iter().enumerate() {
        let s = sculpt(scene, &settings, &futurist::progress::Progress::new()).unwrap();
        assert_sculpture(&s, "printable #3");
        // What sculpt reports is what `check` finds on the written mesh.
        let again = print_check(
            &s.mesh,
            &PrintSettings::default(),
            &futurist::progress::Progress::new(),
        )
        .unwrap();
        assert_eq!(again.problems, s.report.print.problems);
        for p in &again.problems {
            assert!(
                s.report.warnings.contains(p),
                "problem {p:?} was not warned about"
            );
        }
        if i == 0 {
            // Whole overlapping copies: walls thickened where needed, nothing left thin.
            assert!(again.printable(), "{:?}", again.problems);
        }
    }
}

/// A plate 1 m x 0.4 m x 1 cm sliding 0.1 m along x: at 40 mm its walls are
/// 0.36 mm, under the default --min-wall of 0.8 mm.
fn sliding_plate() -> futurist::scene::Scene {
    let plate = futurist::synth::Object {
        name: "plate".into(),
        shape: Shape::cuboid([0.5, 0.2, 0.005]),
        translation: [0.0; 3],
        track: Some(futurist::synth::Track {
            times: vec![0.0, 1.0],
            translations: Some(vec![[0.0; 3], [0.1, 0.0, 0.0]]),
            rotations: None,
            interpolation: "LINEAR",
        }),
    };
    futurist::scene::load_slice(&glb(&[plate]), None).unwrap()
}

#[test]
fn a_thin_plate_is_found_and_thickened_until_it_prints() {
    let scene = sliding_plate();
    let base = Settings {
        technique: temporal(2),
        size: 40.0,
        detail: Detail::Resolution(160),
        ..Settings::default()
    };
    let thin = 40.0 / 1.1 * 0.01;
    let kept = sculpt(
        &scene,
        &Settings {
            thicken: false,
            ..base.clone()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let t = kept.report.print.thinnest_wall.expect("the plate is thin");
    assert!((t - thin).abs() < 0.1, "thinnest {t} mm, plate {thin} mm");
    assert!(!kept.report.print.printable());
    assert!(
        kept.report
            .warnings
            .iter()
            .any(|w| w.contains("thinner than `min_wall` 0.8 mm"))
    );
    let again = print_check(
        &kept.mesh,
        &PrintSettings::default(),
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert!(!again.printable(), "check must see the plate too");

    let progress = futurist::progress::Progress::new();
    let fixed = futurist::sculpt::sculpt(&scene, &base, &progress).unwrap();
    let th = fixed.report.thickening.expect("thickened");
    assert!(th.rounds >= 1 && th.voxels > 0);
    // The stages a progress bar shows: each round re-meshes and re-checks.
    let stages = progress.stages();
    assert_eq!(
        stages[..7],
        [
            "pose",
            "rasterise",
            "mesh",
            "check",
            "thicken",
            "mesh",
            "check"
        ]
    );
    assert_eq!(
        stages.iter().filter(|s| **s == "thicken").count(),
        th.rounds
    );
    assert_eq!(progress.snapshot().fraction, Some(1.0));
    assert!((th.thinnest_before.unwrap() - thin).abs() < 0.1, "{th:?}");
    assert!(
        fixed.report.print.printable(),
        "{:?}",
        fixed.report.print.problems
    );
    let again = print_check(
        &fixed.mesh,
        &PrintSettings::default(),
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert!(again.printable(), "{:?}", again.problems);
    assert_eq!(again.mesh.bodies, 1);
    // The plate became at least min_wall thick over its footprint (40 x 14.5
    // mm), and the beads did not balloon it.
    let footprint = 40.0 * (0.4 / 1.1 * 40.0);
    let v = fixed.report.mesh.volume;
    assert!(
        v > 0.8 * footprint && v < 2.0 * footprint,
        "volume {v} mm³ {th:?} {:?}",
        fixed.report.mesh
    );
    assert!(v > 2.0 * kept.report.mesh.volume);
}

#[test]
fn every_format_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            0.1,
            &[(0.0, [0.0; 3]), (1.0, [0.5, 0.0, 0.0])],
        )]),
        None,
    )
    .unwrap();
    let s = sculpt(
        &scene,
        &Settings {
            technique: temporal(3),
            detail: Detail::Resolution(120),
            ..Settings::default()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let m = &s.report.mesh;
    for ext in ["stl", "3mf", "obj", "ply"] {
        let p = dir.path().join(format!("x.{ext}"));
        s.write(&p).unwrap();
        let back = check(&read_mesh(&p).unwrap());
        assert!(back.printable(), "{ext}");
        assert_eq!(back.triangles, m.triangles, "{ext}");
        assert!(
            (back.volume - m.volume).abs() < 1e-4 * m.volume,
            "{ext}: {} vs {}",
            back.volume,
            m.volume
        );
    }
    // 3MF declares millimetres.
    let bytes = std::fs::read(dir.path().join("x.3mf")).unwrap();
    let mut found = false;
    let z = bytes.windows(4).position(|w| w == b"3D/3").is_some();
    assert!(z);
    for (name, data) in unzip_entries(&bytes) {
        if name.ends_with(".model") {
            found = String::from_utf8(data)
                .unwrap()
                .contains("unit=\"millimeter\"");
        }
    }
    assert!(found, "3MF model does not declare millimetres");
    // GLB validates: it loads through futurist's strict glTF loader, in metres, +Y up.
    let glb_path = dir.path().join("x.glb");
    s.write(&glb_path).unwrap();
    let back = futurist::scene::load_path(&glb_path).unwrap();
    assert_eq!(back.meshes[0].triangles.len(), m.triangles);
    let height_m = back.meshes[0]
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f32::MIN, f32::max)
        - back.meshes[0]
            .positions
            .iter()
            .map(|p| p.y)
            .fold(f32::MAX, f32::min);
    assert!((height_m * 1000.0 - (m.bbox_max[2] - m.bbox_min[2])).abs() < 0.01);
    assert!(gltf::Gltf::from_slice(&std::fs::read(&glb_path).unwrap()).is_ok());
}

/// Entries of a ZIP (via the 3MF reader's own path would be circular: use a tiny independent parse).
fn unzip_entries(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut at = 0;
    while at + 30 <= bytes.len() && bytes[at..at + 4] == [0x50, 0x4b, 0x03, 0x04] {
        let u16_at = |a: usize| u16::from_le_bytes([bytes[a], bytes[a + 1]]) as usize;
        let u32_at = |a: usize| {
            u32::from_le_bytes([bytes[a], bytes[a + 1], bytes[a + 2], bytes[a + 3]]) as usize
        };
        let (method, csize, nlen, xlen) = (
            u16_at(at + 8),
            u32_at(at + 18),
            u16_at(at + 26),
            u16_at(at + 28),
        );
        let name = String::from_utf8_lossy(&bytes[at + 30..at + 30 + nlen]).into_owned();
        let data_at = at + 30 + nlen + xlen;
        let raw = &bytes[data_at..data_at + csize];
        let data = if method == 8 {
            miniz_oxide::inflate::decompress_to_vec(raw).unwrap()
        } else {
            raw.to_vec()
        };
        out.push((name, data));
        at = data_at + csize;
    }
    out
}

#[test]
fn max_triangles_reduces_and_rechecks() {
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            0.1,
            &[(0.0, [0.0; 3]), (1.0, [0.3, 0.0, 0.0])],
        )]),
        None,
    )
    .unwrap();
    let base = Settings {
        technique: temporal(3),
        detail: Detail::Resolution(200),
        ..Settings::default()
    };
    let full = sculpt(&scene, &base, &futurist::progress::Progress::new())
        .unwrap()
        .report
        .mesh
        .triangles;
    let s = sculpt(
        &scene,
        &Settings {
            max_triangles: Some(full / 3),
            ..base.clone()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert!(
        s.report.mesh.triangles <= full / 3,
        "{} > {}",
        s.report.mesh.triangles,
        full / 3
    );
    assert!(s.report.mesh.printable() && s.report.reduction.is_some());
    let err = sculpt(
        &scene,
        &Settings {
            max_triangles: Some(10),
            ..base
        },
        &futurist::progress::Progress::new(),
    )
    .err()
    .unwrap();
    assert!(
        matches!(err, futurist::Error::Reduce { limit: 10, .. })
            && err.to_string().contains("raise max_triangles"),
        "{err}"
    );
}
