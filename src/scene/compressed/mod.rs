//! Compressed glTF geometry, decoded before the accessors are read:
//! `EXT_meshopt_compression` bufferViews (meshoptimizer's decoders, through
//! the `meshopt` crate) and `KHR_draco_mesh_compression` primitives (Google's
//! Draco, through the C++ bridge).
//!
//! Everything decoded goes into one new buffer appended to the file's, and
//! the JSON is rewritten to point at it: a meshopt bufferView becomes a plain
//! view of its decoded bytes, a Draco primitive's accessors become plain
//! accessors of new views (its indices 32-bit). The accessor reader then
//! checks every range, stride, index and float of the decoded data as it
//! does a plain file's. A meshopt fallback buffer (`fallback: true`) holds no
//! bytes: a view still pointing into it after decoding is refused as a view
//! past its buffer.
//!
//! Guarantees: every count and size in the extensions is checked before
//! anything is allocated or decoded (strides and modes as the specifications
//! allow them, each decoded view's `count * byteStride` and a Draco
//! primitive's points and triangles within what is left of the input limit,
//! `FUTURIST_MAX_INPUT_MB`, which the decoded data counts against apart from
//! the file; triangles within `FUTURIST_MAX_TRIANGLES`). A stream that does
//! not decode is refused with one line naming its bufferView (meshopt) or its
//! mesh, primitive and bufferView (Draco); Draco decodes inside a C++
//! `try`, so hostile bytes give an error, never an abort.
//!
//! Limits: meshopt's filters are the extension's three (OCTAHEDRAL,
//! QUATERNION, EXPONENTIAL); a Draco primitive must be indexed triangles;
//! morph targets of a Draco primitive are plain accessors, as the
//! specification has them, in Draco's decoded point order.

mod draco;
mod meshopt;

use std::borrow::Cow;
use std::collections::HashSet;

use serde_json::Value;

use crate::error::{Error, GltfError, Result};
use crate::limits::{self, Limits};

/// The extension names, as `extensionsRequired` has them.
pub(super) const MESHOPT: &str = "EXT_meshopt_compression";
pub(super) const DRACO: &str = "KHR_draco_mesh_compression";

/// What a file compresses, read from its JSON before the gltf crate sees it
/// (the crate keeps no extension objects).
#[derive(Default)]
pub(super) struct Plan {
    views: Vec<meshopt::Stream>,
    primitives: Vec<draco::Primitive>,
    fallbacks: Vec<usize>,
}

fn refuse(error: GltfError) -> Error {
    Error::Gltf { file: None, error }
}

/// The extension object `name` of `v`, if any.
fn extension<'v>(v: &'v Value, name: &str) -> Option<&'v Value> {
    v.get("extensions").and_then(|e| e.get(name))
}

/// Elements of the top-level array `name` (none when it is absent).
fn array<'v>(root: &'v Value, name: &str) -> &'v [Value] {
    root.get(name)
        .and_then(Value::as_array)
        .map_or(&[], Vec::as_slice)
}

impl Plan {
    /// Reads the compression extensions of a glTF JSON whose indices
    /// `container::check_json` has checked.
    ///
    /// # Errors
    /// An extension object that is malformed or points outside the file.
    pub(super) fn read(root: &Value) -> Result<Plan> {
        let buffers = array(root, "buffers");
        let views = array(root, "bufferViews");
        let fallbacks = buffers
            .iter()
            .enumerate()
            .filter(|(_, b)| extension(b, MESHOPT).is_some_and(|e| e["fallback"] == true))
            .map(|(i, _)| i)
            .collect();
        let mut streams = Vec::new();
        for (i, v) in views.iter().enumerate() {
            if let Some(e) = extension(v, MESHOPT) {
                streams.push(meshopt::Stream::read(i, v, e, buffers.len())?);
            }
        }
        let mut primitives = Vec::new();
        for (m, mesh) in array(root, "meshes").iter().enumerate() {
            let prims = mesh.get("primitives").and_then(Value::as_array);
            for (p, prim) in prims.into_iter().flatten().enumerate() {
                if let Some(e) = extension(prim, DRACO) {
                    primitives.push(draco::Primitive::read((m, p), prim, e, views.len())?);
                }
            }
        }
        Ok(Plan {
            views: streams,
            primitives,
            fallbacks,
        })
    }

    /// Gives each accessor of a Draco primitive that has no bufferView the
    /// primitive's stream as a stand-in, so that the gltf crate (which
    /// requires a bufferView or sparse values) validates the file before
    /// [`Plan::decode`] points them at their decoded data. A stand-in stays
    /// only on a primitive that is not triangles, which is never read.
    pub(super) fn prepare(&self, root: &mut gltf::json::Root) {
        for p in &self.primitives {
            for a in p.accessors() {
                let acc = &mut root.accessors[a];
                if acc.buffer_view.is_none() && acc.sparse.is_none() {
                    acc.buffer_view = Some(gltf::json::Index::new(p.view() as u32));
                }
            }
        }
    }

    /// Whether buffer `index` is a meshopt fallback: it holds no bytes to read.
    pub(super) fn is_fallback(&self, index: usize) -> bool {
        // In increasing order, as `read` found them.
        self.fallbacks.binary_search(&index).is_ok()
    }

    /// Decodes everything compressed into a new buffer appended to
    /// `buffers`, and returns the document rewritten to read it; `None` when
    /// nothing is compressed.
    ///
    /// # Errors
    /// A stream that does not decode, or decodes past a limit.
    pub(super) fn decode(
        &self,
        doc: &gltf::Gltf,
        buffers: &mut Vec<Cow<'_, [u8]>>,
        limits: &Limits,
    ) -> Result<Option<gltf::Gltf>> {
        if self.views.is_empty() && self.primitives.is_empty() {
            return Ok(None);
        }
        let mut root = doc.document.clone().into_json();
        let mut out = Decoded {
            index: buffers.len(),
            bytes: Vec::new(),
            budget: limits.input_bytes,
            mb: limits.input_bytes >> 20,
            triangles: limits.triangles,
            accessors: HashSet::new(),
        };
        for s in &self.views {
            let offset = out.bytes.len();
            let length = s.decode(buffers, &mut out)?;
            let view = &mut root.buffer_views[s.view];
            view.buffer = gltf::json::Index::new(out.index as u32);
            view.byte_offset = Some(offset.into());
            view.byte_length = length.into();
            out.align();
        }
        for p in &self.primitives {
            p.decode(doc, &mut root, buffers, &mut out)?;
        }
        let mut synthetic = root.buffers[0].clone();
        synthetic.byte_length = out.bytes.len().into();
        synthetic.uri = None;
        synthetic.name = None;
        synthetic.extensions = None;
        synthetic.extras = Default::default();
        root.buffers.push(synthetic);
        buffers.push(Cow::Owned(out.bytes));
        let document = gltf::Document::from_json(root)
            .map_err(|e| refuse(GltfError::Other(format!("after decoding: {e}"))))?;
        Ok(Some(gltf::Gltf {
            document,
            blob: None,
        }))
    }
}

/// The buffer being filled with decoded data, and what may still go in it.
struct Decoded {
    /// Its index among the file's buffers (the first after them).
    index: usize,
    bytes: Vec<u8>,
    /// Bytes it may still take.
    budget: u64,
    /// The input limit in MB, for the refusal.
    mb: u64,
    /// Triangles it may still take.
    triangles: usize,
    /// Accessors a Draco primitive has pointed at it.
    accessors: HashSet<usize>,
}

impl Decoded {
    /// Takes `bytes` from the budget, or refuses `what` past it.
    fn reserve(&mut self, what: &str, bytes: Option<usize>) -> Result<()> {
        match bytes {
            Some(n) if (n as u64) <= self.budget => {
                self.budget -= n as u64;
                Ok(())
            }
            _ => Err(limits::exceeded(
                &format!("{what} takes the decoded geometry past {} MB", self.mb),
                format!("{} MB", self.mb),
                "INPUT_MB",
            )),
        }
    }

    /// Pads to a multiple of 4 bytes, so that every view starts aligned.
    fn align(&mut self) {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
    }
}

/// The `length` bytes at `offset` of buffer `buffer`, or `None` past its end.
fn slice<'b>(
    buffers: &'b [Cow<'_, [u8]>],
    buffer: usize,
    offset: usize,
    length: usize,
) -> Option<&'b [u8]> {
    let b = buffers.get(buffer)?;
    b.get(offset..offset.checked_add(length)?)
}
