//! Finds OpenVDB and Draco and compiles the C++ shims (cpp/vdb.cc,
//! cpp/draco.cc) with cxx-build.
//!
//! Search order: `OPENVDB_ROOT` / `DRACO_ROOT` (its `include/` and `lib/`), then `/usr`, then
//! `/usr/local`. Debian 12's `libopenvdb-dev` has no pkg-config file, so the headers are looked
//! for directly (Draco's the same way).

use std::path::PathBuf;

const APT_LINE: &str = "apt-get update && apt-get install -y libopenvdb-dev libboost-dev libtbb-dev libimath-dev libblosc-dev libdraco-dev";

fn main() {
    println!("cargo:rerun-if-changed=cpp/vdb.h");
    println!("cargo:rerun-if-changed=cpp/vdb.cc");
    println!("cargo:rerun-if-changed=cpp/draco.h");
    println!("cargo:rerun-if-changed=cpp/draco.cc");
    println!("cargo:rerun-if-changed=src/vdb/ffi.rs");
    println!("cargo:rerun-if-env-changed=OPENVDB_ROOT");
    println!("cargo:rerun-if-env-changed=DRACO_ROOT");

    let root = find("OpenVDB", "OPENVDB_ROOT", "openvdb/openvdb.h");
    let draco = find("Draco", "DRACO_ROOT", "draco/compression/decode.h");

    let mut build = cxx_build::bridge("src/vdb/ffi.rs");
    build
        .file("cpp/vdb.cc")
        .file("cpp/draco.cc")
        .std("c++17")
        .include(root.join("include"))
        .include(draco.join("include"))
        .include("/usr/include/Imath")
        .flag_if_supported("-Wno-deprecated-declarations")
        .flag_if_supported("-Wno-unused-parameter")
        // OpenVDB's templates (advection, stencils, accessors) are compiled
        // here: without its asserts and at -O3, elastic CesiumMan's advection
        // took 8.0-8.6 s against 9.2-9.3 s at -O2 with asserts, the same bytes.
        .define("NDEBUG", None)
        .opt_level(3);
    build.compile("futurist_vdb");

    for prefix in [&root, &draco] {
        for lib in [
            "lib",
            "lib/x86_64-linux-gnu",
            "lib/aarch64-linux-gnu",
            "lib64",
        ] {
            let dir = prefix.join(lib);
            if dir.is_dir() {
                println!("cargo:rustc-link-search=native={}", dir.display());
            }
        }
    }
    for lib in ["openvdb", "tbb", "Imath-3_1", "draco"] {
        println!("cargo:rustc-link-lib={lib}");
    }
}

/// The install prefix holding `include/{header}`: `$var`, `/usr` or `/usr/local`.
fn find(name: &str, var: &str, header: &str) -> PathBuf {
    let mut roots: Vec<PathBuf> = Vec::new();
    if let Some(root) = std::env::var_os(var) {
        roots.push(PathBuf::from(root));
    }
    roots.push("/usr".into());
    roots.push("/usr/local".into());
    if let Some(root) = roots
        .iter()
        .find(|r| r.join("include").join(header).is_file())
    {
        return root.clone();
    }
    panic!(
        "\n\nfuturist needs the {name} headers ({header}), looked for under {}.\n\
         On Debian 12 install them with:\n\n    {APT_LINE}\n\n\
         or point {var} at a {name} install prefix.\n",
        roots
            .iter()
            .map(|r| r.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
}
