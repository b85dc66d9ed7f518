//! `futurist check` on the 24-copy walk (about 861 000 triangles, geometry
//! only, as `--min-wall 0` writes it) at the default 0.8 mm walls, and the
//! same mesh scaled to 2.5 mm tall (a file in metres read as millimetres:
//! the whole figure is thinner than the limit), whose check must stay as
//! quick. Prints each check's verdict once.
//!
//! Run: `cargo bench --bench check`.

use criterion::{Criterion, criterion_group, criterion_main};
use futurist::print::{PrintSettings, print_check};
use futurist::sculpt::{Settings, sculpt};

mod common;

fn bench(c: &mut Criterion) {
    let scene = common::cesium_man();
    let s = Settings {
        print: common::GEOMETRY_ONLY,
        ..common::copies(24)
    };
    let walk = sculpt(&scene, &s, &futurist::progress::Progress::new())
        .unwrap()
        .mesh;
    let (lo, hi) = walk.bounds();
    let f = 2.5 / (hi[2] - lo[2]);
    let mut tiny = walk.clone();
    for p in &mut tiny.positions {
        *p = p.map(|v| v * f);
    }
    let mut g = c.benchmark_group("check_845k_triangles");
    g.sample_size(10);
    for (name, mesh) in [("walk_100mm", &walk), ("walk_2.5mm", &tiny)] {
        let r = print_check(
            mesh,
            &PrintSettings::default(),
            &futurist::progress::Progress::new(),
        )
        .unwrap();
        eprintln!(
            "{name}: {} triangles, thinnest wall {:?}, problems {:?}",
            mesh.triangles.len(),
            r.thinnest_wall,
            r.problems
        );
        g.bench_function(name, |b| {
            b.iter(|| {
                print_check(
                    mesh,
                    &PrintSettings::default(),
                    &futurist::progress::Progress::new(),
                )
                .unwrap()
                .thin_voxels
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
