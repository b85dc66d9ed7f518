//! What the benchmarks share: the bundled walk and the 24-copy job.
#![allow(dead_code)]

use futurist::sculpt::{Detail, Settings, Technique};
use futurist::technique::temporal::{self, Steps};

/// CesiumMan's walk, bundled in tests/data.
pub fn cesium_man() -> futurist::scene::Scene {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/CesiumMan/CesiumMan.glb"
    );
    futurist::scene::load_path(path.as_ref()).unwrap()
}

/// `count` copies at equal times, `--resolution 400`, default settings
/// otherwise.
pub fn copies(count: usize) -> Settings {
    Settings {
        technique: Technique::Temporal(temporal::Settings {
            steps: Steps::Count(count),
            ..Default::default()
        }),
        detail: Detail::Resolution(400),
        ..Settings::default()
    }
}

/// No wall analysis (`--min-wall 0`).
pub const GEOMETRY_ONLY: futurist::print::PrintSettings = futurist::print::PrintSettings {
    min_wall: 0.0,
    bed: None,
    probe_voxel: None,
};

/// Benchmarks `base` as given (the default print settings) and with
/// [`GEOMETRY_ONLY`], printing each one's stage times once.
pub fn default_and_geometry_only(
    c: &mut criterion::Criterion,
    group: &str,
    scene: &futurist::scene::Scene,
    base: &Settings,
) {
    let mut g = c.benchmark_group(group);
    g.sample_size(10);
    for (name, print) in [("default", base.print), ("min_wall_0", GEOMETRY_ONLY)] {
        let s = Settings {
            print,
            ..base.clone()
        };
        let one =
            futurist::sculpt::sculpt(scene, &s, &futurist::progress::Progress::new()).unwrap();
        eprintln!("{group}/{name}: {}", stages(&one.report));
        g.bench_function(name, |b| {
            b.iter(|| {
                let out = futurist::sculpt::sculpt(scene, &s, &futurist::progress::Progress::new())
                    .unwrap();
                assert!(out.report.mesh.printable());
                out.report.mesh.triangles
            })
        });
    }
    g.finish();
}

/// One line of a sculpture's stage times, triangles, band and thickening.
pub fn stages(r: &futurist::sculpt::Report) -> String {
    let t = &r.timings;
    format!(
        "pose {:.3}s rasterise {:.3}s advect {:.3}s mesh {:.3}s check {:.3}s finish {:.3}s; {} triangles, {} active voxels, thickening {:?}",
        t.pose,
        t.rasterise,
        t.advect,
        t.mesh,
        t.check,
        t.finish,
        r.mesh.triangles,
        r.active_voxels,
        r.thickening
    )
}
