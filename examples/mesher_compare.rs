//! OpenVDB `volumeToMesh` against the guaranteed mesher (`mesh::solid`) on
//! the sculptures known to give non-manifold `volumeToMesh` output, and the
//! timing comparison on the 24-copy CesiumMan walk at resolution 400.
//!
//! Run: `cargo run --release --example mesher_compare [case...]`
//! (cases: cesium_elastic, robot_elastic, morph_exploded, knight_temporal,
//! cesium_walk_24; default: all).

use std::time::Instant;

use futurist::mesh::TriMesh;
use futurist::mesh::check::check;
use futurist::mesh::intersect::self_intersections;
use futurist::mesh::solid::{CleanSettings, mesh_clean};
use futurist::sculpt::{Detail, Settings, Technique, sculpt};
use futurist::technique::{elastic, exploded, temporal};

fn data(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

fn geometry_only() -> Settings {
    Settings {
        print: futurist::print::PrintSettings {
            min_wall: 0.0,
            bed: None,
            probe_voxel: None,
        },
        thicken: false,
        ..Settings::default()
    }
}

/// The cases: name, file, clip, settings.
pub fn cases() -> Vec<(&'static str, &'static str, Settings)> {
    vec![
        (
            "cesium_elastic",
            "CesiumMan/CesiumMan.glb",
            Settings {
                technique: Technique::Elastic(elastic::Settings {
                    stretch: 0.2,
                    ..Default::default()
                }),
                ..geometry_only()
            },
        ),
        (
            "robot_elastic",
            "RobotExpressive/RobotExpressive.glb",
            Settings {
                technique: Technique::Elastic(elastic::Settings::default()),
                ..geometry_only()
            },
        ),
        (
            "morph_exploded",
            "MorphStressTest/MorphStressTest.gltf",
            Settings {
                technique: Technique::Exploded(exploded::Settings {
                    copies: 3,
                    seed: 2,
                    ..Default::default()
                }),
                ..geometry_only()
            },
        ),
        (
            "knight_temporal",
            "KayKit_Knight/Knight.glb",
            Settings {
                technique: Technique::Temporal(temporal::Settings {
                    steps: temporal::Steps::Count(6),
                    ..Default::default()
                }),
                detail: Detail::Resolution(300),
                ..geometry_only()
            },
        ),
        (
            "cesium_walk_24",
            "CesiumMan/CesiumMan.glb",
            Settings {
                technique: Technique::Temporal(temporal::Settings {
                    steps: temporal::Steps::Count(24),
                    ..Default::default()
                }),
                detail: Detail::Resolution(400),
                ..geometry_only()
            },
        ),
    ]
}

fn best_of<T>(n: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..n {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(r);
    }
    (best, out.unwrap())
}

fn main() {
    let wanted: Vec<String> = std::env::args().skip(1).collect();
    for (name, file, settings) in cases() {
        if !wanted.is_empty() && !wanted.iter().any(|w| w == name) {
            continue;
        }
        // MESHER_CACHE=dir keeps the sculpted level sets between runs.
        let cached = std::env::var_os("MESHER_CACHE")
            .map(|d| std::path::PathBuf::from(d).join(format!("{name}.vdb")));
        let ls = match &cached {
            Some(p) if p.is_file() => futurist::vdb::LevelSet::read_vdb(p).unwrap(),
            _ => {
                let scene = futurist::scene::load_path(&data(file)).unwrap();
                let ls = sculpt(&scene, &settings, &futurist::progress::Progress::new())
                    .unwrap()
                    .level_set;
                if let Some(p) = &cached {
                    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
                    ls.write_vdb(p, name).unwrap();
                }
                ls
            }
        };
        let (t_vdb, vdb) = best_of(3, || TriMesh::from_level_set(&ls).unwrap());
        let rv = check(&vdb);
        println!(
            "{name}: voxel {:.3} mm, {} active voxels",
            ls.voxel_size(),
            ls.active_voxel_count()
        );
        println!(
            "  volumeToMesh   {t_vdb:.3} s  {} tris  printable {} ({})  non-manifold edges {} vertices {}  shells {} (+{} -{})  self-intersections {}",
            rv.triangles,
            rv.printable(),
            rv.failure().unwrap_or_default(),
            rv.non_manifold_edges,
            rv.non_manifold_vertices,
            rv.shells,
            rv.bodies,
            rv.cavities + rv.inverted_shells,
            self_intersections(&vdb, 1000)
        );
        for keep in [false, true] {
            let s = CleanSettings {
                floor_mm3: 1.0,
                keep_cavities: keep,
            };
            let (t_ours, (mesh, report)) = best_of(3, || {
                let mut copy = ls.try_clone().unwrap();
                mesh_clean(&mut copy, &s).unwrap()
            });
            let r = check(&mesh);
            let w = TriMesh::welded(&mesh.positions, &mesh.triangles);
            let t = &report.timings;
            println!(
                "  mesh_clean{}  {t_ours:.3} s (export {:.3} repair {:.3} clean {:.3} nets {:.3} write-back {:.3})  {} tris  printable {}  welded same {}  shells {} (+{} -{})  self-intersections {}",
                if keep { "/keep" } else { "     " },
                t.export,
                t.repair,
                t.clean,
                t.nets,
                t.write_back,
                r.triangles,
                r.printable(),
                w.positions.len() == mesh.positions.len(),
                r.shells,
                r.bodies,
                r.cavities + r.inverted_shells,
                self_intersections(&mesh, 1000)
            );
            println!(
                "    flips {}  bodies {}  dust {} ({:.3} mm³)  cavities filled {} ({:.3} mm³)  kept {}  voxels written {}  ratio to volumeToMesh {:.2}",
                report.flips,
                report.bodies,
                report.dust_removed,
                report.dust_volume,
                report.cavities_filled,
                report.cavities_filled_volume,
                report.cavities_kept,
                report.voxels_written,
                t_ours / t_vdb
            );
        }
    }
}
