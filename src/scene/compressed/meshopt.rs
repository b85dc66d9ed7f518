//! One `EXT_meshopt_compression` bufferView: its extension object checked as
//! the specification has it, then decoded by meshoptimizer (the `meshopt`
//! crate's bindings) into `count * byteStride` bytes.

use std::borrow::Cow;
use std::ffi::c_void;

use meshopt::ffi;
use serde_json::Value;

use super::{Decoded, slice};
use crate::error::{Error, GltfError, Result};

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Mode {
    Attributes,
    Triangles,
    Indices,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Attributes => "ATTRIBUTES",
            Mode::Triangles => "TRIANGLES",
            Mode::Indices => "INDICES",
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Filter {
    None,
    Octahedral,
    Quaternion,
    Exponential,
}

/// A compressed bufferView, checked: every stride, mode and filter is one
/// meshoptimizer's decoders take (they assert rather than refuse).
#[derive(Debug)]
pub(super) struct Stream {
    /// The bufferView's index.
    pub view: usize,
    buffer: usize,
    offset: usize,
    length: usize,
    stride: usize,
    count: usize,
    mode: Mode,
    filter: Filter,
}

fn bad(view: usize, problem: String) -> Error {
    Error::Gltf {
        file: None,
        error: GltfError::Meshopt { view, problem },
    }
}

/// Field `key` of `e` as a whole number; `None` when absent.
fn number(view: usize, e: &Value, key: &str) -> Result<Option<usize>> {
    match e.get(key) {
        None => Ok(None),
        Some(v) => v
            .as_u64()
            .and_then(|n| usize::try_from(n).ok())
            .map(Some)
            .ok_or_else(|| bad(view, format!("{key} is {v}, not a whole number"))),
    }
}

fn required(view: usize, e: &Value, key: &str) -> Result<usize> {
    number(view, e, key)?.ok_or_else(|| bad(view, format!("has no {key}")))
}

impl Stream {
    /// Reads bufferView `view` (`v`) and its extension object `e`, in a file
    /// of `buffers` buffers.
    ///
    /// # Errors
    /// A missing or malformed field, or a stride, mode or filter the
    /// specification does not allow.
    pub(super) fn read(view: usize, v: &Value, e: &Value, buffers: usize) -> Result<Stream> {
        let buffer = required(view, e, "buffer")?;
        if buffer >= buffers {
            return Err(bad(
                view,
                format!("buffer {buffer} is past the file's {buffers} buffers"),
            ));
        }
        let mode = match e.get("mode").and_then(Value::as_str) {
            Some("ATTRIBUTES") => Mode::Attributes,
            Some("TRIANGLES") => Mode::Triangles,
            Some("INDICES") => Mode::Indices,
            _ => {
                return Err(bad(
                    view,
                    format!(
                        "mode is {}, not ATTRIBUTES, TRIANGLES or INDICES",
                        e.get("mode").unwrap_or(&Value::Null)
                    ),
                ));
            }
        };
        let filter = match e.get("filter").map(|f| f.as_str()) {
            None | Some(Some("NONE")) => Filter::None,
            Some(Some("OCTAHEDRAL")) => Filter::Octahedral,
            Some(Some("QUATERNION")) => Filter::Quaternion,
            Some(Some("EXPONENTIAL")) => Filter::Exponential,
            Some(_) => {
                return Err(bad(
                    view,
                    format!(
                        "filter is {}, not NONE, OCTAHEDRAL, QUATERNION or EXPONENTIAL",
                        e["filter"]
                    ),
                ));
            }
        };
        let s = Stream {
            view,
            buffer,
            offset: number(view, e, "byteOffset")?.unwrap_or(0),
            length: required(view, e, "byteLength")?,
            stride: required(view, e, "byteStride")?,
            count: required(view, e, "count")?,
            mode,
            filter,
        };
        s.check()?;
        if let Some(own) = number(view, v, "byteStride")?
            && own != s.stride
        {
            return Err(bad(
                view,
                format!(
                    "byteStride {} differs from the bufferView's {own}",
                    s.stride
                ),
            ));
        }
        Ok(s)
    }

    /// The stride, count and filter suit the mode, as the specification says.
    fn check(&self) -> Result<()> {
        let Stream {
            view,
            stride,
            count,
            mode,
            filter,
            ..
        } = *self;
        let problem = match (mode, filter) {
            (Mode::Attributes, _) if stride == 0 || stride > 256 || !stride.is_multiple_of(4) => {
                format!("byteStride {stride} for ATTRIBUTES is not a multiple of 4 from 4 to 256")
            }
            (Mode::Triangles | Mode::Indices, _) if stride != 2 && stride != 4 => {
                format!("byteStride {stride} for {} is not 2 or 4", mode.name())
            }
            (Mode::Triangles, _) if !count.is_multiple_of(3) => {
                format!("count {count} for TRIANGLES is not a multiple of 3")
            }
            (Mode::Triangles | Mode::Indices, f) if f != Filter::None => {
                format!("a filter ({f:?}) is for mode ATTRIBUTES only")
            }
            (_, Filter::Octahedral) if stride != 4 && stride != 8 => {
                format!("byteStride {stride} for the OCTAHEDRAL filter is not 4 or 8")
            }
            (_, Filter::Quaternion) if stride != 8 => {
                format!("byteStride {stride} for the QUATERNION filter is not 8")
            }
            _ => return Ok(()),
        };
        Err(bad(view, problem))
    }

    /// Appends the decoded bytes, `count * byteStride` of them, to `out`
    /// (within its budget); their length.
    ///
    /// # Errors
    /// The compressed bytes past their buffer, the decoded size past the
    /// limit, or a stream meshoptimizer does not decode.
    pub(super) fn decode(&self, buffers: &[Cow<'_, [u8]>], out: &mut Decoded) -> Result<usize> {
        let size = self.count.checked_mul(self.stride);
        out.reserve(
            &format!("bufferView {} (EXT_meshopt_compression)", self.view),
            size,
        )?;
        let size = size.unwrap_or(0);
        let src = slice(buffers, self.buffer, self.offset, self.length).ok_or_else(|| {
            bad(
                self.view,
                format!(
                    "its {} bytes at offset {} are past the end of buffer {} ({} bytes)",
                    self.length,
                    self.offset,
                    self.buffer,
                    buffers[self.buffer].len()
                ),
            )
        })?;
        // Words, so that the 16- and 32-bit writes of the decoders and
        // filters are aligned.
        let mut words = vec![0u32; size.div_ceil(4)];
        if self.count > 0 {
            self.run(src, words.as_mut_ptr().cast())?;
        }
        out.bytes
            .extend(words.iter().flat_map(|w| w.to_ne_bytes()).take(size));
        Ok(size)
    }

    /// Decodes `src` into `dst`, which holds `count * stride` bytes.
    fn run(&self, src: &[u8], dst: *mut c_void) -> Result<()> {
        let (n, size) = (self.count, self.stride);
        let (s, len) = (src.as_ptr(), src.len());
        // SAFETY: `dst` holds `n * size` bytes, 4-byte aligned; `src` is
        // `len` bytes; `check` gave each decoder and filter a stride and
        // count it takes (meshoptimizer bounds its reads by `len`).
        let code = unsafe {
            match self.mode {
                Mode::Attributes => ffi::meshopt_decodeVertexBuffer(dst, n, size, s, len),
                Mode::Triangles => ffi::meshopt_decodeIndexBuffer(dst, n, size, s, len),
                Mode::Indices => ffi::meshopt_decodeIndexSequence(dst, n, size, s, len),
            }
        };
        if code != 0 {
            return Err(bad(
                self.view,
                format!("the stream does not decode (meshoptimizer returns {code})"),
            ));
        }
        // SAFETY: as above; the filters rewrite the `n * size` bytes in place.
        unsafe {
            match self.filter {
                Filter::None => {}
                Filter::Octahedral => ffi::meshopt_decodeFilterOct(dst, n, size),
                Filter::Quaternion => ffi::meshopt_decodeFilterQuat(dst, n, size),
                Filter::Exponential => ffi::meshopt_decodeFilterExp(dst, n, size),
            }
        }
        Ok(())
    }
}
