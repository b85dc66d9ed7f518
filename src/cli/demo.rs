//! `futurist demo`: sculptures from built-in material, no input needed.
//!
//! Two procedural animations (made by `futurist::synth` and loaded through the
//! same glTF path as any file) and the bundled CesiumMan walk, as temporal,
//! bridged-on-a-base and spatial-by-joint sculptures (CC-BY 4.0,
//! © 2017 Cesium, see tests/data/CesiumMan/LICENSE.md).

use std::path::Path;

use anyhow::{Context, Result};
use futurist::render::{View, render_coloured};
use futurist::sculpt::{Detail, Settings, Technique, sculpt};
use futurist::synth::{Object, Shape, Track, glb};
use futurist::technique::temporal::{self, Steps};

const CESIUM_MAN: &[u8] = include_bytes!("../../tests/data/CesiumMan/CesiumMan.glb");

/// A bar swinging through 150° about one end, like a pendulum arm, with a
/// ball at its tip that also slides outward.
pub fn swinging_arm() -> Vec<u8> {
    let n = 31;
    let times: Vec<f32> = (0..n).map(|k| k as f32 / (n - 1) as f32 * 1.5).collect();
    let rot: Vec<[f32; 4]> = times
        .iter()
        .map(|&t| {
            let s = (t / 1.5 * std::f32::consts::PI).cos() * -0.5 + 0.5; // ease in-out
            glam::Quat::from_rotation_z((-75.0 + 150.0 * s).to_radians()).to_array()
        })
        .collect();
    let mut bar = Shape::cuboid([0.06, 0.5, 0.06]);
    bar.positions.iter_mut().for_each(|p| p[1] -= 0.5);
    glb(&[Object {
        name: "arm".into(),
        shape: bar,
        translation: [0.0, 1.1, 0.0],
        track: Some(Track {
            times,
            translations: None,
            rotations: Some(rot),
            interpolation: "LINEAR",
        }),
    }])
}

pub fn run(out: &Path, quiet: bool) -> Result<i32> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let jobs = demo_jobs();
    let count = jobs.len();
    for (k, (name, bytes, settings)) in jobs.into_iter().enumerate() {
        let label = format!("demo {}/{count} {name}", k + 1);
        make(out, &label, name, &bytes, &settings, quiet)?;
    }
    Ok(0)
}

/// The demo's sculptures, in the order they are made: (name, glTF, settings).
fn demo_jobs() -> Vec<(&'static str, Vec<u8>, Settings)> {
    let temporal = |n| {
        Technique::Temporal(temporal::Settings {
            steps: Steps::Count(n),
            ..Default::default()
        })
    };
    let spatial = Technique::Spatial(futurist::technique::spatial::Settings {
        spacing: futurist::technique::spatial::Spacing::Relative(0.6),
        ..Default::default()
    });
    vec![
        (
            "bouncing-ball-bridged",
            futurist::synth::bouncing_ball(),
            Settings {
                technique: temporal(9),
                size: 120.0,
                detail: Detail::Resolution(300),
                bridge: Some(2.0),
                base: Some(3.0),
                ..Settings::default()
            },
        ),
        (
            "cesium-spatial-joints",
            CESIUM_MAN.to_vec(),
            Settings {
                technique: spatial,
                parts: futurist::sculpt::PartsMode::Joints,
                detail: Detail::Resolution(300),
                ..Settings::default()
            },
        ),
        (
            "bouncing-ball",
            futurist::synth::bouncing_ball(),
            Settings {
                technique: temporal(14),
                size: 120.0,
                detail: Detail::Resolution(360),
                ..Settings::default()
            },
        ),
        (
            "swinging-arm",
            swinging_arm(),
            Settings {
                technique: temporal(11),
                size: 100.0,
                detail: Detail::Resolution(300),
                ..Settings::default()
            },
        ),
        (
            "swinging-arm-swept-in-time",
            swinging_arm(),
            Settings {
                technique: Technique::Sweep(futurist::technique::sweep::Settings::default()),
                size: 100.0,
                detail: Detail::Resolution(300),
                colour: futurist::colour::Colouring::Time,
                ..Settings::default()
            },
        ),
        (
            "cesium-walk",
            CESIUM_MAN.to_vec(),
            Settings {
                technique: temporal(8),
                size: 100.0,
                detail: Detail::Resolution(360),
                ..Settings::default()
            },
        ),
    ]
}

/// Sculpts one demo into `out`: `NAME.stl` (`NAME.3mf`, with its colours,
/// when coloured) and its preview `NAME.png`.
fn make(
    out: &Path,
    label: &str,
    name: &str,
    bytes: &[u8],
    settings: &Settings,
    quiet: bool,
) -> Result<()> {
    let scene = futurist::scene::load_slice(bytes, None)?;
    let ext = match settings.colour {
        futurist::colour::Colouring::None => "stl",
        _ => "3mf",
    };
    let stl = out.join(format!("{name}.{ext}"));
    let png = out.join(format!("{name}.png"));
    let s = super::bar::with_stages(quiet, label, None, |progress| -> Result<_> {
        let s = sculpt(&scene, settings, progress).with_context(|| format!("demo '{name}'"))?;
        progress.begin("write");
        s.write(&stl)?;
        progress.begin("preview");
        let (mesh, colours) = s.preview()?;
        let image = render_coloured(&mesh, colours.as_deref(), &View::default())?;
        futurist::mesh::export::write_atomic(&png, &image.png_bytes()?)?;
        Ok(s)
    })?;
    if !quiet {
        println!(
            "wrote {} (+ preview {}): {}",
            stl.display(),
            png.display(),
            super::describe(&s.report.mesh)
        );
    }
    Ok(())
}
