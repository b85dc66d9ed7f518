//! Motion elasticity of CesiumMan's walk at default settings (the end of
//! the walk stretched back by 0.1 s, `--resolution 400`), by default and
//! with `--min-wall 0`, in one run.
//! Run: `cargo bench --bench elastic`.

use criterion::{Criterion, criterion_group, criterion_main};
use futurist::sculpt::{Settings, Technique};
use futurist::technique::elastic;

mod common;

fn bench(c: &mut Criterion) {
    let scene = common::cesium_man();
    let base = Settings {
        technique: Technique::Elastic(elastic::Settings::default()),
        ..Settings::default()
    };
    common::default_and_geometry_only(c, "cesium_elastic", &scene, &base);
}

criterion_group!(benches, bench);
criterion_main!(benches);
