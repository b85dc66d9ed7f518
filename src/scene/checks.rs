//! The rules of glTF 2.0 that the Khronos glTF-Validator reports as errors
//! and that the loader's other checks (`container`, the accessor reader)
//! leave open, and [`HARMLESS`]: the validator's errors that cannot change
//! the geometry or the motion futurist reads, which it may read through.
//!
//! `check` runs after the scene was read, so a file the loader already
//! refuses keeps its error; it reads the JSON and every accessor's bytes
//! again (bounded: an accessor's bytes are checked to lie in its bufferView
//! before any is read, and one without a bufferView is at most
//! `MAX_ZERO_ELEMENTS` zeros). Each refusal names the field as
//! a JSON path. `prepare` gives the gltf crate a file it would otherwise
//! refuse although glTF allows it (a channel without a target node, a
//! primitive without POSITION, an accessor of zeros without a bufferView).

use std::collections::HashSet;

use base64::Engine as _;
use serde_json::{Value, json};

use crate::error::{Error, GltfError, Result};

/// Where a [`HARMLESS`] code is harmless.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Where {
    /// Wherever the validator reports it.
    Anywhere,
    /// Under `materials`, `textures`, `images`, `samplers` or `cameras`,
    /// which futurist never reads.
    Unread,
}

/// Top-level arrays futurist never reads.
const UNREAD: [&str; 5] = [
    "/materials",
    "/textures",
    "/images",
    "/samplers",
    "/cameras",
];

/// The validator's error codes that cannot change what futurist makes, where
/// they are harmless, and why. Every other error is refused.
pub const HARMLESS: &[(&str, Where, &str)] = &[
    (
        "GLB_CHUNK_LENGTH_UNALIGNED",
        Where::Anywhere,
        "a chunk not padded to 4 bytes: futurist copies each value byte by byte from its chunk, so the values are the same (read with a warning)",
    ),
    (
        "ACCESSOR_VECTOR3_NON_UNIT",
        Where::Anywhere,
        "a NORMAL or TANGENT that is not of unit length: futurist builds its surfaces from POSITION and never reads normals or tangents",
    ),
    (
        "ACCESSOR_INVALID_SIGN",
        Where::Anywhere,
        "a TANGENT's w that is not 1 or -1: tangents are never read",
    ),
    (
        "ACCESSOR_NON_CLAMPED",
        Where::Anywhere,
        "a COLOR value outside [0, 1]: vertex colours are never read",
    ),
    (
        "BUFFER_VIEW_TARGET_OVERRIDE",
        Where::Anywhere,
        "a bufferView's target (a GPU upload hint) that disagrees with its use: futurist reads views through their accessors only",
    ),
    (
        "BUFFER_DATA_URI_MIME_TYPE_INVALID",
        Where::Anywhere,
        "a data: URI's media type other than application/octet-stream or application/gltf-buffer: the base64 decodes to the same bytes",
    ),
    (
        "MESH_PRIMITIVE_TOO_FEW_TEXCOORDS",
        Where::Anywhere,
        "a material's texture naming a TEXCOORD set the primitive lacks: materials and texture coordinates are never read",
    ),
    (
        "IMAGE_DATA_INVALID",
        Where::Anywhere,
        "an image that does not decode: images are never read",
    ),
    (
        "IMAGE_MIME_TYPE_INVALID",
        Where::Anywhere,
        "an image's declared type: images are never read",
    ),
    (
        "IMAGE_UNEXPECTED_EOS",
        Where::Anywhere,
        "a truncated image: images are never read",
    ),
    (
        "IMAGE_BUFFER_VIEW_WITH_BYTESTRIDE",
        Where::Anywhere,
        "an image's bufferView with a stride: images are never read",
    ),
    (
        "TEXTURE_INVALID_IMAGE_MIME_TYPE",
        Where::Anywhere,
        "a texture's image of a type textures cannot use: textures are never read",
    ),
    (
        "CAMERA_XMAG_YMAG_ZERO",
        Where::Anywhere,
        "a degenerate orthographic camera: cameras are never read",
    ),
    (
        "CAMERA_ZFAR_LEQUAL_ZNEAR",
        Where::Anywhere,
        "a camera's clip range: cameras are never read",
    ),
    (
        "VALUE_NOT_IN_RANGE",
        Where::Unread,
        "a material factor or camera value out of range: never read",
    ),
    (
        "TYPE_MISMATCH",
        Where::Unread,
        "a material, texture, image, sampler or camera field of the wrong type: never read",
    ),
    (
        "ARRAY_LENGTH_NOT_IN_LIST",
        Where::Unread,
        "a material factor array of the wrong length: never read",
    ),
    (
        "UNSATISFIED_DEPENDENCY",
        Where::Unread,
        "an image's bufferView without its mimeType: never read",
    ),
    (
        "ONE_OF_MISMATCH",
        Where::Unread,
        "an image with both a uri and a bufferView: never read",
    ),
    (
        "IO_ERROR",
        Where::Unread,
        "an external image that could not be fetched: images are never read",
    ),
];

/// Whether the validator's error `code` at JSON `pointer` is [`HARMLESS`].
#[must_use]
pub fn harmless(code: &str, pointer: &str) -> bool {
    HARMLESS.iter().any(|&(c, at, _)| {
        c == code
            && match at {
                Where::Anywhere => true,
                Where::Unread => UNREAD
                    .iter()
                    .any(|u| pointer == *u || pointer.starts_with(&format!("{u}/"))),
            }
    })
}

fn fail(path: impl Into<String>, rule: impl Into<String>) -> Error {
    Error::Gltf {
        file: None,
        error: GltfError::Spec {
            path: path.into(),
            rule: rule.into(),
        },
    }
}

fn arr<'v>(v: &'v Value, key: &str) -> &'v [Value] {
    v.get(key)
        .and_then(Value::as_array)
        .map_or(&[], Vec::as_slice)
}

fn ix(v: &Value, key: &str) -> Option<usize> {
    v.get(key).and_then(Value::as_u64).map(|i| i as usize)
}

/// A copy of the JSON the gltf crate can take, when the file needs one:
/// channels without a target node are dropped (glTF says to ignore them),
/// primitives without POSITION are dropped (glTF allows them; they have no
/// surface), and an accessor with neither bufferView nor sparse (all zeros)
/// gets a sparse substitution of one zero element, the same values.
#[must_use]
pub(super) fn prepare(root: &Value) -> Option<Value> {
    let no_node = |c: &Value| c.get("target").is_some_and(|t| t.get("node").is_none());
    let no_pos = |p: &Value| {
        p.get("attributes")
            .is_some_and(|a| a.get("POSITION").is_none())
    };
    // Accessors of Draco primitives have no bufferView: their decoder fills them.
    let draco = draco_accessors(root);
    let zeros: Vec<usize> = arr(root, "accessors")
        .iter()
        .enumerate()
        .filter(|(i, a)| {
            a.get("bufferView").is_none() && a.get("sparse").is_none() && !draco.contains(i)
        })
        .map(|(i, _)| i)
        .collect();
    let anims = arr(root, "animations")
        .iter()
        .any(|a| arr(a, "channels").iter().any(no_node));
    let prims = arr(root, "meshes")
        .iter()
        .any(|m| arr(m, "primitives").iter().any(no_pos));
    let empty = !zeros.is_empty();
    if !(anims || prims || empty) {
        return None;
    }
    let mut v = root.clone();
    for a in v
        .get_mut("animations")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
    {
        if let Some(ch) = a.get_mut("channels").and_then(Value::as_array_mut) {
            ch.retain(|c| !no_node(c));
        }
    }
    for m in v
        .get_mut("meshes")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
    {
        if let Some(p) = m.get_mut("primitives").and_then(Value::as_array_mut) {
            p.retain(|p| !no_pos(p));
        }
    }
    if empty {
        // 64 zero bytes: one element of any accessor (a MAT4 of floats).
        let b64 = base64::engine::general_purpose::STANDARD.encode([0u8; 64]);
        let buffer = push(
            &mut v,
            "buffers",
            json!({"byteLength": 64, "uri": format!("data:application/octet-stream;base64,{b64}")}),
        );
        let view = push(
            &mut v,
            "bufferViews",
            json!({"buffer": buffer, "byteLength": 64}),
        );
        let sparse = json!({"count": 1, "indices": {"bufferView": view, "componentType": 5121}, "values": {"bufferView": view}});
        for (i, a) in v
            .get_mut("accessors")
            .and_then(Value::as_array_mut)
            .into_iter()
            .flatten()
            .enumerate()
        {
            if zeros.contains(&i) && a.is_object() {
                a["sparse"] = sparse.clone();
            }
        }
    }
    Some(v)
}

/// The accessors that primitives compressed by `KHR_draco_mesh_compression`
/// name (attributes and indices).
fn draco_accessors(root: &Value) -> Vec<usize> {
    let mut out = Vec::new();
    for m in arr(root, "meshes") {
        for p in arr(m, "primitives") {
            if p.pointer("/extensions/KHR_draco_mesh_compression")
                .is_none()
            {
                continue;
            }
            let attributes = p.get("attributes").and_then(Value::as_object);
            out.extend(
                attributes
                    .into_iter()
                    .flatten()
                    .filter_map(|(_, a)| a.as_u64()),
            );
            out.extend(p.get("indices").and_then(Value::as_u64));
        }
    }
    out.into_iter().map(|i| i as usize).collect()
}

/// Appends `item` to the top-level array `name` (made if missing); its index.
fn push(v: &mut Value, name: &str, item: Value) -> usize {
    let a = &mut v[name];
    if !a.is_array() {
        *a = json!([]);
    }
    let a = a.as_array_mut().expect("an array");
    a.push(item);
    a.len() - 1
}

/// Checks the rules below on a file the loader has read; `buffers` are its
/// buffers' bytes, in order.
///
/// # Errors
/// The first rule broken, naming its field.
pub(super) fn check(root: &Value, buffers: &[&[u8]]) -> Result<()> {
    let c = Ctx::new(root, buffers);
    c.asset()?;
    c.extensions()?;
    c.buffers()?;
    c.views()?;
    for (i, a) in c.accessors.iter().enumerate() {
        c.accessor(i, a)?;
    }
    c.nodes()?;
    c.scenes()?;
    for (m, mesh) in arr(root, "meshes").iter().enumerate() {
        c.mesh(m, mesh)?;
    }
    c.vertex_strides()?;
    c.skins()?;
    for (a, anim) in arr(root, "animations").iter().enumerate() {
        c.animation(a, anim)?;
    }
    Ok(())
}

/// An accessor's layout, from its JSON.
#[derive(Clone, Copy)]
struct Layout {
    count: usize,
    ctype: u64,
    comps: usize,
    normalized: bool,
}

fn comps(t: &str) -> Option<usize> {
    Some(match t {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" | "MAT2" => 4,
        "MAT3" => 9,
        "MAT4" => 16,
        _ => return None,
    })
}

fn csize(ctype: u64) -> usize {
    match ctype {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        _ => 4,
    }
}

fn component(ctype: u64, b: &[u8]) -> f64 {
    match ctype {
        5120 => f64::from(b[0] as i8),
        5121 => f64::from(b[0]),
        5122 => f64::from(i16::from_le_bytes([b[0], b[1]])),
        5123 => f64::from(u16::from_le_bytes([b[0], b[1]])),
        5125 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        _ => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
    }
}

/// A raw component as glTF means it: normalised integers in [0, 1] or [-1, 1].
fn unit(l: Layout, v: f64) -> f64 {
    if !l.normalized {
        return v;
    }
    match l.ctype {
        5120 => (v / 127.0).max(-1.0),
        5121 => v / 255.0,
        5122 => (v / 32767.0).max(-1.0),
        5123 => v / 65535.0,
        _ => v,
    }
}

struct Ctx<'a> {
    root: &'a Value,
    buffers: &'a [&'a [u8]],
    accessors: &'a [Value],
    views: &'a [Value],
    nodes: &'a [Value],
    quantized: bool,
    parents: Vec<Option<usize>>,
    /// Accessors whose bytes a compression extension gives (Draco
    /// primitives, meshopt bufferViews): their decoders check them, the
    /// data rules here skip them.
    decoded: HashSet<usize>,
}

impl<'a> Ctx<'a> {
    fn new(root: &'a Value, buffers: &'a [&'a [u8]]) -> Self {
        let nodes = arr(root, "nodes");
        let mut parents = vec![None; nodes.len()];
        for (i, n) in nodes.iter().enumerate() {
            for c in arr(n, "children").iter().filter_map(Value::as_u64) {
                if let Some(p) = parents.get_mut(c as usize) {
                    *p = Some(i);
                }
            }
        }
        Ctx {
            root,
            buffers,
            accessors: arr(root, "accessors"),
            views: arr(root, "bufferViews"),
            nodes,
            quantized: arr(root, "extensionsUsed")
                .iter()
                .any(|e| e == "KHR_mesh_quantization"),
            parents,
            decoded: decoded(root),
        }
    }

    fn asset(&self) -> Result<()> {
        let Some(asset) = self.root.get("asset").filter(|a| a.is_object()) else {
            return Err(fail(
                "asset",
                "missing: every glTF file has an asset object with its version",
            ));
        };
        let version = |key: &str| -> Result<Option<(u64, u64)>> {
            let Some(v) = asset.get(key) else {
                return Ok(None);
            };
            let parsed = v.as_str().and_then(|s| {
                let (a, b) = s.split_once('.')?;
                let num = |x: &str| {
                    (!x.is_empty() && x.bytes().all(|c| c.is_ascii_digit()))
                        .then(|| x.parse().ok())
                        .flatten()
                };
                Some((num(a)?, num(b)?))
            });
            parsed.map(Some).ok_or_else(|| {
                fail(
                    format!("asset.{key}"),
                    format!("is {v}, not a version of the form MAJOR.MINOR"),
                )
            })
        };
        let Some(v) = version("version")? else {
            return Err(fail(
                "asset.version",
                "missing: glTF files say their version",
            ));
        };
        if v.0 != 2 {
            return Err(fail(
                "asset.version",
                format!("is {}.{}; futurist reads glTF 2.x", v.0, v.1),
            ));
        }
        if let Some(min) = version("minVersion")?
            && min > v
        {
            return Err(fail(
                "asset.minVersion",
                format!("{}.{} is above the version, {}.{}", min.0, min.1, v.0, v.1),
            ));
        }
        Ok(())
    }

    fn extensions(&self) -> Result<()> {
        let used = self.names("extensionsUsed")?;
        for (k, e) in self.names("extensionsRequired")?.iter().enumerate() {
            if !used.contains(e) {
                return Err(fail(
                    format!("extensionsRequired[{k}]"),
                    format!("{e} is not in extensionsUsed"),
                ));
            }
        }
        undeclared(self.root, &used, &mut String::new())
    }

    /// The strings of a top-level array of extension names, without repeats.
    fn names(&self, key: &str) -> Result<Vec<&'a str>> {
        let mut out = Vec::new();
        for (k, e) in arr(self.root, key).iter().enumerate() {
            let Some(s) = e.as_str() else {
                return Err(fail(
                    format!("{key}[{k}]"),
                    format!("is {e}, not an extension name"),
                ));
            };
            if out.contains(&s) {
                return Err(fail(format!("{key}[{k}]"), format!("{s} is listed twice")));
            }
            out.push(s);
        }
        Ok(out)
    }

    fn buffers(&self) -> Result<()> {
        for (b, buf) in arr(self.root, "buffers").iter().enumerate() {
            match buf.get("byteLength").and_then(Value::as_u64) {
                Some(n) if n >= 1 => {}
                Some(_) => {
                    return Err(fail(
                        format!("buffers[{b}].byteLength"),
                        "is 0; a buffer holds at least one byte",
                    ));
                }
                None => {
                    return Err(fail(
                        format!("buffers[{b}].byteLength"),
                        "missing: every buffer declares its length",
                    ));
                }
            }
        }
        Ok(())
    }

    /// A buffer's declared length (checked by [`Self::buffers`]).
    fn declared(&self, b: usize) -> u64 {
        arr(self.root, "buffers")
            .get(b)
            .and_then(|x| x.get("byteLength"))
            .and_then(Value::as_u64)
            .unwrap_or(0)
    }

    fn views(&self) -> Result<()> {
        for (i, v) in self.views.iter().enumerate() {
            let at = |k: &str| format!("bufferViews[{i}].{k}");
            let len = v.get("byteLength").and_then(Value::as_u64).unwrap_or(0);
            if len == 0 {
                return Err(fail(
                    at("byteLength"),
                    "is 0; a bufferView holds at least one byte",
                ));
            }
            if let Some(s) = v.get("byteStride").and_then(Value::as_u64)
                && (!(4..=252).contains(&s) || s % 4 != 0)
            {
                return Err(fail(
                    at("byteStride"),
                    format!("is {}, not a multiple of 4 from 4 to 252", v["byteStride"]),
                ));
            }
            let end = ix(v, "byteOffset").unwrap_or(0) as u64 + len;
            let b = ix(v, "buffer").unwrap_or(0);
            if end > self.declared(b) {
                return Err(fail(
                    at("byteLength"),
                    format!(
                        "the view ends at byte {end}, past buffer {b}'s declared {} bytes",
                        self.declared(b)
                    ),
                ));
            }
        }
        Ok(())
    }

    fn layout(&self, a: usize) -> Option<Layout> {
        let acc = self.accessors.get(a)?;
        Some(Layout {
            count: ix(acc, "count")?,
            ctype: acc.get("componentType")?.as_u64()?,
            comps: comps(acc.get("type")?.as_str()?)?,
            normalized: acc
                .get("normalized")
                .and_then(Value::as_bool)
                .unwrap_or(false),
        })
    }

    /// Whether accessor `a`'s bufferView has a byteStride.
    fn strided(&self, a: usize) -> bool {
        self.accessors
            .get(a)
            .and_then(|x| ix(x, "bufferView"))
            .and_then(|v| self.views.get(v))
            .is_some_and(|v| v.get("byteStride").is_some())
    }
}

/// Accessors whose bytes come from a compression extension: those of a
/// primitive with `KHR_draco_mesh_compression`, and those on a bufferView
/// with `EXT_meshopt_compression` or `KHR_meshopt_compression`.
fn decoded(root: &Value) -> HashSet<usize> {
    let mut out = HashSet::new();
    for prim in arr(root, "meshes")
        .iter()
        .flat_map(|m| arr(m, "primitives"))
    {
        if prim
            .pointer("/extensions/KHR_draco_mesh_compression")
            .is_some()
        {
            let attrs = prim["attributes"].as_object().into_iter().flatten();
            out.extend(attrs.filter_map(|(_, a)| a.as_u64()).map(|a| a as usize));
            out.extend(ix(prim, "indices"));
        }
    }
    let views = arr(root, "bufferViews");
    let meshopt = |v: &Value| {
        ["EXT_meshopt_compression", "KHR_meshopt_compression"]
            .iter()
            .any(|e| v.get("extensions").and_then(|x| x.get(e)).is_some())
    };
    for (a, acc) in arr(root, "accessors").iter().enumerate() {
        if ix(acc, "bufferView")
            .and_then(|v| views.get(v))
            .is_some_and(meshopt)
        {
            out.insert(a);
        }
    }
    out
}

/// Refuses an `extensions` object that is not an object or names an
/// extension `used` does not declare, anywhere outside `extras`.
fn undeclared(v: &Value, used: &[&str], path: &mut String) -> Result<()> {
    let len = path.len();
    match v {
        Value::Object(o) => {
            for (k, e) in o {
                if k == "extras" {
                    continue;
                }
                path.push_str(&format!("{}{k}", if len == 0 { "" } else { "." }));
                if k == "extensions" {
                    let Some(exts) = e.as_object() else {
                        return Err(fail(path.clone(), format!("is {e}, not an object")));
                    };
                    if let Some(name) = exts.keys().find(|n| !used.contains(&n.as_str())) {
                        return Err(fail(
                            path.clone(),
                            format!("{name} is not declared in extensionsUsed"),
                        ));
                    }
                }
                undeclared(e, used, path)?;
                path.truncate(len);
            }
        }
        Value::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                path.push_str(&format!("[{i}]"));
                undeclared(e, used, path)?;
                path.truncate(len);
            }
        }
        _ => {}
    }
    Ok(())
}

/// The bytes an accessor's elements come from: its view's slice, where its
/// first element starts in it, and the stride.
struct Source<'b> {
    bytes: &'b [u8],
    start: usize,
    stride: usize,
}

impl Ctx<'_> {
    /// The bytes of bufferView `v`, offset `offset` into it, for `count`
    /// elements of `elem` bytes; checked to lie in the view and its buffer.
    fn source(
        &self,
        what: &str,
        v: usize,
        offset: usize,
        count: usize,
        elem: usize,
    ) -> Result<Source<'_>> {
        let view = self
            .views
            .get(v)
            .ok_or_else(|| fail(what, format!("bufferView {v} does not exist")))?;
        let start = ix(view, "byteOffset").unwrap_or(0);
        let len = ix(view, "byteLength").unwrap_or(0);
        let bytes = self
            .buffers
            .get(ix(view, "buffer").unwrap_or(0))
            .and_then(|b| b.get(start..start.checked_add(len)?))
            .ok_or_else(|| fail(format!("bufferViews[{v}]"), "runs past its buffer"))?;
        let stride = ix(view, "byteStride").unwrap_or(elem);
        let need = count
            .saturating_sub(1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(offset)?.checked_add(elem));
        if count > 0 && need.is_none_or(|n| n > len) {
            return Err(fail(
                what,
                format!(
                    "{count} elements of {elem} bytes at offset {offset} (stride {stride}) run past bufferView {v} ({len} bytes)"
                ),
            ));
        }
        Ok(Source {
            bytes,
            start: offset,
            stride,
        })
    }

    /// A sparse accessor's substitutions: strictly increasing indices below
    /// the accessor's count, each with its element.
    fn sparse(&self, a: usize, l: Layout) -> Result<Vec<(usize, Vec<f64>)>> {
        let Some(sp) = self.accessors[a].get("sparse") else {
            return Ok(Vec::new());
        };
        let at = format!("accessors[{a}].sparse");
        let n = ix(sp, "count").unwrap_or(0);
        if n == 0 || n > l.count {
            return Err(fail(
                format!("{at}.count"),
                format!(
                    "is {n}; a sparse accessor substitutes from 1 to its {} elements",
                    l.count
                ),
            ));
        }
        let (ind, val) = (&sp["indices"], &sp["values"]);
        let it = ind
            .get("componentType")
            .and_then(Value::as_u64)
            .unwrap_or(0);
        if ![5121, 5123, 5125].contains(&it) {
            return Err(fail(
                format!("{at}.indices.componentType"),
                format!("is {it}; sparse indices are unsigned bytes, shorts or ints"),
            ));
        }
        for (part, v) in [("indices", ind), ("values", val)] {
            if ix(v, "bufferView")
                .and_then(|v| self.views.get(v))
                .is_some_and(|v| v.get("byteStride").is_some())
            {
                return Err(fail(
                    format!("{at}.{part}.bufferView"),
                    "has a byteStride; sparse data is tightly packed",
                ));
            }
        }
        let is = self.source(
            &format!("{at}.indices"),
            ix(ind, "bufferView").unwrap_or(usize::MAX),
            ix(ind, "byteOffset").unwrap_or(0),
            n,
            csize(it),
        )?;
        let elem = csize(l.ctype) * l.comps;
        let vs = self.source(
            &format!("{at}.values"),
            ix(val, "bufferView").unwrap_or(usize::MAX),
            ix(val, "byteOffset").unwrap_or(0),
            n,
            elem,
        )?;
        let mut out: Vec<(usize, Vec<f64>)> = Vec::with_capacity(n);
        for k in 0..n {
            let i = component(it, &is.bytes[is.start + k * csize(it)..]) as usize;
            if i >= l.count || out.last().is_some_and(|p| p.0 >= i) {
                return Err(fail(
                    format!("{at}.indices"),
                    format!(
                        "index {k} is {i}: sparse indices increase strictly and stay below the accessor's {} elements",
                        l.count
                    ),
                ));
            }
            let base = vs.start + k * elem;
            out.push((
                i,
                (0..l.comps)
                    .map(|c| component(l.ctype, &vs.bytes[base + c * csize(l.ctype)..]))
                    .collect(),
            ));
        }
        Ok(out)
    }

    /// Calls `f(element, components)` for every element of accessor `a`
    /// (raw components, sparse substitutions applied).
    fn each(&self, a: usize, f: &mut dyn FnMut(usize, &[f64]) -> Result<()>) -> Result<()> {
        let Some(l) = self.layout(a) else {
            return Ok(());
        };
        if l.comps > 4 && l.comps != 16 && csize(l.ctype) < 4 || self.decoded.contains(&a) {
            // MAT2/MAT3 of bytes or shorts (padded columns futurist never
            // reads), or bytes a decoder gives.
            return Ok(());
        }
        let acc = &self.accessors[a];
        let what = format!("accessors[{a}]");
        let cs = csize(l.ctype);
        let dense = match ix(acc, "bufferView") {
            Some(v) => Some(self.source(
                &what,
                v,
                ix(acc, "byteOffset").unwrap_or(0),
                l.count,
                cs * l.comps,
            )?),
            None if l.count > super::gltf::MAX_ZERO_ELEMENTS => {
                return Err(fail(
                    what,
                    format!(
                        "has no bufferView and declares {} elements of zeros; futurist fills at most {}",
                        l.count,
                        super::gltf::MAX_ZERO_ELEMENTS
                    ),
                ));
            }
            None => None,
        };
        let sparse = self.sparse(a, l)?;
        let (mut next, mut buf) = (0, [0f64; 16]);
        for e in 0..l.count {
            if let Some((_, v)) = sparse.get(next).filter(|s| s.0 == e) {
                buf[..l.comps].copy_from_slice(v);
                next += 1;
            } else if let Some(s) = &dense {
                let base = s.start + e * s.stride;
                for (c, x) in buf[..l.comps].iter_mut().enumerate() {
                    *x = component(l.ctype, &s.bytes[base + c * cs..]);
                }
            } else {
                buf = [0.0; 16];
            }
            f(e, &buf[..l.comps])?;
        }
        Ok(())
    }

    fn accessor(&self, a: usize, acc: &Value) -> Result<()> {
        let Some(l) = self.layout(a) else {
            return Ok(());
        };
        let at = |k: &str| format!("accessors[{a}].{k}");
        if l.count == 0 {
            return Err(fail(
                at("count"),
                "is 0; an accessor has at least one element",
            ));
        }
        if acc.get("byteOffset").is_some() && acc.get("bufferView").is_none() {
            return Err(fail(at("byteOffset"), "is given without a bufferView"));
        }
        if l.normalized && !(5120..=5123).contains(&l.ctype) {
            return Err(fail(
                at("normalized"),
                "is true, but only byte and short components can be normalised",
            ));
        }
        let offset = ix(acc, "byteOffset").unwrap_or(0);
        let view_offset = ix(acc, "bufferView")
            .and_then(|v| self.views.get(v))
            .and_then(|v| ix(v, "byteOffset"))
            .unwrap_or(0);
        if !offset.is_multiple_of(csize(l.ctype))
            || !(view_offset + offset).is_multiple_of(csize(l.ctype))
        {
            return Err(fail(
                at("byteOffset"),
                format!(
                    "the accessor starts at byte {} of its buffer, not a multiple of its {}-byte components",
                    view_offset + offset,
                    csize(l.ctype)
                ),
            ));
        }
        let bound = |k: &str| -> Result<Option<Vec<f64>>> {
            let Some(v) = acc.get(k) else { return Ok(None) };
            let b: Option<Vec<f64>> = v
                .as_array()
                .and_then(|x| x.iter().map(Value::as_f64).collect());
            match b {
                Some(b) if b.len() == l.comps => Ok(Some(b)),
                _ => Err(fail(at(k), format!("is {v}, not {} numbers", l.comps))),
            }
        };
        let (min, max) = (bound("min")?, bound("max")?);
        if min.is_some() != max.is_some() {
            return Err(fail(
                at(if min.is_some() { "max" } else { "min" }),
                "missing: min and max come together",
            ));
        }
        self.data(a, l, min.zip(max))
    }

    /// An accessor's values: finite, and matching its min and max.
    fn data(&self, a: usize, l: Layout, bounds: Option<(Vec<f64>, Vec<f64>)>) -> Result<()> {
        let float = l.ctype == 5126;
        let (mut lo, mut hi) = (
            vec![f64::INFINITY; l.comps],
            vec![f64::NEG_INFINITY; l.comps],
        );
        self.each(a, &mut |e, v| {
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(fail(
                    format!("accessors[{a}]"),
                    format!("element {e} is not finite ({x})"),
                ));
            }
            for (c, &x) in v.iter().enumerate() {
                lo[c] = lo[c].min(x);
                hi[c] = hi[c].max(x);
            }
            Ok(())
        })?;
        let Some((min, max)) = bounds else {
            return Ok(());
        };
        let same = |a: f64, b: f64| if float { a as f32 == b as f32 } else { a == b };
        for c in 0..l.comps.min(lo.len()) {
            if lo[c].is_finite() && !same(min[c], lo[c]) {
                return Err(fail(
                    format!("accessors[{a}].min[{c}]"),
                    format!("declares {}, but the smallest value is {}", min[c], lo[c]),
                ));
            }
            if hi[c].is_finite() && !same(max[c], hi[c]) {
                return Err(fail(
                    format!("accessors[{a}].max[{c}]"),
                    format!("declares {}, but the largest value is {}", max[c], hi[c]),
                ));
            }
        }
        Ok(())
    }
}

/// Whether a column-major 4x4 matrix is a translation, rotation and scale
/// (no shear, no projection), as glTF requires of a node's matrix.
fn is_trs(m: &[f64]) -> bool {
    if m.len() != 16
        || [m[3], m[7], m[11]].iter().any(|x| x.abs() > 1e-6)
        || (m[15] - 1.0).abs() > 1e-6
    {
        return false;
    }
    let col = |k: usize| [m[4 * k], m[4 * k + 1], m[4 * k + 2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (x, y, z) = (col(0), col(1), col(2));
    let (lx, ly, lz) = (dot(x, x).sqrt(), dot(y, y).sqrt(), dot(z, z).sqrt());
    if lx == 0.0 || ly == 0.0 || lz == 0.0 {
        return true; // a zero scale hides nothing
    }
    [(x, y, lx * ly), (x, z, lx * lz), (y, z, ly * lz)]
        .iter()
        .all(|&(a, b, n)| (dot(a, b) / n).abs() < 1e-4)
}

/// Unit length within the validator's tolerance for a quaternion.
fn unit_quat(q: &[f64]) -> bool {
    (q.iter().map(|x| x * x).sum::<f64>().sqrt() - 1.0).abs() <= 0.00769
}

/// The attribute sets a primitive's attributes (or a morph target) name.
fn semantic(name: &str) -> Option<(&str, Option<u32>)> {
    if let Some((base, n)) = name.rsplit_once('_')
        && ["TEXCOORD", "COLOR", "JOINTS", "WEIGHTS"].contains(&base)
    {
        let valid = !n.is_empty()
            && n.bytes().all(|c| c.is_ascii_digit())
            && (n == "0" || !n.starts_with('0'));
        return valid.then(|| Some((base, Some(n.parse().ok()?)))).flatten();
    }
    ["POSITION", "NORMAL", "TANGENT"]
        .contains(&name)
        .then_some((name, None))
}

impl Ctx<'_> {
    fn nodes(&self) -> Result<()> {
        for (i, n) in self.nodes.iter().enumerate() {
            let at = |k: &str| format!("nodes[{i}].{k}");
            if let Some(m) = n.get("matrix") {
                if let Some(k) = ["translation", "rotation", "scale"]
                    .into_iter()
                    .find(|k| n.get(*k).is_some())
                {
                    return Err(fail(
                        at(k),
                        "is given with a matrix; a node has one or the other",
                    ));
                }
                let m: Vec<f64> = m
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter_map(Value::as_f64)
                    .collect();
                if !is_trs(&m) {
                    return Err(fail(
                        at("matrix"),
                        "is not a translation, rotation and scale (it shears or projects)",
                    ));
                }
            }
            if let Some(r) = n.get("rotation") {
                let q: Vec<f64> = r
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter_map(Value::as_f64)
                    .collect();
                if !unit_quat(&q) {
                    return Err(fail(
                        at("rotation"),
                        format!("{r} is not a unit quaternion"),
                    ));
                }
            }
            if n.get("children")
                .is_some_and(|c| c.as_array().is_some_and(Vec::is_empty))
            {
                return Err(fail(at("children"), "is empty; leave it out instead"));
            }
            self.node_mesh(i, n)?;
        }
        Ok(())
    }

    /// A node's skin and weights against its mesh.
    fn node_mesh(&self, i: usize, n: &Value) -> Result<()> {
        let at = |k: &str| format!("nodes[{i}].{k}");
        let mesh = ix(n, "mesh").and_then(|m| arr(self.root, "meshes").get(m));
        if n.get("skin").is_some() {
            let Some(mesh) = mesh else {
                return Err(fail(at("skin"), "is given without a mesh"));
            };
            if arr(mesh, "primitives")
                .iter()
                .any(|p| p["attributes"].get("JOINTS_0").is_none())
            {
                return Err(fail(
                    at("skin"),
                    "skins a mesh without JOINTS_0 and WEIGHTS_0",
                ));
            }
        }
        if let Some(w) = n.get("weights") {
            let targets = mesh.map(|m| arr(&m["primitives"][0], "targets").len());
            let len = w.as_array().map_or(0, Vec::len);
            if targets != Some(len) {
                return Err(fail(
                    at("weights"),
                    format!(
                        "has {len} weights, but its mesh has {} morph targets",
                        targets.unwrap_or(0)
                    ),
                ));
            }
        }
        Ok(())
    }

    fn scenes(&self) -> Result<()> {
        for (s, scene) in arr(self.root, "scenes").iter().enumerate() {
            let nodes = arr(scene, "nodes");
            if scene.get("nodes").is_some() && nodes.is_empty() {
                return Err(fail(
                    format!("scenes[{s}].nodes"),
                    "is empty; leave it out instead",
                ));
            }
            let mut seen = HashSet::new();
            for (k, v) in nodes.iter().enumerate() {
                let n = v.as_u64().unwrap_or(0) as usize;
                if !seen.insert(n) {
                    return Err(fail(
                        format!("scenes[{s}].nodes[{k}]"),
                        format!("node {n} is listed twice"),
                    ));
                }
                if let Some(Some(p)) = self.parents.get(n) {
                    return Err(fail(
                        format!("scenes[{s}].nodes[{k}]"),
                        format!("node {n} is a child of node {p}; a scene lists root nodes"),
                    ));
                }
            }
        }
        Ok(())
    }

    fn mesh(&self, m: usize, mesh: &Value) -> Result<()> {
        let prims = arr(mesh, "primitives");
        if prims.is_empty() {
            return Err(fail(
                format!("meshes[{m}].primitives"),
                "is empty; a mesh has at least one primitive",
            ));
        }
        for (p, prim) in prims.iter().enumerate() {
            self.primitive(&format!("meshes[{m}].primitives[{p}]"), prim)?;
        }
        if let Some(w) = mesh.get("weights") {
            let targets = arr(&prims[0], "targets").len();
            let len = w.as_array().map_or(0, Vec::len);
            if len != targets {
                return Err(fail(
                    format!("meshes[{m}].weights"),
                    format!("has {len} weights for {targets} morph targets"),
                ));
            }
        }
        Ok(())
    }

    fn primitive(&self, at: &str, prim: &Value) -> Result<()> {
        let Some(attrs) = prim.get("attributes").and_then(Value::as_object) else {
            return Ok(());
        };
        let mut sets: Vec<(&str, u32)> = Vec::new();
        let mut count = None;
        for (name, v) in attrs {
            let here = format!("{at}.attributes.{name}");
            let a = v.as_u64().unwrap_or(0) as usize;
            if name.starts_with('_') {
                continue;
            }
            let Some((base, set)) = semantic(name) else {
                return Err(fail(
                    here,
                    "is not a glTF attribute (application-specific ones start with '_')",
                ));
            };
            if let Some(n) = set {
                sets.push((base, n));
            }
            self.attribute_format(&here, base, a, false)?;
            let c = self.layout(a).map_or(0, |l| l.count);
            if *count.get_or_insert(c) != c {
                return Err(fail(
                    here,
                    format!(
                        "has {c} elements, the primitive's other attributes {}",
                        count.unwrap_or(0)
                    ),
                ));
            }
        }
        for &(base, n) in &sets {
            if n > 0 && !sets.contains(&(base, n - 1)) {
                return Err(fail(
                    format!("{at}.attributes"),
                    format!("has {base}_{n} without {base}_{}", n - 1),
                ));
            }
            let other = match base {
                "JOINTS" => "WEIGHTS",
                "WEIGHTS" => "JOINTS",
                _ => continue,
            };
            if !sets.contains(&(other, n)) {
                return Err(fail(
                    format!("{at}.attributes"),
                    format!("has {base}_{n} without {other}_{n}"),
                ));
            }
        }
        if let Some(p) = attrs.get("POSITION").and_then(Value::as_u64) {
            let acc = &self.accessors[p as usize];
            if acc.get("min").is_none() || acc.get("max").is_none() {
                return Err(fail(
                    format!("{at}.attributes.POSITION"),
                    format!("accessor {p} has no min and max, which POSITION needs"),
                ));
            }
        }
        self.indices(at, prim, count.unwrap_or(0))?;
        self.targets(at, prim, attrs, count.unwrap_or(0))
    }

    /// The component types and type an attribute's accessor may have.
    fn attribute_format(&self, at: &str, base: &str, a: usize, target: bool) -> Result<()> {
        let Some(l) = self.layout(a) else {
            return Ok(());
        };
        let q = self.quantized;
        let (f, n) = (l.ctype == 5126, l.normalized);
        let ok = match (base, target) {
            ("POSITION", false) => l.comps == 3 && (f || q && (5120..=5123).contains(&l.ctype)),
            ("NORMAL", false) => l.comps == 3 && (f || q && n && [5120, 5122].contains(&l.ctype)),
            ("TANGENT", false) => l.comps == 4 && (f || q && n && [5120, 5122].contains(&l.ctype)),
            ("POSITION" | "NORMAL" | "TANGENT", true) => {
                l.comps == 3 && (f || q && [5120, 5122].contains(&l.ctype))
            }
            ("TEXCOORD", _) => {
                l.comps == 2
                    && (f
                        || n && [5121, 5123].contains(&l.ctype)
                        || q && (5120..=5123).contains(&l.ctype))
            }
            ("COLOR", _) => {
                [3, 4].contains(&l.comps) && (f || n && [5121, 5123].contains(&l.ctype))
            }
            ("JOINTS", false) => l.comps == 4 && !n && [5121, 5123].contains(&l.ctype),
            ("WEIGHTS", false) => l.comps == 4 && (f || n && [5121, 5123].contains(&l.ctype)),
            _ => false,
        };
        if ok {
            return Ok(());
        }
        if target && matches!(base, "JOINTS" | "WEIGHTS") {
            return Err(fail(at, "morph targets cannot change JOINTS or WEIGHTS"));
        }
        let t = self.accessors[a]
            .get("type")
            .and_then(Value::as_str)
            .unwrap_or("?");
        Err(fail(
            at,
            format!(
                "accessor {a} ({t} of component type {}{}) is not a format glTF allows for {base}",
                l.ctype,
                if n { ", normalised" } else { "" }
            ),
        ))
    }

    fn indices(&self, at: &str, prim: &Value, vertices: usize) -> Result<()> {
        let Some(i) = ix(prim, "indices") else {
            return Ok(());
        };
        if self.strided(i) {
            return Err(fail(
                format!("{at}.indices"),
                format!("accessor {i}'s bufferView has a byteStride; indices are tightly packed"),
            ));
        }
        let Some(l) = self
            .layout(i)
            .filter(|l| l.comps == 1 && [5121, 5123, 5125].contains(&l.ctype))
        else {
            return Ok(()); // the loader refuses other index types
        };
        let restart = (1u64 << (8 * csize(l.ctype))) - 1;
        self.each(i, &mut |e, v| {
            if v[0] as u64 == restart {
                return Err(fail(format!("{at}.indices"), format!("index {e} is {restart}, the primitive restart value, which glTF does not allow")));
            }
            if v[0] as usize >= vertices {
                return Err(fail(format!("{at}.indices"), format!("index {e} is {}, past the primitive's {vertices} vertices", v[0])));
            }
            Ok(())
        })
    }

    fn targets(
        &self,
        at: &str,
        prim: &Value,
        attrs: &serde_json::Map<String, Value>,
        vertices: usize,
    ) -> Result<()> {
        for (t, target) in arr(prim, "targets").iter().enumerate() {
            let Some(target) = target.as_object() else {
                continue;
            };
            if target.is_empty() {
                return Err(fail(
                    format!("{at}.targets[{t}]"),
                    "is empty; a morph target changes at least one attribute",
                ));
            }
            for (name, v) in target {
                let here = format!("{at}.targets[{t}].{name}");
                let a = v.as_u64().unwrap_or(0) as usize;
                let Some((base, _)) = semantic(name) else {
                    return Err(fail(here, "is not a glTF attribute"));
                };
                if !attrs.contains_key(name) {
                    return Err(fail(
                        here,
                        "changes an attribute the primitive does not have",
                    ));
                }
                self.attribute_format(&here, base, a, true)?;
                let c = self.layout(a).map_or(0, |l| l.count);
                if c != vertices {
                    return Err(fail(
                        here,
                        format!("has {c} elements for {vertices} vertices"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Vertex attributes that share a bufferView need its byteStride, and
    /// each starts 4-byte aligned.
    fn vertex_strides(&self) -> Result<()> {
        let mut users: std::collections::BTreeMap<usize, HashSet<usize>> = Default::default();
        for (m, mesh) in arr(self.root, "meshes").iter().enumerate() {
            for (p, prim) in arr(mesh, "primitives").iter().enumerate() {
                let targets = arr(prim, "targets").iter();
                for set in std::iter::once(&prim["attributes"]).chain(targets) {
                    for (name, a) in set.as_object().into_iter().flatten() {
                        let a = a.as_u64().unwrap_or(0) as usize;
                        let Some(acc) = self.accessors.get(a) else {
                            continue;
                        };
                        let Some(v) = ix(acc, "bufferView") else {
                            continue;
                        };
                        let start = ix(acc, "byteOffset").unwrap_or(0)
                            + self
                                .views
                                .get(v)
                                .and_then(|x| ix(x, "byteOffset"))
                                .unwrap_or(0);
                        if !start.is_multiple_of(4) {
                            return Err(fail(
                                format!("meshes[{m}].primitives[{p}].attributes.{name}"),
                                format!(
                                    "accessor {a} starts at byte {start} of its buffer; vertex attributes start 4-byte aligned"
                                ),
                            ));
                        }
                        users.entry(v).or_default().insert(a);
                    }
                }
            }
        }
        for (v, accs) in users {
            if accs.len() > 1
                && self
                    .views
                    .get(v)
                    .is_some_and(|x| x.get("byteStride").is_none())
            {
                return Err(fail(
                    format!("bufferViews[{v}]"),
                    format!(
                        "holds {} vertex attributes but has no byteStride",
                        accs.len()
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl Ctx<'_> {
    /// The root of node `n`'s tree (bounded by the node count: the loader
    /// refused cycles).
    fn tree_root(&self, mut n: usize) -> usize {
        for _ in 0..self.nodes.len() {
            match self.parents.get(n).copied().flatten() {
                Some(p) => n = p,
                None => break,
            }
        }
        n
    }

    /// Whether `a` is `n` or one of its ancestors.
    fn ancestor_or_self(&self, a: usize, mut n: usize) -> bool {
        for _ in 0..=self.nodes.len() {
            if n == a {
                return true;
            }
            match self.parents.get(n).copied().flatten() {
                Some(p) => n = p,
                None => return false,
            }
        }
        false
    }

    fn skins(&self) -> Result<()> {
        for (s, skin) in arr(self.root, "skins").iter().enumerate() {
            let at = |k: &str| format!("skins[{s}].{k}");
            let joints: Vec<usize> = arr(skin, "joints")
                .iter()
                .filter_map(Value::as_u64)
                .map(|j| j as usize)
                .collect();
            if joints.is_empty() {
                return Err(fail(
                    at("joints"),
                    "is empty; a skin has at least one joint",
                ));
            }
            let mut seen = HashSet::new();
            if let Some(k) = joints.iter().position(|&j| !seen.insert(j)) {
                return Err(fail(
                    format!("skins[{s}].joints[{k}]"),
                    format!("node {} is listed twice", joints[k]),
                ));
            }
            let root = self.tree_root(joints[0]);
            if let Some(&j) = joints.iter().find(|&&j| self.tree_root(j) != root) {
                return Err(fail(
                    at("joints"),
                    format!(
                        "joints {} and {j} are in different node trees; a skin's joints share a root",
                        joints[0]
                    ),
                ));
            }
            if let Some(k) = ix(skin, "skeleton")
                && let Some(&j) = joints.iter().find(|&&j| !self.ancestor_or_self(k, j))
            {
                return Err(fail(
                    at("skeleton"),
                    format!("node {k} is not joint {j} or one of its ancestors"),
                ));
            }
            if let Some(a) = ix(skin, "inverseBindMatrices") {
                self.inverse_binds(s, a)?;
            }
        }
        for (i, n) in self.nodes.iter().enumerate() {
            let (Some(s), Some(m)) = (ix(n, "skin"), ix(n, "mesh")) else {
                continue;
            };
            let joints = arr(&self.root["skins"][s], "joints").len();
            for (p, prim) in arr(&self.root["meshes"][m], "primitives")
                .iter()
                .enumerate()
            {
                let who = format!("skin {s} (of node {i})");
                self.influences(&format!("meshes[{m}].primitives[{p}]"), prim, joints, &who)?;
            }
        }
        Ok(())
    }

    fn inverse_binds(&self, s: usize, a: usize) -> Result<()> {
        let at = format!("skins[{s}].inverseBindMatrices");
        if self.strided(a) {
            return Err(fail(
                at,
                format!("accessor {a}'s bufferView has a byteStride; matrices are tightly packed"),
            ));
        }
        self.each(a, &mut |e, m| {
            let affine = m.len() == 16
                && [m[3], m[7], m[11]].iter().all(|x| x.abs() <= 1e-5)
                && (m[15] - 1.0).abs() <= 1e-5;
            if affine {
                Ok(())
            } else {
                Err(fail(
                    at.clone(),
                    format!("matrix {e} is not affine (its last row is not 0 0 0 1)"),
                ))
            }
        })
    }

    /// A skinned primitive's JOINTS/WEIGHTS: joints within the skin, none
    /// repeated with weight, weights not negative and summing to 1.
    fn influences(&self, at: &str, prim: &Value, joints: usize, who: &str) -> Result<()> {
        let mut sets = Vec::new();
        for n in 0.. {
            let (Some(j), Some(w)) = (
                ix(&prim["attributes"], &format!("JOINTS_{n}")),
                ix(&prim["attributes"], &format!("WEIGHTS_{n}")),
            ) else {
                break;
            };
            let (mut jv, mut wv) = (Vec::new(), Vec::new());
            self.each(j, &mut |_, v| {
                jv.extend_from_slice(v);
                Ok(())
            })?;
            let wl = self.layout(w).ok_or_else(|| fail(at, "bad WEIGHTS"))?;
            self.each(w, &mut |_, v| {
                wv.extend(v.iter().map(|&x| unit(wl, x) as f32));
                Ok(())
            })?;
            sets.push((n, jv, wv));
        }
        let vertices = sets
            .iter()
            .map(|s| s.1.len().min(s.2.len()) / 4)
            .min()
            .unwrap_or(0);
        for v in 0..vertices {
            let (mut sum, mut used, mut tol) = (0f32, Vec::new(), 0f32);
            for (n, jv, wv) in &sets {
                for k in 0..4 {
                    let (j, w) = (jv[v * 4 + k], wv[v * 4 + k]);
                    let here = format!("{at}.attributes.JOINTS_{n}");
                    if j as usize >= joints {
                        return Err(fail(
                            here,
                            format!("vertex {v} names joint {j}, but {who} has {joints} joints"),
                        ));
                    }
                    if w < 0.0 {
                        return Err(fail(
                            format!("{at}.attributes.WEIGHTS_{n}"),
                            format!("vertex {v} has a negative weight ({w})"),
                        ));
                    }
                    if w != 0.0 {
                        if used.contains(&j) {
                            return Err(fail(here, format!("vertex {v} names joint {j} twice")));
                        }
                        used.push(j);
                        sum += w;
                        tol += 2e-7;
                    }
                }
            }
            if (sum - 1.0).abs() > tol.max(2e-7) {
                return Err(fail(
                    format!("{at}.attributes.WEIGHTS_0"),
                    format!("vertex {v}'s weights sum to {sum}, not 1"),
                ));
            }
        }
        Ok(())
    }

    fn animation(&self, a: usize, anim: &Value) -> Result<()> {
        let at = |k: &str| format!("animations[{a}].{k}");
        let (channels, samplers) = (arr(anim, "channels"), arr(anim, "samplers"));
        if channels.is_empty() {
            return Err(fail(
                at("channels"),
                "is empty; an animation has at least one channel",
            ));
        }
        if samplers.is_empty() {
            return Err(fail(
                at("samplers"),
                "is empty; an animation has at least one sampler",
            ));
        }
        for (s, sampler) in samplers.iter().enumerate() {
            self.key_input(&format!("animations[{a}].samplers[{s}]"), sampler)?;
        }
        let mut targets = HashSet::new();
        for (c, ch) in channels.iter().enumerate() {
            let here = format!("animations[{a}].channels[{c}]");
            let Some(node) = ix(&ch["target"], "node") else {
                continue;
            };
            let path = ch["target"]["path"].as_str().unwrap_or("");
            if !targets.insert((node, path)) {
                return Err(fail(
                    format!("{here}.target"),
                    format!("animates node {node}'s {path} again"),
                ));
            }
            if self
                .nodes
                .get(node)
                .is_some_and(|n| n.get("matrix").is_some())
            {
                return Err(fail(
                    format!("{here}.target.node"),
                    format!(
                        "node {node} has a matrix; animated nodes have translation, rotation and scale"
                    ),
                ));
            }
            let morphs = self
                .nodes
                .get(node)
                .and_then(|n| ix(n, "mesh"))
                .map_or(0, |m| {
                    arr(&self.root["meshes"][m]["primitives"][0], "targets").len()
                });
            if path == "weights" && morphs == 0 {
                return Err(fail(
                    format!("{here}.target.path"),
                    format!("animates weights of node {node}, which has no morph targets"),
                ));
            }
            if let Some(sampler) = ix(ch, "sampler").and_then(|s| samplers.get(s)) {
                self.key_output(&here, sampler, path, morphs)?;
            }
        }
        Ok(())
    }

    /// A sampler's key times: float scalars with min and max, tightly
    /// packed, not negative, strictly increasing.
    fn key_input(&self, at: &str, sampler: &Value) -> Result<()> {
        let Some(i) = ix(sampler, "input") else {
            return Ok(());
        };
        let here = format!("{at}.input");
        let Some(l) = self.layout(i) else {
            return Ok(());
        };
        if l.ctype != 5126 || l.comps != 1 {
            return Err(fail(
                here,
                format!("accessor {i} is not of float scalars, as key times are"),
            ));
        }
        let acc = &self.accessors[i];
        if acc.get("min").is_none() || acc.get("max").is_none() {
            return Err(fail(
                here,
                format!("accessor {i} has no min and max, which key times need"),
            ));
        }
        if self.strided(i) {
            return Err(fail(
                here,
                format!("accessor {i}'s bufferView has a byteStride; key times are tightly packed"),
            ));
        }
        let cubic = sampler.get("interpolation").and_then(Value::as_str) == Some("CUBICSPLINE");
        if cubic && l.count < 2 {
            return Err(fail(here, "a CUBICSPLINE sampler has at least two keys"));
        }
        let mut last = f64::NEG_INFINITY;
        self.each(i, &mut |e, v| {
            if v[0] < 0.0 || v[0] <= last {
                return Err(fail(
                    here.clone(),
                    format!(
                        "key {e} is at {}: key times are not negative and increase strictly",
                        v[0]
                    ),
                ));
            }
            last = v[0];
            Ok(())
        })
    }

    /// A channel's sampler output: the format its path takes, one value (or
    /// three, CUBICSPLINE) per key and morph target, unit quaternions.
    fn key_output(&self, at: &str, sampler: &Value, path: &str, morphs: usize) -> Result<()> {
        let (Some(i), Some(o)) = (ix(sampler, "input"), ix(sampler, "output")) else {
            return Ok(());
        };
        let (Some(il), Some(l)) = (self.layout(i), self.layout(o)) else {
            return Ok(());
        };
        let here = format!("{at} (sampler output, accessor {o})");
        let norm_int = l.normalized && (5120..=5123).contains(&l.ctype);
        let ok = match path {
            "translation" | "scale" => {
                l.comps == 3
                    && (l.ctype == 5126 || self.quantized && (5120..=5123).contains(&l.ctype))
            }
            "rotation" => l.comps == 4 && (l.ctype == 5126 || norm_int),
            "weights" => {
                l.comps == 1
                    && (l.ctype == 5126
                        || norm_int
                        || self.quantized && (5120..=5123).contains(&l.ctype))
            }
            _ => return Ok(()),
        };
        if !ok {
            return Err(fail(
                here,
                format!("is not a format glTF allows for {path}"),
            ));
        }
        if self.strided(o) {
            return Err(fail(
                here,
                "its bufferView has a byteStride; sampler outputs are tightly packed",
            ));
        }
        let cubic = sampler.get("interpolation").and_then(Value::as_str) == Some("CUBICSPLINE");
        let per_key = if cubic { 3 } else { 1 } * if path == "weights" { morphs.max(1) } else { 1 };
        if l.count != il.count * per_key {
            return Err(fail(
                here,
                format!(
                    "has {} elements for {} keys (expected {})",
                    l.count,
                    il.count,
                    il.count * per_key
                ),
            ));
        }
        if path != "rotation" {
            return Ok(());
        }
        self.each(o, &mut |e, v| {
            let q: Vec<f64> = v.iter().map(|&x| unit(l, x)).collect();
            if (!cubic || e % 3 == 1) && !unit_quat(&q) {
                return Err(fail(
                    here.clone(),
                    format!("element {e} is not a unit quaternion"),
                ));
            }
            Ok(())
        })
    }
}
