//! Makes a sculpture through the library API: load, choose a technique,
//! sculpt, check, write. Run: `cargo run --release --example sculpt_walk [OUT.stl]`.

use futurist::sculpt::{Detail, Settings, Technique, sculpt};
use futurist::technique::temporal::{self, Steps};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "cesium-walk.stl".into());
    let input = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/CesiumMan/CesiumMan.glb"
    );
    let scene = futurist::scene::load_path(input.as_ref())?;
    let settings = Settings {
        technique: Technique::Temporal(temporal::Settings {
            steps: Steps::Count(6),
            ..Default::default()
        }),
        size: 80.0,
        detail: Detail::Resolution(200),
        ..Settings::default()
    };
    let sculpture = sculpt(&scene, &settings, &futurist::progress::Progress::new())?;
    let m = &sculpture.report.mesh;
    if let Some(why) = m.failure() {
        return Err(format!("not printable: {why}").into());
    }
    sculpture.write(out.as_ref())?;
    println!(
        "{out}: {} triangles, {:.0} mm³, {} bodies",
        m.triangles, m.volume, m.bodies
    );
    Ok(())
}
