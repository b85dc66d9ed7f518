//! The `futurist` command line: flags -> settings -> library. Nothing else.

mod cli;

fn main() {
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
