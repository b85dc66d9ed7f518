//! # futurist
//!
//! Sculptures of motion from animated glTF, after Krawczyk's *Futurist
//! Sculpting* (2006): every snapshot is rasterised into an OpenVDB level set,
//! the level sets are combined, and a checked, watertight, outward-facing
//! mesh comes out, sized in millimetres for printing.
//!
//! ```no_run
//! use futurist::sculpt::{sculpt, Settings, Technique};
//! use futurist::technique::temporal::{self, Steps};
//!
//! let scene = futurist::scene::load_path("walk.glb".as_ref())?;
//! let settings = Settings {
//!     technique: Technique::Temporal(temporal::Settings { steps: Steps::Count(12), ..Default::default() }),
//!     size: 120.0,
//!     ..Settings::default()
//! };
//! let sculpture = sculpt(&scene, &settings)?;
//! assert!(sculpture.report.mesh.printable());
//! sculpture.write("walk.stl".as_ref())?;
//! # Ok::<(), futurist::Error>(())
//! ```

pub mod compose;
pub mod error;
pub mod finish;
pub mod frame;
pub mod mesh;
pub mod print;
pub mod progress;
pub mod render;
pub mod scene;
pub mod sculpt;
pub mod synth;
pub mod technique;
pub mod vdb;

pub use error::{Error, Result};
