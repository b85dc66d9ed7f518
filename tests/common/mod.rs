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
            probe_voxel: None,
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
    for v in stl_shell_volumes(&stl) {
        if v > 0.0 {
            bodies.push(v);
        } else {
            cavities.push(-v);
        }
    }
    bodies.sort_by(|a, b| b.total_cmp(a));
    cavities.sort_by(|a, b| b.total_cmp(a));
    assert_eq!(
        shells(&s.mesh).len(),
        bodies.len() + cavities.len(),
        "{what}: shells"
    );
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

/// The signed volume of every connected shell of a binary STL, counted here
/// without futurist's own mesh code: corners welded by their bits, shells by
/// union-find over shared corners, volumes by the divergence theorem.
pub fn stl_shell_volumes(stl: &[u8]) -> Vec<f64> {
    let n = u32::from_le_bytes(stl[80..84].try_into().unwrap()) as usize;
    assert_eq!(stl.len(), 84 + 50 * n, "binary STL length");
    let mut ids: std::collections::HashMap<[u8; 12], usize> = std::collections::HashMap::new();
    let mut points: Vec<[f64; 3]> = Vec::new();
    let mut tris: Vec<[usize; 3]> = Vec::with_capacity(n);
    for f in 0..n {
        let mut t = [0; 3];
        for (k, slot) in t.iter_mut().enumerate() {
            let at = 84 + 50 * f + 12 + 12 * k;
            let key: [u8; 12] = stl[at..at + 12].try_into().unwrap();
            *slot = *ids.entry(key).or_insert_with(|| {
                let c = |j: usize| {
                    f64::from(f32::from_le_bytes(
                        key[4 * j..4 * j + 4].try_into().unwrap(),
                    ))
                };
                points.push([c(0), c(1), c(2)]);
                points.len() - 1
            });
        }
        tris.push(t);
    }
    let mut parent: Vec<usize> = (0..points.len()).collect();
    fn root(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in &tris {
        let a = root(&mut parent, t[0]);
        for &v in &t[1..] {
            let b = root(&mut parent, v);
            parent[b] = a;
        }
    }
    let mut volume: std::collections::BTreeMap<usize, f64> = std::collections::BTreeMap::new();
    for t in &tris {
        let [a, b, c] = t.map(|i| points[i]);
        let v = (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))
            / 6.0;
        *volume.entry(root(&mut parent, t[0])).or_insert(0.0) += v;
    }
    volume.into_values().collect()
}

/// The largest distance (mm) from a vertex of `a` to the surface of `b`,
/// exact (closest point on each nearby triangle), with distances past four
/// voxels reported as four voxels ("at least that"). `b`'s triangles are
/// bucketed in cells of four voxels, so every triangle within four voxels
/// of a vertex is in the 27 cells around it; a vertex stops looking once it
/// is within the largest distance found so far.
pub fn one_sided_hausdorff(
    a: &futurist::mesh::TriMesh,
    b: &futurist::mesh::TriMesh,
    voxel_mm: f64,
) -> f64 {
    use glam::DVec3;
    let cap = 4.0 * voxel_mm;
    let cell = |p: DVec3| (p / cap).floor().as_ivec3();
    let at = |i: u32| DVec3::from(b.positions[i as usize].map(f64::from));
    let mut grid: std::collections::HashMap<glam::IVec3, Vec<usize>> = Default::default();
    for (k, t) in b.triangles.iter().enumerate() {
        let [p, q, r] = t.map(at);
        let (lo, hi) = (cell(p.min(q).min(r)), cell(p.max(q).max(r)));
        for x in lo.x..=hi.x {
            for y in lo.y..=hi.y {
                for z in lo.z..=hi.z {
                    grid.entry(glam::IVec3::new(x, y, z)).or_default().push(k);
                }
            }
        }
    }
    // The largest distance so far, shared by the threads (f64 bits: the
    // order of non-negative floats is the order of their bits).
    let worst = std::sync::atomic::AtomicU64::new(0);
    let nearest = |v: &[f32; 3]| {
        let p = DVec3::from(v.map(f64::from));
        let c = cell(p);
        let so_far = f64::from_bits(worst.load(std::sync::atomic::Ordering::Relaxed));
        let mut best = cap;
        for d in (0..27).map(|i| glam::IVec3::new(i % 3 - 1, i / 3 % 3 - 1, i / 9 - 1)) {
            for &k in grid.get(&(c + d)).into_iter().flatten() {
                best = best.min(point_triangle(p, b.triangles[k].map(at)));
                if best <= so_far {
                    return;
                }
            }
        }
        worst.fetch_max(best.to_bits(), std::sync::atomic::Ordering::Relaxed);
    };
    use rayon::prelude::*;
    a.positions.par_iter().with_min_len(4096).for_each(nearest);
    f64::from_bits(worst.into_inner())
}

/// The distance from `p` to the triangle `t` (its closest point: a vertex,
/// an edge or the inside).
pub fn point_triangle(p: glam::DVec3, t: [glam::DVec3; 3]) -> f64 {
    let [a, b, c] = t;
    let n = (b - a).cross(c - a);
    if n.length_squared() > 0.0 {
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(u, w)| (w - u).cross(p - u).dot(n) >= 0.0);
        if inside {
            return (p - a).dot(n).abs() / n.length();
        }
    }
    [(a, b), (b, c), (c, a)]
        .iter()
        .map(|&(u, w)| {
            let e = w - u;
            let s = if e.length_squared() > 0.0 {
                ((p - u).dot(e) / e.length_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p - (u + s * e)).length()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The same shape read two ways: `a` and `b` have volumes within 1%, the
/// same body count, and a symmetric Hausdorff distance of at most 2 voxels.
pub fn assert_same_shape(
    a: &futurist::sculpt::Sculpture,
    b: &futurist::sculpt::Sculpture,
    voxel_mm: f64,
    what: &str,
) {
    let (ra, rb) = (&a.report.mesh, &b.report.mesh);
    assert!(
        (ra.volume - rb.volume).abs() <= 0.01 * ra.volume.abs(),
        "{what}: volumes {} and {} mm³ differ by more than 1%",
        ra.volume,
        rb.volume
    );
    assert_eq!(ra.bodies, rb.bodies, "{what}: body counts");
    let ab = one_sided_hausdorff(&a.mesh, &b.mesh, voxel_mm);
    let ba = one_sided_hausdorff(&b.mesh, &a.mesh, voxel_mm);
    assert!(
        ab.max(ba) <= 2.0 * voxel_mm,
        "{what}: Hausdorff distance {ab:.3} / {ba:.3} mm, more than 2 voxels of {voxel_mm} mm"
    );
}

/// Writes `dir/jobs.toml`: `jobs` temporal snapshots of CesiumMan's walk
/// (2, 3, ... copies) at `resolution` voxels, each with an STL and a preview
/// under `out/`. Returns the job file.
pub fn walk_batch(dir: &Path, jobs: usize, resolution: u32) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let counts: Vec<String> = (2..2 + jobs).map(|c| c.to_string()).collect();
    let text = format!(
        "[base]\ninput = {:?}\nresolution = {resolution}\noutput = \"out/{{name}}.stl\"\n\
         preview = \"out/{{name}}.png\"\n\n[sweep]\ncount = [{}]\n\n[[job]]\nname = \"walk-{{count}}\"\n",
        data("CesiumMan/CesiumMan.glb").display().to_string(),
        counts.join(", ")
    );
    let file = dir.join("jobs.toml");
    std::fs::write(&file, text).unwrap();
    file
}

/// SHA-256 (hex) of every sculpture and preview under `dir/out`, by file name.
pub fn output_hashes(dir: &Path) -> std::collections::BTreeMap<String, String> {
    use sha2::Digest;
    let mut out = std::collections::BTreeMap::new();
    let Ok(entries) = std::fs::read_dir(dir.join("out")) else {
        return out;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.ends_with(".stl") || name.ends_with(".png") {
            let bytes = std::fs::read(e.path()).unwrap();
            let hex: String = sha2::Sha256::digest(&bytes)
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            out.insert(name, hex);
        }
    }
    out
}

/// The manifests under `dir/out`, by file name, with their bytes.
pub fn manifests(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let Ok(entries) = std::fs::read_dir(dir.join("out")) else {
        return Default::default();
    };
    entries
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".manifest.json"))
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            (name, std::fs::read(e.path()).unwrap())
        })
        .collect()
}

/// Hidden temporary files (`.NAME.PID.tmp.EXT`) under `dir/out`.
pub fn temporaries(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir.join("out")) else {
        return Vec::new();
    };
    entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && n.contains(".tmp"))
        .collect()
}

/// The techniques as the issues name them, each on `base` (its technique
/// replaced): temporal with `count` copies, spatial by joints, exploded
/// `--copies 3`, elastic and the sweep at their defaults.
pub fn every_technique(
    count: usize,
    base: &futurist::sculpt::Settings,
) -> Vec<(&'static str, futurist::sculpt::Settings)> {
    use futurist::sculpt::{PartsMode, Settings, Technique};
    use futurist::technique::{elastic, exploded, spatial, sweep, temporal};
    let with = |technique| Settings {
        technique,
        ..base.clone()
    };
    vec![
        (
            "temporal",
            with(Technique::Temporal(temporal::Settings {
                steps: temporal::Steps::Count(count),
                ..Default::default()
            })),
        ),
        (
            "spatial by joints",
            Settings {
                parts: PartsMode::Joints,
                ..with(Technique::Spatial(spatial::Settings::default()))
            },
        ),
        (
            "exploded",
            with(Technique::Exploded(exploded::Settings {
                copies: 3,
                ..Default::default()
            })),
        ),
        (
            "elastic",
            with(Technique::Elastic(elastic::Settings::default())),
        ),
        ("sweep", with(Technique::Sweep(sweep::Settings::default()))),
    ]
}

/// The largest distance from a point of either set to the nearest point of
/// the other (brute force: for the posed points of small models).
pub fn point_set_hausdorff(a: &[glam::Vec3], b: &[glam::Vec3]) -> f32 {
    let one = |a: &[glam::Vec3], b: &[glam::Vec3]| {
        a.iter()
            .map(|p| {
                b.iter()
                    .map(|q| p.distance(*q))
                    .fold(f32::INFINITY, f32::min)
            })
            .fold(0.0f32, f32::max)
    };
    one(a, b).max(one(b, a))
}

/// Runs the batch `file` unsharded with `futurist batch`; the SHA-256 of its
/// sculptures and previews (two a job).
pub fn unsharded_hashes(file: &Path, jobs: usize) -> std::collections::BTreeMap<String, String> {
    let out = futurist(&["batch", file.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let expected = output_hashes(file.parent().unwrap());
    assert_eq!(expected.len(), 2 * jobs);
    expected
}

/// Set to 1 to skip the browser test where Chromium cannot be installed
/// (CI installs it: the README's apt line).
pub const SKIP_BROWSER: &str = "FUTURIST_SKIP_BROWSER_TEST";

/// Headless Chromium: `FUTURIST_CHROMIUM`, or `chromium` (Debian's package)
/// or `chromium-browser` on the PATH.
pub fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("FUTURIST_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
        .find(|p| p.is_file())
}
