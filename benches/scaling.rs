//! Scaling with the number of copies: 6, 12, 24 and 48 copies of
//! CesiumMan's walk at `--resolution 400`, default settings, in one run. As
//! the copies overlap more, the time per copy should fall and the level
//! set's active voxels (its memory) follow the surface the union keeps,
//! not the copies: each count's stage times, active voxels and the time per
//! copy are printed once before it is measured.
//! Run: `cargo bench --bench scaling`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use futurist::sculpt::sculpt;

mod common;

fn bench(c: &mut Criterion) {
    let scene = common::cesium_man();
    let mut g = c.benchmark_group("cesium_walk_copies_res400");
    g.sample_size(10);
    for n in [6usize, 12, 24, 48] {
        let s = common::copies(n);
        let t = std::time::Instant::now();
        let one = sculpt(&scene, &s, &futurist::progress::Progress::new()).unwrap();
        let secs = t.elapsed().as_secs_f64();
        eprintln!(
            "{n} copies: {:.3} s ({:.0} ms per copy), {} active voxels ({} per copy); {}",
            secs,
            1000.0 * secs / n as f64,
            one.report.active_voxels,
            one.report.active_voxels / n as u64,
            common::stages(&one.report)
        );
        g.bench_with_input(BenchmarkId::from_parameter(n), &s, |b, s| {
            b.iter(|| {
                let out = sculpt(&scene, s, &futurist::progress::Progress::new()).unwrap();
                assert!(out.report.mesh.printable());
                out.report.mesh.triangles
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
