//! CPU time (not wall time: stable on a loaded machine) of the mesher's
//! labelling and surface nets against OpenVDB `volumeToMesh`, on a `.vdb`
//! (e.g. one cached by `MESHER_CACHE=dir cargo run --release --example
//! mesher_compare`). Run with `RAYON_NUM_THREADS=1` for per-core cost:
//! `cargo run --release --example mesher_profile -- FILE.vdb`.

fn cpu() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}
fn main() {
    let p = std::env::args().nth(1).unwrap();
    let ls = futurist::vdb::LevelSet::read_vdb(p.as_ref()).unwrap();
    let mut f = futurist::mesh::field::Field::from_level_set(&ls).unwrap();
    futurist::mesh::wellcomposed::repair(&mut f);
    for _ in 0..3 {
        let t = cpu();
        let l = futurist::mesh::components::label(&f);
        println!("label cpu {:.3} s, {} comps", cpu() - t, l.components.len());
        let t = cpu();
        let m = futurist::mesh::nets::surface_nets(&f);
        println!("nets cpu {:.3} s, {} tris", cpu() - t, m.triangles.len());
        let t = cpu();
        let _ = futurist::mesh::TriMesh::from_level_set(&ls).unwrap();
        println!("volumeToMesh cpu {:.3} s", cpu() - t);
    }
}
