//! The speed target: 24 copies of CesiumMan's walk at --resolution 400,
//! posed, rasterised, meshed, checked and serialised to STL bytes.
//! Compares, in one run, the default job (with the wall analysis and
//! thickening rounds that `sculpt` runs unless told not to), the job Blender
//! was timed on (geometry only: manifold and orientation checks, no wall
//! analysis, as `--min-wall 0`), and that job with OpenVDB's rasterisation
//! in one pass and copy by copy.
//!
//! Run: `cargo bench --bench temporal`.

use criterion::{Criterion, criterion_group, criterion_main};
use futurist::compose::Strategy;
use futurist::sculpt::{Settings, sculpt};

mod common;

fn bench(c: &mut Criterion) {
    let scene = common::cesium_man();
    let base = common::copies(24);
    let mut g = c.benchmark_group("cesium_walk_24_copies_res400");
    g.sample_size(10);
    let geometry_only = common::GEOMETRY_ONLY;
    for (name, strategy, print) in [
        ("default", Strategy::Winding, base.print),
        ("min_wall_0", Strategy::Winding, geometry_only),
        (
            "min_wall_0_openvdb_combined",
            Strategy::Combined,
            geometry_only,
        ),
        (
            "min_wall_0_openvdb_per_copy",
            Strategy::PerCopy,
            geometry_only,
        ),
    ] {
        let s = Settings {
            strategy,
            print,
            ..base.clone()
        };
        // Stage shares, printed once per strategy.
        let one = sculpt(&scene, &s, &futurist::progress::Progress::new()).unwrap();
        eprintln!("{name}: {}", common::stages(&one.report));
        g.bench_function(name, |b| {
            b.iter(|| {
                let out = sculpt(&scene, &s, &futurist::progress::Progress::new()).unwrap();
                assert!(out.report.mesh.printable());
                futurist::mesh::formats::stl_bytes(&out.mesh).len()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
