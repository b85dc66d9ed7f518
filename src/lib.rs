#![warn(missing_docs)]
//! # futurist
//!
//! Sculptures of motion from animated glTF, after Krawczyk's *Futurist
//! Sculpting* (2006): every snapshot is rasterised into an OpenVDB level set,
//! the level sets are combined, and a checked, watertight, outward-facing
//! mesh comes out, sized in millimetres for printing.
//!
//! A ball 1 m across translating 1 m, sculpted as 3 copies 60 mm long
//! (balls of 15 mm radius, 15 mm apart): one closed, manifold, outward piece
//! with the analytic volume of the three balls' union.
//!
//! ```
//! use futurist::sculpt::{sculpt, Detail, Settings, Technique};
//! use futurist::synth::{glb, Object, Shape, Track};
//! use futurist::technique::temporal::{self, Steps};
//!
//! let ball = Object {
//!     name: "ball".into(),
//!     shape: Shape::icosphere(0.5, 3),
//!     translation: [0.0; 3],
//!     track: Some(Track {
//!         times: vec![0.0, 1.0],
//!         translations: Some(vec![[0.0; 3], [1.0, 0.0, 0.0]]),
//!         rotations: None,
//!         interpolation: "LINEAR",
//!     }),
//! };
//! let scene = futurist::scene::load_slice(&glb(&[ball]), None)?;
//! let settings = Settings {
//!     technique: Technique::Temporal(temporal::Settings { steps: Steps::Count(3), ..Default::default() }),
//!     size: 60.0,
//!     detail: Detail::Resolution(60),
//!     ..Settings::default()
//! };
//! let sculpture = sculpt(&scene, &settings, &futurist::progress::Progress::new())?;
//! let mesh = &sculpture.report.mesh;
//! assert!(mesh.printable() && mesh.bodies == 1);
//! // Three balls less the two lenses where neighbours overlap.
//! let (r, d, pi) = (15.0f64, 15.0f64, std::f64::consts::PI);
//! let union = 3.0 * 4.0 / 3.0 * pi * r.powi(3) - 2.0 * pi * (4.0 * r + d) * (2.0 * r - d).powi(2) / 12.0;
//! assert!((mesh.volume / union - 1.0).abs() < 0.03, "{} vs {union}", mesh.volume);
//! # Ok::<(), futurist::Error>(())
//! ```
//!
//! Files: [`scene::load_path`] reads a `.glb` or `.gltf`, and
//! [`sculpt::Sculpture::write`] writes any format by its extension,
//! atomically, refusing a mesh that is not printable.
//!
//! The stages and which module owns what: `ARCHITECTURE.md`.

pub mod colour;
pub mod compose;
pub mod error;
pub mod finish;
pub mod frame;
pub mod limits;
pub mod mesh;
pub mod print;
pub mod progress;
pub(crate) mod raster;
pub mod render;
pub mod scene;
pub mod sculpt;
pub mod synth;
pub mod technique;
pub mod vdb;

pub use error::{Error, Result};
