//! OpenVDB `volumeToMesh` (`TriMesh::from_level_set`, adaptivity 0) against
//! the guaranteed mesher (`mesh::solid::mesh_clean`: field export,
//! well-composed repair, cleaning, surface nets, write-back) on the level set
//! of the 24-copy CesiumMan walk at --resolution 400 (the job of
//! benches/temporal.rs, geometry only).
//!
//! Run: `cargo bench --bench mesher`.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use futurist::mesh::TriMesh;
use futurist::mesh::solid::{CleanSettings, mesh_clean};
use futurist::sculpt::{Settings, sculpt};

mod common;

fn bench(c: &mut Criterion) {
    let scene = common::cesium_man();
    let s = Settings {
        print: common::GEOMETRY_ONLY,
        thicken: false,
        ..common::copies(24)
    };
    let ls = sculpt(&scene, &s, &futurist::progress::Progress::new())
        .unwrap()
        .level_set;
    let settings = CleanSettings::default();
    let mut g = c.benchmark_group("cesium_walk_24_copies_res400_mesh");
    g.sample_size(20);
    g.bench_function("volume_to_mesh", |b| {
        b.iter(|| TriMesh::from_level_set(&ls).unwrap().triangles.len())
    });
    g.bench_function("mesh_clean", |b| {
        b.iter_batched(
            || ls.try_clone().unwrap(),
            |mut copy| mesh_clean(&mut copy, &settings).unwrap().0.triangles.len(),
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
