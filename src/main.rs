//! The `futurist` command line: flags -> settings -> library. Nothing else.

mod cli;

/// Freed large blocks kept for the next stage, within a budget (see
/// `cli::reuse`).
#[cfg(target_os = "linux")]
#[global_allocator]
static ALLOC: cli::reuse::Reuse = cli::reuse::Reuse;

fn main() {
    // Built for x86-64-v2 (`.cargo/config.toml`): a processor without it is
    // refused in words, first thing. Read by cpuid, not
    // `is_x86_feature_detected!`, which the build's own target answers.
    #[cfg(all(target_arch = "x86_64", target_feature = "sse4.2"))]
    {
        use std::arch::x86_64::__cpuid;
        // SAFETY: cpuid is on every x86-64 processor (the call is safe from
        // Rust 1.94; `unsafe` for the older ones `rust-version` allows).
        #[allow(unused_unsafe)]
        let (basic, extended) = unsafe { (__cpuid(1).ecx, __cpuid(0x8000_0001).ecx) };
        // SSE3, SSSE3, CMPXCHG16B, SSE4.1, SSE4.2, POPCNT; LAHF/SAHF.
        let needed = 1 | 1 << 9 | 1 << 13 | 1 << 19 | 1 << 20 | 1 << 23;
        if basic & needed != needed || extended & 1 == 0 {
            eprintln!(
                "futurist: error: this build needs an x86-64-v2 processor (SSE4.2, POPCNT); \
                 rebuild with RUSTFLAGS=\"-C target-cpu=x86-64\" for this one"
            );
            std::process::exit(2);
        }
    }
    // Output into a closed pipe (`futurist inspect FILE | head`) ends the
    // process quietly, as it does any Unix tool, instead of a panic in
    // `println!`.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to its default before any
    // thread starts; no handler runs Rust code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // Big arrays (a tile's or the wall probe's dense grids, the check's edge
    // lists) come and go a stage at a time. glibc's allocator raises its
    // mmap threshold to the largest block freed (up to 32 MB) and then keeps
    // such blocks in its arenas, so freed grids of one stage stay resident
    // under the next: fixing the threshold at 1 MB returns them to the
    // system when freed, so the peak follows the live stage, not the
    // stages before it (docs/performance.md gives the peak memory). Rust's
    // own blocks of 1 MB and more are `ALLOC`'s (kept within its budget);
    // this is for the rest, OpenVDB's among them.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: an allocator setting, made before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
    std::process::exit(cli::run());
}
