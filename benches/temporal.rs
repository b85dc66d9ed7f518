//! The reference job: 24 copies of CesiumMan's walk at --resolution 400,
//! posed, rasterised, meshed, checked and serialised to STL bytes.
//! Compares, in one run, the default job (with the wall analysis and
//! thickening rounds that `sculpt` runs unless told not to), the job the
//! Blender peer matches (geometry only: manifold and orientation checks, no wall
//! analysis, as `--min-wall 0`), and that job with OpenVDB's rasterisation
//! in one pass and copy by copy.
//!
//! Then the two compared, paired: the default job and `--min-wall 0` by
//! turns (A B B A ...), so that the machine's drift falls on both, each
//! pair's ratio and their median printed (`PAIRS` pairs, 10 unless set).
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

/// The default job's time over `--min-wall 0`'s, pair by pair.
fn paired(_: &mut Criterion) {
    let scene = common::cesium_man();
    let base = common::copies(24);
    let geometry_only = Settings {
        print: common::GEOMETRY_ONLY,
        ..base.clone()
    };
    let pairs: usize = std::env::var("PAIRS")
        .ok()
        .and_then(|p| p.parse().ok())
        .unwrap_or(10);
    let time = |s: &Settings| {
        let t = std::time::Instant::now();
        let out = sculpt(&scene, s, &futurist::progress::Progress::new()).unwrap();
        assert!(out.report.mesh.printable());
        std::hint::black_box(futurist::mesh::formats::stl_bytes(&out.mesh).len());
        t.elapsed().as_secs_f64()
    };
    time(&base);
    let (mut ratios, mut least) = (Vec::new(), (f64::INFINITY, f64::INFINITY));
    for k in 0..pairs {
        let (d, g) = if k % 2 == 0 {
            let d = time(&base);
            (d, time(&geometry_only))
        } else {
            let g = time(&geometry_only);
            (time(&base), g)
        };
        eprintln!(
            "pair {k}: default {d:.3} s, min_wall_0 {g:.3} s, ratio {:.3}",
            d / g
        );
        ratios.push(d / g);
        least = (least.0.min(d), least.1.min(g));
    }
    ratios.sort_by(f64::total_cmp);
    if !ratios.is_empty() {
        let n = ratios.len();
        let median = 0.5 * (ratios[(n - 1) / 2] + ratios[n / 2]);
        eprintln!(
            "cesium_walk_24_copies_res400 default / min_wall_0: median {median:.3} over {pairs} pairs (least {:.3}, most {:.3}); fastest runs {:.3} s / {:.3} s = {:.3}",
            ratios[0],
            ratios[n - 1],
            least.0,
            least.1,
            least.0 / least.1
        );
    }
}

criterion_group!(benches, bench, paired);
criterion_main!(benches);
