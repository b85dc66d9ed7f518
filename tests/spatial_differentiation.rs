//! Spatial snapshots, joint segmentation and surface differentiation.

mod common;

use common::*;
use futurist::compose::{Differentiate, KeepWhole};
use futurist::mesh::check::shells;
use futurist::sculpt::{Detail, PartsMode, Settings, Technique, sculpt};
use futurist::synth::{Object, Shape, Track, glb};
use futurist::technique::spatial::{self, Spacing};
use futurist::technique::temporal::{self, Steps};

/// A ball of radius `r` easing in and out from x = 0 to x = `dist` over 2 s.
fn eased_ball(name: &str, r: f32, dist: f32, y: f32) -> Object {
    let times: Vec<f32> = (0..=60).map(|k| k as f32 / 30.0).collect();
    let tr = times
        .iter()
        .map(|&t| {
            let u = t / 2.0;
            [dist * (3.0 * u * u - 2.0 * u * u * u), y, 0.0]
        })
        .collect();
    Object {
        name: name.into(),
        shape: Shape::icosphere(r, 3),
        translation: [0.0; 3],
        track: Some(Track {
            times,
            translations: Some(tr),
            rotations: None,
            interpolation: "LINEAR",
        }),
    }
}

fn spatial(spacing: Spacing) -> Technique {
    Technique::Spatial(spatial::Settings {
        spacing,
        ..Default::default()
    })
}

#[test]
fn eased_motion_bunches_temporal_copies_but_not_spatial_ones() {
    let scene =
        futurist::scene::load_slice(&glb(&[eased_ball("ball", 0.05, 1.0, 0.0)]), None).unwrap();
    // Temporal: equal times, so the copies crowd where the ball is slow.
    let t = sculpt(
        &scene,
        &Settings {
            technique: Technique::Temporal(temporal::Settings {
                steps: Steps::Count(9),
                ..Default::default()
            }),
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let xs: Vec<f32> = t.report.stamps.iter().map(|s| s.centre_mm[0]).collect();
    let (first, middle, last) = (xs[1] - xs[0], xs[5] - xs[4], xs[8] - xs[7]);
    assert!(first < 0.5 * middle && last < 0.5 * middle, "{xs:?}");

    // Spatial: equal distances, 12 mm apart, from the report...
    let s = sculpt(
        &scene,
        &Settings {
            technique: spatial(Spacing::Mm(12.0)),
            bridge: None,
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "spatial_differentiation #1");
    let xs: Vec<f32> = s.report.stamps.iter().map(|s| s.centre_mm[0]).collect();
    let path = s.report.paths[0].length_mm;
    assert_eq!(
        xs.len(),
        1 + (path / 12.0).floor() as usize + 1,
        "{xs:?}, path {path}"
    );
    for w in xs.windows(2).take(xs.len() - 2) {
        assert!(
            ((w[1] - w[0]) - 12.0).abs() < 0.12,
            "spacing {} in {xs:?}",
            w[1] - w[0]
        );
    }
    assert!(
        xs[xs.len() - 1] - xs[xs.len() - 2] <= 12.0 + 0.12,
        "last copy at most one spacing on"
    );
    // ...and from the bodies of the mesh.
    let mut bodies: Vec<f64> = shells(&s.mesh)
        .iter()
        .filter(|b| b.volume > 0.0)
        .map(|b| b.centroid[0])
        .collect();
    bodies.sort_by(f64::total_cmp);
    // The end copy may be closer than a diameter and merge with the one before it.
    assert!(
        bodies.len() == xs.len() || bodies.len() == xs.len() - 1,
        "{} bodies, {} copies",
        bodies.len(),
        xs.len()
    );
    for w in bodies.windows(2).take(xs.len() - 3) {
        assert!(
            ((w[1] - w[0]) - 12.0).abs() < 0.24,
            "body spacing {} in {bodies:?}",
            w[1] - w[0]
        );
    }
}

#[test]
fn relative_spacing_gives_small_parts_more_copies() {
    let scene = futurist::scene::load_slice(
        &glb(&[
            eased_ball("big", 0.2, 2.0, 0.0),
            eased_ball("small", 0.05, 2.0, 0.6),
        ]),
        None,
    )
    .unwrap();
    let s = sculpt(
        &scene,
        &Settings {
            technique: spatial(Spacing::Relative(0.5)),
            detail: Detail::Resolution(200),
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "spatial_differentiation #2");
    let (big, small) = (
        s.report.copies_per_part[0] as f64,
        s.report.copies_per_part[1] as f64,
    );
    // Same path, diagonals 4:1, so about 4x the copies (give or take the ends).
    let ratio = (small - 1.0) / (big - 1.0);
    assert!((3.0..5.0).contains(&ratio), "big {big} small {small}");
    let p = &s.report.paths;
    assert!((p[0].length_mm - p[1].length_mm).abs() < 0.01 * p[0].length_mm);
    assert!((p[0].spacing_mm / p[1].spacing_mm - 4.0).abs() < 0.1);
}

/// Volume of the intersection of balls of radii `big` and `r` with centres `d` apart.
fn lens(big: f64, r: f64, d: f64) -> f64 {
    if d >= big + r {
        return 0.0;
    }
    if d <= big - r {
        return ball(r);
    }
    std::f64::consts::PI
        * (big + r - d).powi(2)
        * (d * d + 2.0 * d * r - 3.0 * r * r + 2.0 * d * big + 6.0 * r * big - 3.0 * big * big)
        / (12.0 * d)
}

#[test]
fn differencing_two_balls_matches_the_analytic_volume() {
    let (r, d) = (0.1f64, 0.12f64);
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            r as f32,
            &[(0.0, [0.0; 3]), (1.0, [d as f32, 0.0, 0.0])],
        )]),
        None,
    )
    .unwrap();
    let k = 100.0 / (d + 2.0 * r); // mm per m
    let (rm, dm) = (r * k, d * k);
    let two = Technique::Temporal(temporal::Settings {
        steps: Steps::Count(2),
        ..Default::default()
    });
    for (gap, keep) in [
        (0.0f32, KeepWhole::First),
        (1.0, KeepWhole::First),
        (1.0, KeepWhole::Last),
        (2.5, KeepWhole::First),
    ] {
        let s = sculpt(
            &scene,
            &Settings {
                technique: two,
                detail: Detail::Resolution(250),
                differentiate: Some(Differentiate {
                    keep_whole: keep,
                    gap,
                }),
                bridge: None,
                ..geometry_only()
            },
            &futurist::progress::Progress::new(),
        )
        .unwrap();
        let m = &s.report.mesh;
        assert!(m.printable(), "gap {gap}: {:?}", m.failure());
        // A whole, plus B minus A grown by the gap.
        let want = ball(rm) + ball(rm) - lens(rm + f64::from(gap), rm, dm);
        let rel = (m.volume - want).abs() / want;
        assert!(
            rel < 0.02,
            "gap {gap} {keep:?}: volume {} vs {want} ({rel})",
            m.volume
        );
        assert_eq!(m.bodies, if gap > 0.0 { 2 } else { 1 }, "gap {gap}");
    }
    // B - (A ∩ B) is what the second copy keeps: V(result) - V(A) = V(B) - V(A∩B).
    let s = sculpt(
        &scene,
        &Settings {
            technique: two,
            detail: Detail::Resolution(250),
            differentiate: Some(Differentiate::default()),
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let crescent = s.report.mesh.volume - ball(rm);
    let want = ball(rm) - lens(rm, rm, dm);
    assert!(
        (crescent - want).abs() / want < 0.04,
        "{crescent} vs {want}"
    );
}

#[test]
fn sliver_differences_stay_manifold() {
    // Copies a fraction of a voxel apart leave sub-voxel crescents.
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            0.1,
            &[(0.0, [0.0; 3]), (1.0, [0.002, 0.0, 0.0])],
        )]),
        None,
    )
    .unwrap();
    for gap in [0.0f32, 0.3] {
        let s = sculpt(
            &scene,
            &Settings {
                technique: Technique::Temporal(temporal::Settings {
                    steps: Steps::Count(5),
                    ..Default::default()
                }),
                detail: Detail::Resolution(150),
                differentiate: Some(Differentiate {
                    keep_whole: KeepWhole::First,
                    gap,
                }),
                ..geometry_only()
            },
            &futurist::progress::Progress::new(),
        )
        .unwrap();
        assert!(
            s.report.mesh.printable(),
            "gap {gap}: {:?}",
            s.report.mesh.failure()
        );
    }
}

#[test]
fn real_models_spatial_per_part_and_by_joints() {
    let robot = futurist::scene::load_path(&data("RobotExpressive/RobotExpressive.glb")).unwrap();
    let s = sculpt(
        &robot,
        &Settings {
            clip: Some("Walking".into()),
            technique: spatial(Spacing::Relative(0.8)),
            detail: Detail::Resolution(200),
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "spatial_differentiation #3");
    assert_eq!(s.report.copies_per_part.len(), robot.parts.len());
    assert!(s.report.copies_per_part.iter().all(|&c| c >= 1));
    // Feet travel further than the head: more copies.
    let count = |name: &str| {
        s.report.copies_per_part[robot.parts.iter().position(|p| p.name == name).unwrap()]
    };
    assert!(
        count("FootL_1") > count("Head_4"),
        "{:?}",
        s.report.copies_per_part
    );

    let man = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let s = sculpt(
        &man,
        &Settings {
            parts: PartsMode::Joints,
            technique: spatial(Spacing::Relative(0.6)),
            detail: Detail::Resolution(250),
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "spatial_differentiation #4");
    assert!(
        s.report.parts.len() > 10,
        "CesiumMan has 19 joints: {} segments",
        s.report.parts.len()
    );
    assert!(
        s.report.parts.iter().all(|p| p.solid != "shell"),
        "every segment closes by filling its cut rims"
    );
    let total: usize = s.report.copies_per_part.iter().sum();
    assert_eq!(total, s.report.stamps.len());
    // Differentiated spatial snapshot of the segmented man is printable too.
    let s = sculpt(
        &man,
        &Settings {
            parts: PartsMode::Joints,
            technique: spatial(Spacing::Relative(0.8)),
            detail: Detail::Resolution(200),
            differentiate: Some(Differentiate {
                keep_whole: KeepWhole::First,
                gap: 0.5,
            }),
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    assert_sculpture(&s, "spatial_differentiation #5");
}

#[test]
fn joint_segments_partition_the_triangles() {
    let man = futurist::scene::load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let split = man.split_by_joints();
    let total: usize = split
        .parts
        .iter()
        .map(|p| split.meshes[p.mesh].triangles.len())
        .sum();
    assert_eq!(total, man.meshes[0].triangles.len());
    // Posed together, the segments reproduce the whole mesh's points.
    let pose = man.pose(Some(0), 0.7);
    let whole = man.posed_points(0, &pose);
    let mut seg_pts: Vec<[u32; 3]> = Vec::new();
    for p in 0..split.parts.len() {
        let n = split.meshes[split.parts[p].mesh].positions.len();
        seg_pts.extend(
            split.posed_points(p, &pose)[..n]
                .iter()
                .map(|v| v.to_array().map(f32::to_bits)),
        );
    }
    let n = man.meshes[0].positions.len();
    let whole_set: std::collections::HashSet<[u32; 3]> = whole[..n]
        .iter()
        .map(|v| v.to_array().map(f32::to_bits))
        .collect();
    assert!(seg_pts.iter().all(|p| whole_set.contains(p)));
}

/// With a gap, the crescents keep it and the bridging tube crosses it: one
/// body (two kept apart), the middle of the gap empty but where a tube
/// crosses, and the volume grown by no more than a tube across the gap.
#[test]
fn bridging_crosses_a_differentiation_gap_and_keeps_it() {
    let (r, d, gap) = (0.1f32, 0.12f32, 1.0f32);
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(r, &[(0.0, [0.0; 3]), (1.0, [d, 0.0, 0.0])])]),
        None,
    )
    .unwrap();
    let s = Settings {
        technique: Technique::Temporal(temporal::Settings {
            steps: Steps::Count(2),
            ..Default::default()
        }),
        detail: Detail::Resolution(250),
        differentiate: Some(Differentiate {
            keep_whole: KeepWhole::First,
            gap,
        }),
        ..geometry_only()
    };
    let progress = futurist::progress::Progress::new();
    let joined = sculpt(&scene, &s, &progress).unwrap();
    let apart = sculpt(&scene, &Settings { bridge: None, ..s }, &progress).unwrap();
    assert_eq!(apart.report.mesh.bodies, 2);
    assert_eq!(joined.report.mesh.bodies, 1, "{:?}", joined.report.bridge);
    assert_sculpture(&joined, "gap bridged");
    // The sphere halfway across the gap about the whole copy A, where it
    // lies well inside B's ball: the gap's middle surface.
    let k = 100.0 / (d + 2.0 * r);
    let (rm, voxel) = (r * k, joined.report.voxel_mm as f32);
    let centre = |i: usize| glam::Vec3::from(joined.report.stamps[i].centre_mm);
    let (a, b) = (centre(0), centre(1));
    let u = (b - a).normalize();
    let (v, w) = u.any_orthonormal_pair();
    let mut middle = Vec::new();
    for i in 1..=12 {
        let theta = (5.0 * i as f32).to_radians();
        for j in 0..24 {
            let phi = (15.0 * j as f32).to_radians();
            let dir = u * theta.cos() + (v * phi.cos() + w * phi.sin()) * theta.sin();
            let p = a + dir * (rm + 0.5 * gap);
            if p.distance(b) < rm - 2.0 * voxel {
                middle.push(p.to_array());
            }
        }
    }
    assert!(middle.len() > 100, "{}", middle.len());
    let open = |sc: &futurist::sculpt::Sculpture| {
        let values = sc.level_set.sample(&middle).unwrap();
        values.iter().filter(|&&x| x > 0.0).count()
    };
    assert_eq!(open(&apart), middle.len());
    assert!(
        open(&joined) * 10 >= middle.len() * 9,
        "{} of {} open",
        open(&joined),
        middle.len()
    );
    let tube = joined.report.bridge.as_ref().unwrap().radius_mm;
    let grown = joined.report.mesh.volume - apart.report.mesh.volume;
    let across = std::f64::consts::PI * f64::from(tube).powi(2) * f64::from(gap + 2.0 * tube);
    assert!(
        grown > 0.0 && grown < across,
        "grew {grown} mm³, a tube across {across}"
    );
}
