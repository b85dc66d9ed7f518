//! `futurist demo`: sculptures from built-in material, no input needed.

use std::path::Path;

use anyhow::Result;

pub fn run(_out: &Path, _quiet: bool) -> Result<i32> {
    anyhow::bail!("demo: not yet")
}
