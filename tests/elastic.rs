//! Motion elasticity: analytic checks on a translating sphere, rest, reversals,
//! sequences, and real walks.

mod common;

use common::*;
use futurist::sculpt::{Detail, Settings, Technique, sculpt};
use futurist::synth::{Object, Shape, Track, glb};
use futurist::technique::elastic;

fn elastic_at(at: f32, stretch: f32) -> Technique {
    Technique::Elastic(elastic::Settings {
        at: Some(at),
        stretch,
        ..Default::default()
    })
}

#[test]
fn a_translating_sphere_stretches_back_by_k_times_v() {
    // r = 0.1 m, v = 0.5 m/s along +x.
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            0.1,
            &[(0.0, [0.0; 3]), (2.0, [1.0, 0.0, 0.0])],
        )]),
        None,
    )
    .unwrap();
    let mut volumes = Vec::new();
    let sphere = Shape::icosphere(0.1, 4).volume();
    for k in [0.0f32, 0.1, 0.2] {
        let s = sculpt(
            &scene,
            &Settings {
                technique: elastic_at(1.5, k),
                detail: Detail::Resolution(100),
                ..geometry_only()
            },
            &futurist::progress::Progress::new(),
        )
        .unwrap();
        let m = &s.report.mesh;
        assert!(m.printable(), "K={k}: {:?}", m.failure());
        let scale = f64::from(s.report.frame.scale); // mm per m
        let voxel = s.report.voxel_mm;
        let (r, lag) = (0.1 * scale, f64::from(k) * 0.5 * scale);
        let centre = s.report.stamps[0].centre_mm;
        // Length along x: 2r + K v, within 10% of K v (and a voxel).
        let length = f64::from(m.bbox_max[0] - m.bbox_min[0]);
        assert!(
            (length - (2.0 * r + lag)).abs() <= 0.1 * lag + voxel,
            "K={k}: length {length} vs {}",
            2.0 * r + lag
        );
        // Back pole displaced by K v within 0.15 voxel.
        let back = f64::from(centre[0] - m.bbox_min[0]) - r;
        assert!(
            (back - lag).abs() <= 0.15 * voxel,
            "K={k}: back pole lag {back} vs {lag}"
        );
        // Each back point n r moves by K v (-n_x) along -x: the back half
        // becomes a half-ellipsoid of semi-axis r + K v, so the volume is
        // the sphere's times 1 + K v / 2 r, within 1%.
        let (grown, exact) = (m.volume / (sphere * scale.powi(3)), 1.0 + lag / (2.0 * r));
        eprintln!(
            "K={k}: volume {:.4} of exact, back pole {:.3} voxel from the lag, length {:.3} voxel",
            grown / exact,
            (back - lag) / voxel,
            (length - (2.0 * r + lag)) / voxel
        );
        assert!(
            (grown / exact - 1.0).abs() < 0.01,
            "K={k}: volume {grown} x the sphere's, exactly {exact}"
        );
        // Front half unchanged within a voxel: every point ahead of the centre is on the sphere.
        for p in s
            .mesh
            .positions
            .iter()
            .filter(|p| p[0] > centre[0] + voxel as f32)
        {
            let d = ((f64::from(p[0] - centre[0])).powi(2)
                + f64::from(p[1] - centre[1]).powi(2)
                + f64::from(p[2] - centre[2]).powi(2))
            .sqrt();
            assert!(
                (d - r).abs() <= voxel,
                "K={k}: front point {p:?} at {d} from the centre, r = {r}"
            );
        }
        volumes.push(m.volume / scale.powi(3)); // in m³, comparable across frames
    }
    assert!(
        (volumes[0] - sphere).abs() / sphere < 0.03,
        "K=0 gives the sphere back: {} vs {sphere}",
        volumes[0]
    );
    assert!(
        volumes[0] < volumes[1] && volumes[1] < volumes[2],
        "volume grows with K: {volumes:?}"
    );
}

#[test]
fn a_part_at_rest_is_unchanged() {
    // Still for the first second, then moving.
    let scene = futurist::scene::load_slice(
        &glb(&[moving_sphere(
            0.1,
            &[(0.0, [0.0; 3]), (1.0, [0.0; 3]), (2.0, [1.0, 0.0, 0.0])],
        )]),
        None,
    )
    .unwrap();
    let s = sculpt(
        &scene,
        &Settings {
            technique: elastic_at(0.8, 0.5),
            detail: Detail::Resolution(100),
            ..geometry_only()
        },
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    let e = s.report.elastic.as_ref().unwrap();
    assert_eq!(e.max_lag_mm, 0.0);
    assert_eq!(e.advection_steps, 0);
    let m = &s.report.mesh;
    let scale = f64::from(s.report.frame.scale);
    let sphere = Shape::icosphere(0.1, 4).volume() * scale.powi(3);
    assert!((m.volume - sphere).abs() / sphere < 0.03);
}

fn figure_eight() -> Vec<u8> {
    let times: Vec<f32> = (0..=60).map(|k| k as f32 / 30.0).collect();
    let tr = times
        .iter()
        .map(|&t| {
            let a = std::f32::consts::PI * t;
            [0.5 * a.sin(), 0.25 * (2.0 * a).sin(), 0.0]
        })
        .collect();
    glb(&[Object {
        name: "ball".into(),
        shape: Shape::icosphere(0.1, 3),
        translation: [0.0; 3],
        track: Some(Track {
            times,
            translations: Some(tr),
            rotations: None,
            interpolation: "LINEAR",
        }),
    }])
}

#[test]
fn every_frame_of_a_figure_eight_and_a_sudden_reversal_is_printable() {
    let dir = tempfile::tempdir().unwrap();
    let eight = dir.path().join("eight.glb");
    std::fs::write(&eight, figure_eight()).unwrap();
    let reversal = dir.path().join("reversal.glb");
    std::fs::write(
        &reversal,
        glb(&[moving_sphere(
            0.1,
            &[
                (0.0, [0.0; 3]),
                (0.5, [0.6, 0.0, 0.0]),
                (0.55, [0.55, 0.0, 0.0]),
                (1.0, [0.0; 3]),
            ],
        )]),
    )
    .unwrap();
    for (input, fps) in [(&eight, "3"), (&reversal, "8")] {
        let out = dir.path().join("frame.stl");
        let o = futurist(&[
            "sculpt",
            input.to_str().unwrap(),
            "--technique",
            "elastic",
            "--sequence",
            "--fps",
            fps,
            "--stretch",
            "0.3",
            "--resolution",
            "80",
            "-o",
            out.to_str().unwrap(),
            "-q",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mut frames: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| {
                p.file_name()
                    .unwrap()
                    .to_str()
                    .unwrap()
                    .starts_with("frame_")
            })
            .collect();
        frames.sort();
        assert!(frames.len() >= 7, "{frames:?}");
        assert!(frames[0].ends_with("frame_0001.stl"));
        for f in &frames {
            let c = futurist(&["check", f.to_str().unwrap()]);
            assert_eq!(
                c.status.code(),
                Some(0),
                "{f:?}: {}",
                String::from_utf8_lossy(&c.stdout)
            );
            std::fs::remove_file(f).unwrap();
        }
    }
}

#[test]
fn cesium_man_and_the_fox_stretch_into_printable_solids() {
    for (file, clip, times) in [
        ("CesiumMan/CesiumMan.glb", None, [0.5f32, 1.3]),
        ("Fox/Fox.glb", Some("Run"), [0.3, 0.9]),
    ] {
        let scene = futurist::scene::load_path(&data(file)).unwrap();
        for at in times {
            let s = sculpt(
                &scene,
                &Settings {
                    clip: clip.map(str::to_string),
                    technique: elastic_at(at, 0.1),
                    detail: Detail::Resolution(150),
                    ..geometry_only()
                },
                &futurist::progress::Progress::new(),
            )
            .unwrap();
            assert!(
                s.report.mesh.printable(),
                "{file} at {at}: {:?}",
                s.report.mesh.failure()
            );
            let e = s.report.elastic.as_ref().unwrap();
            assert!(
                e.max_lag_mm > 1.0,
                "{file} at {at}: max lag {} mm",
                e.max_lag_mm
            );
        }
    }
}
