//! Spatial snapshot of CesiumMan segmented by joints (--parts joints
//! --spacing-rel 0.5, --resolution 400): the share of path stepping against
//! posing, rasterising and meshing. Run: `cargo bench --bench spatial`.

use criterion::{Criterion, criterion_group, criterion_main};
use futurist::sculpt::{Detail, PartsMode, Settings, Technique, sculpt};
use futurist::technique::spatial::{self, Spacing};

mod common;

fn bench(c: &mut Criterion) {
    let scene = common::cesium_man();
    let s = Settings {
        technique: Technique::Spatial(spatial::Settings {
            spacing: Spacing::Relative(0.5),
            ..Default::default()
        }),
        parts: PartsMode::Joints,
        detail: Detail::Resolution(400),
        print: futurist::print::PrintSettings {
            min_wall: 0.0,
            bed: None,
            probe_voxel: None,
        },
        thicken: false,
        ..Settings::default()
    };
    let one = sculpt(&scene, &s, &futurist::progress::Progress::new()).unwrap();
    let t = &one.report.timings;
    let total = t.stamps + t.pose + t.rasterise + t.mesh + t.check;
    eprintln!(
        "spatial/joints: {} stamps; stepping {:.3}s ({:.1}%), pose {:.3}s ({:.1}%), rasterise {:.3}s ({:.1}%), mesh {:.3}s, check {:.3}s",
        one.report.stamps.len(),
        t.stamps,
        100.0 * t.stamps / total,
        t.pose,
        100.0 * t.pose / total,
        t.rasterise,
        100.0 * t.rasterise / total,
        t.mesh,
        t.check
    );
    let mut g = c.benchmark_group("cesium_spatial_joints_res400");
    g.sample_size(10);
    g.bench_function("sculpt", |b| {
        b.iter(|| {
            sculpt(&scene, &s, &futurist::progress::Progress::new())
                .unwrap()
                .report
                .mesh
                .triangles
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
