//! Wall-clock and CPU time of each part of `futurist check` on a mesh file:
//! `cargo run --release --example check_profile -- FILE.stl [MIN_WALL]`.
//! The CPU time (all threads, from /proc) is steadier than the wall clock
//! on a shared machine.
use std::time::Instant;

/// CPU seconds this process has used (user + system, all threads).
fn cpu() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command's closing parenthesis: utime is the 12th.
    let rest = stat.rsplit_once(')').map_or("", |r| r.1);
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|x| x.parse().ok())
        .collect();
    f.iter().sum::<f64>() / 100.0
}

/// Runs `f`, printing its wall and CPU time after `what`.
fn timed<T>(what: &str, f: impl FnOnce() -> T, say: impl FnOnce(&T) -> String) -> T {
    let (t, c) = (Instant::now(), cpu());
    let r = f();
    println!(
        "{what:<20} {:.3} s wall {:.2} s cpu  {}",
        t.elapsed().as_secs_f64(),
        cpu() - c,
        say(&r)
    );
    r
}

fn main() {
    let mut args = std::env::args().skip(1);
    let p = args.next().expect("a mesh file");
    let min_wall: f32 = args.next().map_or(0.8, |s| s.parse().unwrap());
    let mesh = timed(
        "read",
        || futurist::mesh::formats::read_mesh(p.as_ref()).unwrap(),
        |m| format!("{} triangles", m.triangles.len()),
    );
    let facts = timed(
        "facts",
        || futurist::mesh::check::check(&mesh),
        |_| String::new(),
    );
    timed(
        "self-intersections",
        || futurist::mesh::intersect::self_intersections(&mesh, 1000),
        |n| format!("{n}"),
    );
    timed(
        "bins",
        || futurist::mesh::bins::Bins::new(&mesh, 0.0, 2.0),
        |b| format!("{} entries", b.entries.len()),
    );
    timed(
        "rays (all)",
        || futurist::mesh::thickness::thin_walls(&mesh, 0.95 * min_wall),
        |r| format!("{:?}", r.thinnest),
    );
    timed(
        "walls_of_mesh",
        || {
            futurist::print::walls_of_mesh(
                &mesh,
                &(&facts).into(),
                min_wall,
                &futurist::progress::Progress::new(),
            )
            .unwrap()
        },
        |w| format!("{:?}, {} points", w.thinnest, w.points.len()),
    );
}
