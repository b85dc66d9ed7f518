//! The ZIP container of a 3MF package, through the `zip` crate.
//!
//! Written: deflated entries in the order given, each at deflate level 6
//! with the fixed DOS timestamp 1980-01-01 00:00 and fixed Unix
//! permissions, so the same entries give the same bytes.
//!
//! Read, bounded: the central directory's declared sizes of the entries
//! asked for are added up and checked against the limit before any entry
//! is inflated (a small archive cannot fill memory); an entry is inflated
//! no further than one byte past its declared size, and one that holds more
//! or less than it declares, or whose CRC-32 differs, is refused. Only
//! stored and deflated entries are read.

use std::collections::HashMap;
use std::io::{Cursor, Read, Write};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipArchive, ZipWriter};

/// A ZIP archive of `entries` (name, bytes), deflated, in order.
pub(super) fn zip(entries: &[(&str, Vec<u8>)]) -> Vec<u8> {
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .compression_level(Some(6))
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644);
    let mut out = ZipWriter::new(Cursor::new(Vec::new()));
    for (name, data) in entries {
        // Writing to memory fails only on names given twice, which the
        // package's fixed names never are.
        out.start_file(*name, options)
            .and_then(|()| out.write_all(data).map_err(Into::into))
            .expect("a ZIP entry written to memory");
    }
    out.finish()
        .expect("a ZIP archive written to memory")
        .into_inner()
}

/// The entries of a ZIP archive (stored or deflated) whose names `want`
/// accepts, by name, their declared sizes together at most `limit` bytes
/// (see the module's docs for what is checked, and when).
///
/// # Errors
/// Not a ZIP archive, an entry truncated, packed another way, encrypted,
/// holding other than it declares or failing its CRC-32, or more than
/// `limit` bytes declared: as words, with the entry's name where one is to
/// blame.
pub(super) fn unzip_within(
    bytes: &[u8],
    want: &dyn Fn(&str) -> bool,
    limit: u64,
) -> Result<HashMap<String, Vec<u8>>, String> {
    let mut archive = ZipArchive::new(Cursor::new(bytes))
        .map_err(|e| format!("not a ZIP archive (3MF files are ZIP): {e}"))?;
    // The entries wanted, their declared sizes checked before any inflating.
    let mut wanted = Vec::new();
    let mut declared = 0u64;
    for k in 0..archive.len() {
        let entry = archive
            .by_index_data(k)
            .map_err(|e| format!("bad ZIP entry {k}: {e}"))?;
        let name = String::from_utf8_lossy(entry.name_raw()).into_owned();
        if !want(&name) {
            continue;
        }
        let method = entry.compression();
        if !matches!(
            method,
            CompressionMethod::Stored | CompressionMethod::Deflated
        ) {
            return Err(format!("ZIP method {method} in {name} is not supported"));
        }
        declared = declared.saturating_add(entry.size());
        if declared > limit {
            return Err(crate::limits::exceeded(
                &format!("{name} inflates to {} MB", declared.div_ceil(1 << 20)),
                format!("{} MB per archive", limit >> 20),
                "INFLATED_MB",
            )
            .to_string());
        }
        wanted.push((k, name, entry.size()));
    }
    let mut out = HashMap::new();
    for (k, name, size) in wanted {
        let file = archive
            .by_index(k)
            .map_err(|e| format!("{name}: bad ZIP entry: {e}"))?;
        out.insert(name.clone(), entry_data(&name, file, size)?);
    }
    Ok(out)
}

/// A ZIP entry's bytes, which must be the `size` its directory declares:
/// read to at most one byte past it.
fn entry_data(name: &str, file: impl Read, size: u64) -> Result<Vec<u8>, String> {
    // Room for what a declared size promises, up to what a read can hold.
    let mut data = Vec::with_capacity(usize::try_from(size).unwrap_or(0).min(1 << 26));
    let read = file.take(size.saturating_add(1)).read_to_end(&mut data);
    let past = format!("{name} inflates past the {size} bytes its ZIP directory declares");
    match read {
        Err(e) if e.to_string().contains("larger than its declared") => Err(past),
        Err(e) => Err(format!("bad data in {name}: {e}")),
        Ok(n) if n as u64 > size => Err(past),
        Ok(n) if (n as u64) < size => Err(format!(
            "{name} holds {n} bytes, its ZIP directory declares {size}"
        )),
        Ok(_) => Ok(data),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zip_round_trips_and_is_deterministic() {
        let entries = [
            ("a.txt", b"hello hello hello".to_vec()),
            ("b/c", vec![7; 1000]),
        ];
        let z = zip(&entries);
        assert_eq!(z, zip(&entries), "the same entries, the same bytes");
        let m = unzip_within(&z, &|_| true, u64::MAX).unwrap();
        assert_eq!(m["a.txt"], b"hello hello hello");
        assert_eq!(m["b/c"], vec![7; 1000]);
        let only = unzip_within(&z, &|n| n == "b/c", u64::MAX).unwrap();
        assert_eq!(only.len(), 1);
    }

    #[test]
    fn declared_sizes_past_the_limit_are_refused_before_inflating() {
        let z = zip(&[("a", vec![1; 600]), ("b", vec![2; 600])]);
        assert!(unzip_within(&z, &|_| true, 1200).is_ok());
        let e = unzip_within(&z, &|_| true, 1000).unwrap_err();
        assert!(
            e.starts_with("b inflates to 1 MB; the limit is 0 MB"),
            "{e}"
        );
        // What is not asked for does not count.
        assert!(unzip_within(&z, &|n| n == "a", 1000).is_ok());
    }

    #[test]
    fn a_damaged_entry_is_refused() {
        let mut z = zip(&[("a", b"some text to deflate, some text to deflate".to_vec())]);
        // The first byte of the deflated data: after the 30-byte local
        // header and the one-byte name, and any extra field.
        let extra = u16::from_le_bytes([z[28], z[29]]) as usize;
        z[31 + extra] ^= 0x55;
        let e = unzip_within(&z, &|_| true, u64::MAX).unwrap_err();
        assert!(e.contains('a'), "{e}");
        assert!(unzip_within(b"not a zip at all", &|_| true, u64::MAX).is_err());
    }
}
