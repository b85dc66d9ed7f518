//! The `futurist` command line: flags -> settings -> library. Nothing else.

mod cli;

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
    std::process::exit(cli::run());
}
