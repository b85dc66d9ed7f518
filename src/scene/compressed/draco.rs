//! One `KHR_draco_mesh_compression` primitive: its extension object checked,
//! its stream decoded by Draco (the C++ bridge) into its accessors' own
//! component types, and those accessors pointed at the decoded bytes.

use std::borrow::Cow;

use gltf::json::accessor::{ComponentType, GenericComponentType};
use gltf::json::validation::Checked;
use gltf::json::{Index, Root};
use serde_json::Value;

use super::{Decoded, slice};
use crate::error::{Error, GltfError, Result};
use crate::vdb::{DracoRequest, decode_draco};

/// A Draco-compressed primitive, as its JSON names it.
#[derive(Debug)]
pub(super) struct Primitive {
    mesh: usize,
    primitive: usize,
    /// The bufferView holding the Draco stream.
    view: usize,
    /// Each compressed attribute: its name, its Draco unique id and the
    /// primitive's accessor for it.
    attributes: Vec<(String, u32, usize)>,
    indices: Option<usize>,
    mode: u64,
}

impl Primitive {
    fn bad(&self, problem: String) -> Error {
        bad((self.mesh, self.primitive), problem)
    }

    /// Reads primitive `at` (mesh, primitive) and its extension object `e`,
    /// in a file of `views` bufferViews.
    ///
    /// # Errors
    /// A missing or malformed field, an attribute the primitive does not
    /// have, a bufferView past the file's.
    pub(super) fn read(
        at: (usize, usize),
        prim: &Value,
        e: &Value,
        views: usize,
    ) -> Result<Primitive> {
        let view = match e.get("bufferView").and_then(Value::as_u64) {
            Some(v) if v < views as u64 => v as usize,
            Some(v) => {
                return Err(bad(
                    at,
                    format!("bufferView {v} is past the file's {views} bufferViews"),
                ));
            }
            None => return Err(bad(at, "has no bufferView".into())),
        };
        let Some(ids) = e.get("attributes").and_then(Value::as_object) else {
            return Err(bad(at, "has no attributes object".into()));
        };
        let mut attributes = Vec::new();
        for (name, id) in ids {
            let Some(id) = id.as_u64().and_then(|i| u32::try_from(i).ok()) else {
                return Err(bad(
                    at,
                    format!("attribute {name}'s id is {id}, not a whole number"),
                ));
            };
            // Indices checked by `container::check_json`.
            let Some(acc) = prim["attributes"].get(name).and_then(Value::as_u64) else {
                return Err(bad(
                    at,
                    format!("attribute {name} is not one of the primitive's attributes"),
                ));
            };
            attributes.push((name.clone(), id, acc as usize));
        }
        if attributes.is_empty() {
            return Err(bad(at, "compresses no attributes".into()));
        }
        Ok(Primitive {
            mesh: at.0,
            primitive: at.1,
            view,
            attributes,
            indices: prim
                .get("indices")
                .and_then(Value::as_u64)
                .map(|i| i as usize),
            mode: prim.get("mode").and_then(Value::as_u64).unwrap_or(4),
        })
    }

    /// The bufferView of the stream.
    pub(super) fn view(&self) -> usize {
        self.view
    }

    /// The accessors the stream fills: its attributes' and the indices.
    pub(super) fn accessors(&self) -> impl Iterator<Item = usize> + '_ {
        self.attributes.iter().map(|a| a.2).chain(self.indices)
    }

    /// Decodes the stream into `out` and points the primitive's accessors
    /// at it in `root`. A primitive of points or lines is left as it is (the
    /// loader skips what is not triangles).
    ///
    /// # Errors
    /// Strips or fans, no indices, accessors that disagree, counts past the
    /// limits, a stream Draco does not decode or that does not match the
    /// accessors.
    pub(super) fn decode(
        &self,
        doc: &gltf::Gltf,
        root: &mut Root,
        buffers: &[Cow<'_, [u8]>],
        out: &mut Decoded,
    ) -> Result<()> {
        match self.mode {
            4 => {}
            5 | 6 => {
                return Err(self.bad(format!(
                    "mode {} (a strip or fan); Draco holds triangle lists",
                    self.mode
                )));
            }
            _ => return Ok(()),
        }
        let indices = self
            .indices
            .ok_or_else(|| self.bad("has no indices accessor".into()))?;
        let (points, faces, requests) = self.counts(doc, indices, out)?;
        let view = &root.buffer_views[self.view];
        let (buffer, offset, length) = (
            view.buffer.value(),
            view.byte_offset.map_or(0, |o| o.0 as usize),
            view.byte_length.0 as usize,
        );
        let src = if buffer == out.index {
            out.bytes.get(offset..offset.saturating_add(length))
        } else {
            slice(buffers, buffer, offset, length)
        }
        .ok_or_else(|| self.bad(format!("bufferView {} is past its buffer", self.view)))?;
        let decoded = decode_draco(src, points, faces, &requests).map_err(|e| {
            self.bad(format!(
                "bufferView {} does not decode: {}",
                self.view,
                e.what()
            ))
        })?;
        for ((name, _, acc), values) in self.attributes.iter().zip(&decoded.attributes) {
            if !out.accessors.insert(*acc) {
                return Err(self.bad(format!(
                    "accessor {acc} ({name}) is decoded by another Draco primitive too"
                )));
            }
            let v = push_view(root, out, &values.bytes);
            let a = &mut root.accessors[*acc];
            a.buffer_view = Some(v);
            a.byte_offset = None;
        }
        let bytes: Vec<u8> = decoded.faces.iter().flat_map(|i| i.to_le_bytes()).collect();
        let v = push_view(root, out, &bytes);
        if !out.accessors.insert(indices) {
            return Err(self.bad(format!(
                "indices accessor {indices} is decoded by another Draco primitive too"
            )));
        }
        let a = &mut root.accessors[indices];
        a.buffer_view = Some(v);
        a.byte_offset = None;
        a.component_type = Checked::Valid(GenericComponentType(ComponentType::U32));
        Ok(())
    }

    /// The point and triangle counts the accessors declare, each within the
    /// limits (taken from `out`'s budget), and what to ask Draco for.
    fn counts(
        &self,
        doc: &gltf::Gltf,
        indices: usize,
        out: &mut Decoded,
    ) -> Result<(u32, u32, Vec<DracoRequest>)> {
        let accessor = |i: usize| doc.accessors().nth(i).expect("checked accessor index");
        let (first, _, acc0) = &self.attributes[0];
        let points = accessor(*acc0).count();
        let mut bytes = Some(0usize);
        let mut requests = Vec::new();
        for (name, id, acc) in &self.attributes {
            let a = accessor(*acc);
            if a.count() != points {
                return Err(self.bad(format!(
                    "accessor {acc} ({name}) counts {}, accessor {acc0} ({first}) {points}",
                    a.count()
                )));
            }
            let components = a.dimensions().multiplicity();
            let element = components * a.data_type().size();
            bytes = bytes.and_then(|b| b.checked_add(points.checked_mul(element)?));
            requests.push(DracoRequest {
                unique_id: *id,
                component_type: a.data_type().as_gl_enum(),
                components: components as u32,
            });
        }
        let index_count = accessor(indices).count();
        if !index_count.is_multiple_of(3) {
            return Err(self.bad(format!(
                "indices accessor {indices} counts {index_count}, not a multiple of 3"
            )));
        }
        let faces = index_count / 3;
        crate::limits::check_count(
            faces,
            out.triangles,
            "triangles in Draco primitives (or more)",
            "TRIANGLES",
        )?;
        out.triangles -= faces;
        bytes = bytes.and_then(|b| b.checked_add(index_count.checked_mul(4)?));
        out.reserve(
            &format!(
                "mesh {} primitive {} (KHR_draco_mesh_compression)",
                self.mesh, self.primitive
            ),
            bytes,
        )?;
        let fits = |n: usize| u32::try_from(n).ok();
        match (fits(points), fits(faces)) {
            (Some(p), Some(f)) => Ok((p, f, requests)),
            _ => Err(self.bad(format!("{points} points and {faces} triangles"))),
        }
    }
}

fn bad((mesh, primitive): (usize, usize), problem: String) -> Error {
    Error::Gltf {
        file: None,
        error: GltfError::Draco {
            mesh,
            primitive,
            problem,
        },
    }
}

/// Appends `bytes` to the decoded buffer and a new bufferView of them to
/// `root`; its index.
fn push_view(root: &mut Root, out: &mut Decoded, bytes: &[u8]) -> Index<gltf::json::buffer::View> {
    let mut view = root.buffer_views[0].clone();
    view.buffer = Index::new(out.index as u32);
    view.byte_offset = Some(out.bytes.len().into());
    view.byte_length = bytes.len().into();
    view.byte_stride = None;
    view.target = None;
    view.name = None;
    view.extensions = None;
    view.extras = Default::default();
    out.bytes.extend_from_slice(bytes);
    out.align();
    root.buffer_views.push(view);
    Index::new((root.buffer_views.len() - 1) as u32)
}
