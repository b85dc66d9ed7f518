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
        #[cfg(target_os = "linux")]
        if bytes.len() >= MAPPED && write_mapped(tmp, bytes)? {
            return Ok(());
        }
        let mut f = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        f.write_all(bytes).map_err(|e| Error::io(tmp, e))
    })
}

/// Files from this size up are written through a mapping (Linux).
#[cfg(target_os = "linux")]
const MAPPED: usize = 4 << 20;

/// Writes `bytes` into a new file at `tmp` through a shared mapping, its
/// blocks reserved first with `fallocate`: `Ok(false)` (nothing written
/// that matters) where the file system reserves no blocks or a signal cuts
/// the reservation short, so the caller writes it plainly.
///
/// On this project's VM a 43 MB `write` into the page cache took 12 ms or
/// 250-340 ms, run to run; copied into a mapping, 24-34 ms every time. The
/// reservation is what makes the mapping safe: a page of a mapped file that
/// finds no free block kills the process (`SIGBUS`), and `fallocate` either
/// reserves every block or fails, before any is written. Only the real
/// system call is used, never an emulation that writes zeros.
#[cfg(target_os = "linux")]
fn write_mapped(tmp: &Path, bytes: &[u8]) -> Result<bool> {
    use rayon::prelude::*;
    use std::os::fd::AsRawFd;
    let io = |e: std::io::Error| Error::io(tmp, e);
    let f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(true)
        .open(tmp)
        .map_err(io)?;
    let len = bytes.len();
    // SAFETY: a file of ours, open for writing; a whole-range reservation.
    if unsafe { libc::fallocate(f.as_raw_fd(), 0, 0, len as libc::off_t) } != 0 {
        let e = std::io::Error::last_os_error();
        return match e.raw_os_error() {
            // No reservation here (or a signal cut it short): the plain
            // write, which needs none.
            Some(libc::EOPNOTSUPP | libc::ENOSYS | libc::EINVAL | libc::ENODEV | libc::EINTR) => {
                Ok(false)
            }
            _ => Err(io(e)),
        };
    }
    // SAFETY: a shared mapping of the whole file, which is `len` bytes
    // long and reserved; no one else holds the temporary file.
    let p = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            len,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_SHARED,
            f.as_raw_fd(),
            0,
        )
    };
    if p == libc::MAP_FAILED {
        return Ok(false);
    }
    // SAFETY: the mapping is `len` bytes, writable, ours alone until unmapped.
    let out = unsafe { std::slice::from_raw_parts_mut(p.cast::<u8>(), len) };
    out.par_chunks_mut(1 << 20)
        .zip(bytes.par_chunks(1 << 20))
        .for_each(|(o, b)| o.copy_from_slice(b));
    // SAFETY: the mapping made above, no longer referred to.
    if unsafe { libc::munmap(p, len) } != 0 {
        return Err(io(std::io::Error::last_os_error()));
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file big enough to go through the mapping reads back as written,
    /// and replaces an older, longer one whole.
    #[test]
    fn a_large_file_is_written_whole_through_its_mapping() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.bin");
        std::fs::write(&path, vec![9u8; 12 << 20]).unwrap();
        let bytes: Vec<u8> = (0..(5usize << 20) + 12345)
            .map(|i| (i * 31 % 251) as u8)
            .collect();
        write_atomic(&path, &bytes).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), bytes);
        #[cfg(target_os = "linux")]
        {
            // The mapped path itself, where the file system reserves blocks.
            let tmp = dir.path().join("direct.bin");
            if write_mapped(&tmp, &bytes).unwrap() {
                assert_eq!(std::fs::read(&tmp).unwrap(), bytes);
            }
        }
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
