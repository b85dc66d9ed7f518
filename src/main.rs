//! The `futurist` command line: flags -> settings -> library. Nothing else.

mod cli;

fn main() {
    std::process::exit(cli::run());
}
