//! Files of fixed-size records after a header (binary STL's facets, binary
//! PLY's vertices and faces), written a piece at a time: each piece of
//! about [`PIECE`] bytes is made and written at its own offset, pieces side
//! by side on the cores, so a file of 20 M triangles is never held whole
//! (at most a piece per core is). The same records give the whole file's
//! bytes ([`Records::bytes`]), so a streamed file and the bytes of
//! [`super::MeshFormat::bytes`] are equal by construction.

use std::path::Path;

use rayon::prelude::*;

use crate::error::{Error, Result};

/// About the bytes of one piece.
pub const PIECE: usize = 1 << 20;

/// Fills record `index` into its bytes.
type Fill<'a> = Box<dyn Fn(usize, &mut [u8]) + Sync + 'a>;

/// A run of `count` records of `size` bytes each.
struct Run<'a> {
    count: usize,
    size: usize,
    fill: Fill<'a>,
}

/// A header and runs of records, one run after the other.
pub struct Records<'a> {
    header: Vec<u8>,
    runs: Vec<Run<'a>>,
}

impl<'a> Records<'a> {
    /// A file that starts with `header`.
    pub fn new(header: Vec<u8>) -> Self {
        Self {
            header,
            runs: Vec::new(),
        }
    }

    /// Adds `count` records of `size` bytes, record `i` made by `fill(i, out)`.
    pub fn run(
        mut self,
        count: usize,
        size: usize,
        fill: impl Fn(usize, &mut [u8]) + Sync + 'a,
    ) -> Self {
        self.runs.push(Run {
            count,
            size,
            fill: Box::new(fill),
        });
        self
    }

    /// The file's length in bytes.
    pub fn len(&self) -> usize {
        self.header.len() + self.runs.iter().map(|r| r.count * r.size).sum::<usize>()
    }

    /// Every piece: (offset in the file, run, first record, records).
    fn pieces(&self) -> Vec<(usize, usize, usize, usize)> {
        let mut out = Vec::new();
        let mut at = self.header.len();
        for (k, r) in self.runs.iter().enumerate() {
            let per = (PIECE / r.size.max(1)).max(1);
            for first in (0..r.count).step_by(per) {
                let n = per.min(r.count - first);
                out.push((at + first * r.size, k, first, n));
            }
            at += r.count * r.size;
        }
        out
    }

    /// Fills the `n` records of run `k` from `first` into `out`.
    fn fill(&self, k: usize, first: usize, out: &mut [u8]) {
        let r = &self.runs[k];
        for (i, rec) in out.chunks_exact_mut(r.size).enumerate() {
            (r.fill)(first + i, rec);
        }
    }

    /// The whole file's bytes.
    pub fn bytes(&self) -> Vec<u8> {
        let mut out = vec![0u8; self.len()];
        out[..self.header.len()].copy_from_slice(&self.header);
        let mut rest = &mut out[self.header.len()..];
        for (k, r) in self.runs.iter().enumerate() {
            let (mine, after) = rest.split_at_mut(r.count * r.size);
            let per = (PIECE / r.size.max(1)).max(1);
            mine.par_chunks_mut(per * r.size)
                .enumerate()
                .for_each(|(p, piece)| self.fill(k, p * per, piece));
            rest = after;
        }
        out
    }

    /// Writes the file into a new file at `path`, a piece at a time.
    ///
    /// # Errors
    /// File system errors.
    pub fn write_to(&self, path: &Path) -> Result<()> {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileExt;
            let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
            f.set_len(self.len() as u64)
                .map_err(|e| Error::io(path, e))?;
            f.write_all_at(&self.header, 0)
                .map_err(|e| Error::io(path, e))?;
            self.pieces()
                .into_par_iter()
                .try_for_each(|(at, k, first, n)| {
                    let mut piece = vec![0u8; n * self.runs[k].size];
                    self.fill(k, first, &mut piece);
                    f.write_all_at(&piece, at as u64)
                })
                .map_err(|e| Error::io(path, e))
        }
        #[cfg(not(unix))]
        {
            std::fs::write(path, self.bytes()).map_err(|e| Error::io(path, e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(n: usize) -> Records<'static> {
        Records::new(b"head".to_vec())
            .run(n, 50, |i, out| out.fill((i % 251) as u8))
            .run(n / 3 + 1, 13, |i, out| out.fill((i % 7) as u8 + 1))
    }

    /// Written in pieces, the file is the records' bytes, over several
    /// pieces and with a short last one.
    #[test]
    fn a_file_written_in_pieces_is_its_bytes() {
        let dir = tempfile::tempdir().unwrap();
        for n in [0, 1, 20_971, 100_003] {
            let r = sample(n);
            let path = dir.path().join(format!("{n}.bin"));
            r.write_to(&path).unwrap();
            let bytes = r.bytes();
            assert_eq!(bytes.len(), r.len());
            assert_eq!(std::fs::read(&path).unwrap(), bytes, "{n} records");
            if n > 0 {
                assert_eq!(bytes[4 + 50 * (n - 1)], ((n - 1) % 251) as u8);
            }
        }
    }
}
