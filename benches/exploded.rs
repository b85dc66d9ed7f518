//! The exploded snapshot at the scale the thesis could not reach: every
//! triangle of CesiumMan, 4 copies each, --resolution 400.
//! Run: `cargo bench --bench exploded`.

use criterion::{Criterion, criterion_group, criterion_main};
use futurist::sculpt::{Detail, Settings, Technique, sculpt};
use futurist::technique::exploded;

mod common;

fn bench(c: &mut Criterion) {
    let scene = common::cesium_man();
    let s = Settings {
        technique: Technique::Exploded(exploded::Settings {
            copies: 4,
            ..Default::default()
        }),
        detail: Detail::Resolution(400),
        print: futurist::print::PrintSettings {
            min_wall: 0.0,
            bed: None,
        },
        thicken: false,
        ..Settings::default()
    };
    let one = sculpt(&scene, &s).unwrap();
    let t = &one.report.timings;
    eprintln!(
        "exploded: {} blocks; pose+blocks {:.3}s rasterise {:.3}s mesh {:.3}s check {:.3}s; {} triangles",
        one.report.exploded.as_ref().unwrap().stamps,
        t.pose,
        t.rasterise,
        t.mesh,
        t.check,
        one.report.mesh.triangles
    );
    let mut g = c.benchmark_group("cesium_exploded_x4_res400");
    g.sample_size(10);
    g.bench_function("sculpt", |b| {
        b.iter(|| sculpt(&scene, &s).unwrap().report.mesh.triangles)
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
