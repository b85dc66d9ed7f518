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

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp{ext}", std::process::id()))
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
    write_atomic_with(path, |tmp| {
        let mut f = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        f.write_all(bytes).map_err(|e| Error::io(tmp, e))
    })
}
