//! Named limits on what futurist reads, so that a hostile or broken file
//! costs bounded time and memory before it is refused.
//!
//! | limit | default | raised with |
//! |---|---|---|
//! | bytes of an input: a mesh file, or a glTF file and its external buffers together | 1024 MB | `FUTURIST_MAX_INPUT_MB` |
//! | bytes a glTF's compressed geometry (meshopt, Draco) decodes to, apart from the input | the input limit | `FUTURIST_MAX_INPUT_MB` |
//! | bytes a ZIP (3MF) entry inflates to, over the archive; the memory an FBX file is read into | 1024 MB | `FUTURIST_MAX_INFLATED_MB` |
//! | glTF nodes | 1 000 000 | `FUTURIST_MAX_NODES` |
//! | glTF node depth (levels from a root, the root is 1) | 100 000 | `FUTURIST_MAX_DEPTH` |
//! | triangles (a glTF scene's parts together, or a mesh file) | 20 000 000 | `FUTURIST_MAX_TRIANGLES` |
//! | keyframes (key times over all animation channels) | 10 000 000 | `FUTURIST_MAX_KEYFRAMES` |
//!
//! Each is a setting, not a flag: an environment variable read when a file
//! is read ([`Limits::from_env`]), so every command (`inspect`, `sculpt`,
//! `check`, `render`, `batch`) and a library user get the same ones. A file
//! past a limit is refused with one line naming the limit, its value and
//! the variable that raises it. Guarantees: a file is never read past
//! `FUTURIST_MAX_INPUT_MB` (a stream such as `/dev/zero` is read with that
//! cap, a regular file is refused from its size before it is read), and a
//! ZIP entry is never inflated past its declared size nor past
//! `FUTURIST_MAX_INFLATED_MB` in all.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// The limits in force; [`Limits::default`] holds the documented defaults.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Most bytes read for one input (a glTF file's external buffers count
    /// with it).
    pub input_bytes: u64,
    /// Most bytes inflated from one ZIP (3MF) archive; the most memory ufbx
    /// reads one FBX file into (and its blend shapes' deltas).
    pub inflated_bytes: u64,
    /// Most glTF nodes.
    pub nodes: usize,
    /// Most levels of the glTF node hierarchy.
    pub depth: usize,
    /// Most triangles (a scene's parts together, or a mesh file).
    pub triangles: usize,
    /// Most key times over all animation channels.
    pub keyframes: usize,
}

const MB: u64 = 1 << 20;

impl Default for Limits {
    fn default() -> Self {
        Limits {
            input_bytes: 1024 * MB,
            inflated_bytes: 1024 * MB,
            nodes: 1_000_000,
            depth: 100_000,
            triangles: 20_000_000,
            keyframes: 10_000_000,
        }
    }
}

/// Reads `FUTURIST_MAX_{name}` as a whole number, or `default` when unset.
fn env_number(name: &str, default: u64) -> Result<u64> {
    let var = format!("FUTURIST_MAX_{name}");
    match std::env::var(&var) {
        Err(_) => Ok(default),
        Ok(s) => s.trim().parse::<u64>().map_err(|_| {
            let shown: String = s.chars().take(40).flat_map(char::escape_default).collect();
            Error::Invalid(format!("{var} must be a whole number, got \"{shown}\""))
        }),
    }
}

impl Limits {
    /// The defaults, each replaced by its `FUTURIST_MAX_*` variable when set.
    ///
    /// # Errors
    /// A variable that is not a whole number.
    pub fn from_env() -> Result<Limits> {
        let d = Limits::default();
        let count = |name: &str, v: usize| -> Result<usize> {
            Ok(usize::try_from(env_number(name, v as u64)?).unwrap_or(usize::MAX))
        };
        Ok(Limits {
            input_bytes: env_number("INPUT_MB", d.input_bytes / MB)?.saturating_mul(MB),
            inflated_bytes: env_number("INFLATED_MB", d.inflated_bytes / MB)?.saturating_mul(MB),
            nodes: count("NODES", d.nodes)?,
            depth: count("DEPTH", d.depth)?,
            triangles: count("TRIANGLES", d.triangles)?,
            keyframes: count("KEYFRAMES", d.keyframes)?,
        })
    }
}

/// The one-line refusal of `what` (e.g. "150000 nodes") over `limit`, the
/// value of the setting `FUTURIST_MAX_{name}`.
pub(crate) fn exceeded(what: &str, limit: impl std::fmt::Display, name: &str) -> Error {
    Error::Invalid(format!(
        "{what}; the limit is {limit} (raise it with FUTURIST_MAX_{name}=N)"
    ))
}

/// `Ok` when `n` is at most `limit`, else [`exceeded`] with `what` = "{n} {noun}".
pub(crate) fn check_count(n: usize, limit: usize, noun: &str, name: &str) -> Result<()> {
    if n <= limit {
        return Ok(());
    }
    Err(exceeded(&format!("{n} {noun}"), limit, name))
}

/// A look at a stream's first bytes that may refuse it (see [`read_input`]).
pub(crate) type Sniff<'a> = dyn Fn(&[u8]) -> Result<()> + 'a;

/// The bytes of `path`, at most `limits.input_bytes` of them: a regular file
/// larger than that is refused from its size, unread; anything else (a
/// pipe, a device) is read up to the cap and refused past it. `sniff`, when
/// given, sees the first bytes of a stream (up to 64 KB) and may refuse the
/// input before more is read.
///
/// # Errors
/// The file cannot be read, is larger than the limit, or `sniff` refuses it.
pub(crate) fn read_input(path: &Path, limits: &Limits, sniff: Option<&Sniff>) -> Result<Vec<u8>> {
    let cap = limits.input_bytes;
    let too_big = |size: String| {
        exceeded(
            &format!("{} {size}", path.display()),
            format!("{} MB per input file", cap / MB),
            "INPUT_MB",
        )
    };
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    if meta.is_file() && meta.len() > cap {
        return Err(too_big(format!("is {} MB", meta.len().div_ceil(MB))));
    }
    let mut reader = file.take(cap.saturating_add(1));
    let mut out = Vec::new();
    if !meta.is_file()
        && let Some(sniff) = sniff
    {
        let mut head = (&mut reader).take(64 * 1024);
        head.read_to_end(&mut out).map_err(|e| Error::io(path, e))?;
        sniff(&out)?;
    }
    reader
        .read_to_end(&mut out)
        .map_err(|e| Error::io(path, e))?;
    if out.len() as u64 > cap {
        return Err(too_big(format!("goes on past {} MB", cap / MB)));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stream_is_read_with_a_cap() {
        let small = Limits {
            input_bytes: MB,
            ..Limits::default()
        };
        let e = read_input(Path::new("/dev/zero"), &small, None).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("the limit is 1 MB per input file"), "{msg}");
        assert!(msg.contains("FUTURIST_MAX_INPUT_MB"), "{msg}");
    }
}
