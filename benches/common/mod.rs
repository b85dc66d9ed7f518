//! What the benchmarks share: the bundled walk and the 24-copy job.
#![allow(dead_code)]

use futurist::sculpt::{Detail, Settings, Technique};
use futurist::technique::temporal::{self, Steps};

/// CesiumMan's walk, bundled in tests/data.
pub fn cesium_man() -> futurist::scene::Scene {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/CesiumMan/CesiumMan.glb"
    );
    futurist::scene::load_path(path.as_ref()).unwrap()
}

/// `count` copies at equal times, `--resolution 400`, default settings
/// otherwise.
pub fn copies(count: usize) -> Settings {
    Settings {
        technique: Technique::Temporal(temporal::Settings {
            steps: Steps::Count(count),
            ..Default::default()
        }),
        detail: Detail::Resolution(400),
        ..Settings::default()
    }
}

/// No wall analysis (`--min-wall 0`).
pub const GEOMETRY_ONLY: futurist::print::PrintSettings = futurist::print::PrintSettings {
    min_wall: 0.0,
    bed: None,
};
