//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use futurist::synth::{Object, Shape, Track};

pub fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

pub fn futurist(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_futurist"))
        .args(args)
        .output()
        .expect("run futurist")
}

/// A sphere of `radius` m translating linearly through `keys` (time, position).
pub fn moving_sphere(radius: f32, keys: &[(f32, [f32; 3])]) -> Object {
    Object {
        name: "ball".into(),
        shape: Shape::icosphere(radius, 4),
        translation: [0.0; 3],
        track: Some(Track {
            times: keys.iter().map(|k| k.0).collect(),
            translations: Some(keys.iter().map(|k| k.1).collect()),
            rotations: None,
            interpolation: "LINEAR",
        }),
    }
}

/// Splits GLB bytes into (JSON, BIN).
pub fn split_glb(b: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let jl = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&b[20..20 + jl]).unwrap();
    let bin = if b.len() > 20 + jl + 8 {
        b[20 + jl + 8..].to_vec()
    } else {
        Vec::new()
    };
    (json, bin)
}

/// Packs (JSON, BIN) into GLB bytes.
pub fn pack_glb(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    futurist::mesh::formats::glb_container(json, bin)
}

/// Volume of a ball of radius r.
pub fn ball(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
}

/// Volume of the union of two balls of radius r with centres d apart.
pub fn two_balls(r: f64, d: f64) -> f64 {
    if d >= 2.0 * r {
        return 2.0 * ball(r);
    }
    let lens = std::f64::consts::PI * (4.0 * r + d) * (2.0 * r - d).powi(2) / 12.0;
    2.0 * ball(r) - lens
}

/// Default settings without the wall analysis (thin-wall probe and
/// thickening), for tests about geometry rather than printing: the mesh is
/// still checked closed, manifold and outward.
pub fn geometry_only() -> futurist::sculpt::Settings {
    futurist::sculpt::Settings {
        print: futurist::print::PrintSettings {
            min_wall: 0.0,
            bed: None,
        },
        thicken: false,
        ..futurist::sculpt::Settings::default()
    }
}

/// The smallest shell a printer can make (mm³): anything smaller is dust.
pub const DUST_MM3: f64 = 0.5;

/// What [`assert_sculpture`] found, for further assertions.
#[derive(Debug)]
pub struct Shells {
    /// Shells of positive volume (pieces), largest first (mm³).
    pub bodies: Vec<f64>,
    /// Shells of negative volume (voids), largest first (mm³, positive).
    pub cavities: Vec<f64>,
}

/// The invariants every written sculpture must hold, checked independently
/// of the report: the mesh is closed, 2-manifold, outward; the report's mesh
/// facts equal a fresh check of the mesh; the STL bytes read back to the
/// same solid (triangles, volume, bodies); the body and cavity counts the
/// report gives equal a count of the mesh's shells by signed volume. Returns
/// the shells for further assertions (see [`assert_no_dust`]).
pub fn assert_sculpture(s: &futurist::sculpt::Sculpture, what: &str) -> Shells {
    use futurist::mesh::check::{check, shells};
    let fresh = check(&s.mesh);
    assert!(fresh.printable(), "{what}: {:?}", fresh.failure());
    assert_eq!(
        s.report.mesh, fresh,
        "{what}: the report is not the mesh's check"
    );
    let stl = futurist::mesh::formats::MeshFormat::Stl.bytes(&s.mesh);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("round-trip.stl");
    std::fs::write(&path, &stl).unwrap();
    let back = check(&futurist::mesh::formats::read_mesh(&path).unwrap());
    assert!(
        back.printable(),
        "{what}: STL read back: {:?}",
        back.failure()
    );
    assert_eq!(
        (back.triangles, back.bodies, back.cavities),
        (fresh.triangles, fresh.bodies, fresh.cavities),
        "{what}: STL round trip"
    );
    assert!(
        (back.volume - fresh.volume).abs() <= 1e-4 * fresh.volume.abs().max(1.0),
        "{what}: STL volume {} vs {}",
        back.volume,
        fresh.volume
    );
    let mut bodies: Vec<f64> = Vec::new();
    let mut cavities: Vec<f64> = Vec::new();
    for sh in shells(&s.mesh) {
        if sh.volume > 0.0 {
            bodies.push(sh.volume);
        } else {
            cavities.push(-sh.volume);
        }
    }
    bodies.sort_by(|a, b| b.total_cmp(a));
    cavities.sort_by(|a, b| b.total_cmp(a));
    assert_eq!(
        (s.report.mesh.bodies, s.report.mesh.cavities),
        (bodies.len(), cavities.len()),
        "{what}: body and cavity counts against the shells"
    );
    Shells { bodies, cavities }
}

/// No shell smaller than [`DUST_MM3`].
pub fn assert_no_dust(sh: &Shells, what: &str) {
    let specks: Vec<&f64> = sh
        .bodies
        .iter()
        .chain(&sh.cavities)
        .filter(|v| **v < DUST_MM3)
        .collect();
    assert!(specks.is_empty(), "{what}: dust shells (mm³) {specks:?}");
}
