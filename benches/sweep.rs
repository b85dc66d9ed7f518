//! The continuous sweep of CesiumMan's whole walk at `--resolution 400`,
//! against the 24-copy temporal snapshot of the same walk, in one run, by
//! default and with `--min-wall 0` (the sweep is meant to cost at most
//! three times the snapshot).
//! Run: `cargo bench --bench sweep`.

use criterion::{Criterion, criterion_group, criterion_main};
use futurist::sculpt::{Detail, Settings, Technique};
use futurist::technique::sweep;

mod common;

fn bench(c: &mut Criterion) {
    let scene = common::cesium_man();
    let swept = Settings {
        technique: Technique::Sweep(sweep::Settings::default()),
        detail: Detail::Resolution(400),
        ..Settings::default()
    };
    let mut g = c.benchmark_group("cesium_sweep");
    g.sample_size(10);
    for (print_name, print) in [
        ("default", Settings::default().print),
        ("min_wall_0", common::GEOMETRY_ONLY),
    ] {
        for (name, base) in [
            ("temporal_24", common::copies(24)),
            ("sweep", swept.clone()),
        ] {
            let s = Settings { print, ..base };
            let one =
                futurist::sculpt::sculpt(&scene, &s, &futurist::progress::Progress::new()).unwrap();
            eprintln!("{name}/{print_name}: {}", common::stages(&one.report));
            g.bench_function(format!("{name}/{print_name}"), |b| {
                b.iter(|| {
                    let out =
                        futurist::sculpt::sculpt(&scene, &s, &futurist::progress::Progress::new())
                            .unwrap();
                    assert!(out.report.mesh.printable());
                    out.report.mesh.triangles
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
