//! The exploded snapshot at the scale the thesis could not reach: every
//! triangle of CesiumMan, 4 copies each, --resolution 400, by default
//! (blocks rounded by half --min-wall, walls checked) and with
//! `--min-wall 0` (sharp blocks, no wall analysis), in one run.
//! Run: `cargo bench --bench exploded`.

use criterion::{Criterion, criterion_group, criterion_main};
use futurist::sculpt::{Detail, Settings, Technique};
use futurist::technique::exploded;

mod common;

fn bench(c: &mut Criterion) {
    let scene = common::cesium_man();
    let base = Settings {
        technique: Technique::Exploded(exploded::Settings {
            copies: 4,
            ..Default::default()
        }),
        detail: Detail::Resolution(400),
        ..Settings::default()
    };
    common::default_and_geometry_only(c, "cesium_exploded_x4_res400", &scene, &base);
}

criterion_group!(benches, bench);
criterion_main!(benches);
