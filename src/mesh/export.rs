//! Writers (and the STL reader `check` uses). Every write is atomic: the bytes
//! go to a hidden temporary file in the destination folder, are synced, and
//! the file is renamed into place, so a crash or an error never leaves a
//! half-written output. An output path that is the input is refused.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Refuses to write `out` when it names the same file as `input`.
///
/// # Errors
/// [`Error::Invalid`] when both resolve to one file.
pub fn refuse_overwriting(out: &Path, input: &Path) -> Result<()> {
    let same = match (std::fs::canonicalize(out), std::fs::canonicalize(input)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(Error::Invalid(format!(
            "refusing to overwrite the input file {}",
            input.display()
        )));
    }
    Ok(())
}

/// What a temporary file of `path` is named around the writer's PID:
/// `.NAME.` before it, `.tmp.EXT` after it.
fn temp_affixes(path: &Path) -> (String, String) {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    (format!(".{name}."), format!(".tmp{ext}"))
}

fn temp_path(path: &Path) -> PathBuf {
    let (before, after) = temp_affixes(path);
    path.with_file_name(format!("{before}{}{after}", std::process::id()))
}

/// Temporary files being written right now (for [`remove_temporary_files`]).
static IN_FLIGHT: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Removes every temporary file a write in progress has made: call it from
/// an interrupt handler before exiting, so Ctrl-C leaves no partial output.
pub fn remove_temporary_files() {
    if let Ok(list) = IN_FLIGHT.lock() {
        for p in list.iter() {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Removes the temporary files that a killed writer of `path` left beside it
/// (`.NAME.PID.tmp.EXT`, whatever the PID; a kill by SIGKILL runs no
/// handler); returns how many. Only for the one writer of `path` (a batch
/// job, which alone writes its outputs): another process writing `path` at
/// the same moment would lose its temporary file.
pub fn remove_stale_temporaries(path: &Path) -> usize {
    let Some(dir) = path.parent() else {
        return 0;
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let (before, after) = temp_affixes(path);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let stale = |n: &str| {
        n.strip_prefix(&before)
            .and_then(|rest| rest.strip_suffix(&after))
            .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
    };
    entries
        .flatten()
        .filter(|e| stale(&e.file_name().to_string_lossy()))
        .filter(|e| std::fs::remove_file(e.path()).is_ok())
        .count()
}

/// Holds a written temporary file for `FUTURIST_TEST_SLOW_WRITE_MS`
/// milliseconds before it is renamed, so the interrupt tests can press
/// Ctrl-C mid-write. Unset (always, outside those tests), it does nothing.
fn slow_write_for_tests() {
    if let Some(ms) = std::env::var_os("FUTURIST_TEST_SLOW_WRITE_MS")
        .and_then(|v| v.to_str().and_then(|s| s.parse::<u64>().ok()))
    {
        std::thread::sleep(std::time::Duration::from_millis(ms.min(60_000)));
    }
}

/// Writes a file atomically with `fill`, which writes to the temporary path.
///
/// # Errors
/// Whatever `fill` or the file system reports; the temporary file is removed.
pub fn write_atomic_with(path: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = temp_path(path);
    if let Ok(mut l) = IN_FLIGHT.lock() {
        l.push(tmp.clone());
    }
    let result = fill(&tmp).and_then(|()| {
        slow_write_for_tests();
        let f = std::fs::File::open(&tmp).map_err(|e| Error::io(&tmp, e))?;
        f.sync_all().map_err(|e| Error::io(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    if let Ok(mut l) = IN_FLIGHT.lock() {
        l.retain(|p| p != &tmp);
    }
    result
}

/// Writes `bytes` to `path` atomically.
///
/// # Errors
/// File system errors.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |tmp| write_new(tmp, bytes))
}

/// Writes `bytes` into a new file at `tmp` (not atomically: the caller's
/// temporary file), a large file in pieces side by side.
///
/// # Errors
/// File system errors.
pub fn write_new(tmp: &Path, bytes: &[u8]) -> Result<()> {
    if bytes.len() >= 4 * PIECE {
        return write_in_pieces(tmp, bytes);
    }
    let mut f = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
    f.write_all(bytes).map_err(|e| Error::io(tmp, e))
}

/// The size of the pieces a large file (four pieces or more) is written in.
const PIECE: usize = 1 << 20;

/// Writes `bytes` into a new file at `tmp` a [`PIECE`] at a time, the
/// pieces side by side (positioned writes, so their order does not
/// matter): copying a large mesh into the page cache is then shared by
/// the cores, as the rest of the job is (`benches/compare.sh` and
/// docs/performance.md measure it against one plain write).
fn write_in_pieces(tmp: &Path, bytes: &[u8]) -> Result<()> {
    use rayon::prelude::*;
    #[cfg(unix)]
    use std::os::unix::fs::FileExt;
    let f = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
    #[cfg(unix)]
    let written = bytes
        .par_chunks(PIECE)
        .enumerate()
        .try_for_each(|(k, piece)| f.write_all_at(piece, (k * PIECE) as u64));
    #[cfg(not(unix))]
    let written = (&f).write_all(bytes);
    written.map_err(|e| Error::io(tmp, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file big enough to be written in pieces reads back as written,
    /// and replaces an older, longer one whole.
    #[test]
    fn a_large_file_is_written_whole_in_pieces() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.bin");
        std::fs::write(&path, vec![9u8; 12 << 20]).unwrap();
        let bytes: Vec<u8> = (0..(5usize << 20) + 12345)
            .map(|i| (i * 31 % 251) as u8)
            .collect();
        write_atomic(&path, &bytes).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), bytes);
        // The pieces themselves, the last one short.
        let tmp = dir.path().join("direct.bin");
        write_in_pieces(&tmp, &bytes).unwrap();
        assert_eq!(std::fs::read(&tmp).unwrap(), bytes);
        let hidden = std::fs::read_dir(dir.path())
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with('.')
            })
            .count();
        assert_eq!(hidden, 0, "no temporary file left");
    }
}
