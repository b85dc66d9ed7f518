//! Writers (and the STL reader `check` uses). Every write is atomic: the bytes
//! go to a hidden temporary file in the destination folder, are synced, and
//! the file is renamed into place, so a crash or an error never leaves a
//! half-written output. An output path that is the input is refused.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use super::TriMesh;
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

/// Binary STL bytes: a fixed 80-byte header, facet normals from the winding.
/// Deterministic: the same mesh gives the same bytes.
pub fn stl_bytes(mesh: &TriMesh) -> Vec<u8> {
    let mut out = Vec::with_capacity(84 + mesh.triangles.len() * 50);
    let mut header = [b' '; 80];
    let tag = b"futurist binary STL, units: millimetres, +Z up";
    header[..tag.len()].copy_from_slice(tag);
    out.extend_from_slice(&header);
    out.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| glam::Vec3::from(mesh.positions[i as usize]));
        let n = (b - a).cross(c - a).normalize_or_zero();
        for v in [n, a, b, c] {
            for k in 0..3 {
                out.extend_from_slice(&v[k].to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// Reads a binary or ASCII STL, welding bit-identical corner positions.
///
/// # Errors
/// Unreadable file, truncated binary STL, malformed ASCII STL.
pub fn read_stl(path: &Path) -> Result<TriMesh> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let bad = |m: String| Error::Invalid(format!("{}: {m}", path.display()));
    let mut corners: Vec<[f32; 3]> = Vec::new();
    let binary_len = bytes
        .get(80..84)
        .map(|b| 84 + 50 * u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    if binary_len == Some(bytes.len()) {
        for f in bytes[84..].chunks_exact(50) {
            for v in 1..4 {
                let at = v * 12;
                let c = |k: usize| {
                    f32::from_le_bytes([
                        f[at + k * 4],
                        f[at + k * 4 + 1],
                        f[at + k * 4 + 2],
                        f[at + k * 4 + 3],
                    ])
                };
                corners.push([c(0), c(1), c(2)]);
            }
        }
    } else if bytes.starts_with(b"solid") && std::str::from_utf8(&bytes).is_ok() {
        let text = std::str::from_utf8(&bytes).expect("checked UTF-8");
        for line in text.lines() {
            let mut w = line.split_whitespace();
            if w.next() == Some("vertex") {
                let v: Vec<f32> = w
                    .map(str::parse)
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|e| bad(format!("bad vertex line {line:?}: {e}")))?;
                if v.len() != 3 {
                    return Err(bad(format!("bad vertex line {line:?}")));
                }
                corners.push([v[0], v[1], v[2]]);
            }
        }
        if !corners.len().is_multiple_of(3) {
            return Err(bad("ASCII STL facet without three vertices".into()));
        }
    } else {
        return Err(bad(match binary_len {
            Some(n) => format!(
                "not an STL: binary header says {n} bytes, file has {}",
                bytes.len()
            ),
            None => "not an STL: too short".into(),
        }));
    }
    let mut map: HashMap<[u32; 3], u32> = HashMap::new();
    let mut positions = Vec::new();
    let idx: Vec<u32> = corners
        .iter()
        .map(|p| {
            *map.entry(p.map(|c| (c + 0.0).to_bits()))
                .or_insert_with(|| {
                    positions.push(*p);
                    (positions.len() - 1) as u32
                })
        })
        .collect();
    let triangles = idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    Ok(TriMesh {
        positions,
        triangles,
    })
}
