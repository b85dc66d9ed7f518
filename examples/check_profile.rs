//! Wall-clock time of each part of `futurist check` on a mesh file:
//! `cargo run --release --example check_profile -- FILE.stl [MIN_WALL]`.
use std::time::Instant;
fn main() {
    let mut args = std::env::args().skip(1);
    let p = args.next().expect("a mesh file");
    let min_wall: f32 = args.next().map_or(0.8, |s| s.parse().unwrap());
    let t = Instant::now();
    let mesh = futurist::mesh::formats::read_mesh(p.as_ref()).unwrap();
    println!(
        "read {:.3} s, {} tris",
        t.elapsed().as_secs_f64(),
        mesh.triangles.len()
    );
    let t = Instant::now();
    let facts = futurist::mesh::check::check(&mesh);
    println!("facts {:.3} s", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let n = futurist::mesh::intersect::self_intersections(&mesh, 1000);
    println!(
        "self-intersections {:.3} s ({n})",
        t.elapsed().as_secs_f64()
    );
    bins_time(&mesh);
    let t = Instant::now();
    let r = futurist::mesh::thickness::thin_walls(&mesh, 0.95 * min_wall);
    println!("rays {:.3} s ({:?})", t.elapsed().as_secs_f64(), r.thinnest);
    let t = Instant::now();
    let w = futurist::print::walls_of_mesh(
        &mesh,
        &facts,
        min_wall,
        &futurist::progress::Progress::new(),
    )
    .unwrap();
    println!(
        "walls_of_mesh {:.3} s ({:?}, {} points)",
        t.elapsed().as_secs_f64(),
        w.thinnest,
        w.points.len()
    );
}
#[allow(dead_code)]
fn bins_time(mesh: &futurist::mesh::TriMesh) {
    let t = Instant::now();
    let b = futurist::mesh::bins::Bins::new(mesh, 0.0, 2.0);
    println!(
        "bins {:.3} s, {} entries",
        t.elapsed().as_secs_f64(),
        b.entries.len()
    );
}
