//! What is checked before the gltf crate sees a file: the GLB container, what
//! a file that is not glTF at all looks like, and every index in the JSON
//! against the array it points into. The crate indexes its arrays with the
//! file's numbers unchecked in places (animation targets, the POSITION
//! accessor's bounds, every `Index` it truncates to 32 bits), so nothing
//! reaches it that could make it panic or read the wrong element.

use serde_json::Value;

use crate::error::{Error, GltfError, Result};

fn bad(error: GltfError) -> Error {
    Error::Gltf { file: None, error }
}

/// The JSON text and the BIN chunk (GLB) of a glTF file.
pub(super) struct Split<'a> {
    pub json: &'a [u8],
    pub bin: Option<&'a [u8]>,
    /// What the container did not do as its specification says but could
    /// be read anyway (a chunk not padded to 4 bytes), for the scene's warnings.
    pub notes: Vec<String>,
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// Splits a `.glb` (checking its container) or a `.gltf` (JSON text), or
/// says what the file looks like instead.
pub(super) fn split(bytes: &[u8]) -> Result<Split<'_>> {
    if bytes.starts_with(b"glTF") {
        return split_glb(bytes);
    }
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        return Err(bad(GltfError::Spec {
            path: "JSON".into(),
            rule: "starts with a byte order mark; glTF JSON is UTF-8 without one".into(),
        }));
    }
    match bytes.iter().find(|b| !b.is_ascii_whitespace()) {
        Some(b'{') => Ok(Split {
            json: bytes,
            bin: None,
            notes: Vec::new(),
        }),
        _ => Err(not_gltf(bytes)),
    }
}

fn not_gltf(bytes: &[u8]) -> Error {
    Error::Invalid(format!("not a glTF or GLB file ({})", describe(bytes)))
}

/// Refuses the first bytes of a stream when they cannot start a glTF or GLB
/// file, so that the rest (`/dev/zero` has no end) is not read.
pub(super) fn sniff(head: &[u8]) -> Result<()> {
    let text = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
    let glb = head.starts_with(b"glTF") || b"glTF".starts_with(head);
    match text.iter().find(|b| !b.is_ascii_whitespace()) {
        _ if glb => Ok(()),
        None | Some(b'{') => Ok(()),
        Some(_) => Err(not_gltf(head)),
    }
}

/// What a file that is neither GLB nor glTF JSON looks like, for the error.
fn describe(b: &[u8]) -> String {
    let starts = |magic: &[u8]| b.starts_with(magic);
    let mesh = |what: &str| format!("it looks like {what}: use `futurist check`");
    if b.iter().all(u8::is_ascii_whitespace) {
        return if b.is_empty() {
            "the file is empty".into()
        } else {
            "the file holds only whitespace".into()
        };
    }
    if b.len() >= 84 && 84 + 50 * u64::from(u32_at(b, 80)) == b.len() as u64 {
        return mesh("a binary STL");
    }
    let known: [(&[u8], &str); 9] = [
        (b"\x89PNG", "it starts like a PNG image"),
        (b"\xFF\xD8\xFF", "it starts like a JPEG image"),
        (b"GIF8", "it starts like a GIF image"),
        (b"\x1F\x8B", "it starts like a gzip archive"),
        (b"%PDF", "it starts like a PDF document"),
        (b"\x7FELF", "it starts like an executable"),
        (b"solid", "it looks like an ASCII STL: use `futurist check`"),
        (b"ply", "it looks like a PLY mesh: use `futurist check`"),
        (
            b"PK\x03\x04",
            "it is a ZIP archive, such as a 3MF mesh: use `futurist check`",
        ),
    ];
    if let Some((_, what)) = known.iter().find(|(m, _)| starts(m)) {
        return (*what).into();
    }
    if let Ok(text) = std::str::from_utf8(b)
        && !text.contains('\0')
    {
        let obj = text.lines().any(|l| {
            let mut w = l.split_whitespace();
            w.next() == Some("v") && w.count() >= 3
        });
        if obj {
            return mesh("an OBJ mesh");
        }
        return "it is text, but glTF JSON starts with '{'".into();
    }
    let head: Vec<String> = b.iter().take(4).map(|x| format!("{x:02x}")).collect();
    format!(
        "a GLB starts with \"glTF\"; this file starts with bytes {}",
        head.join(" ")
    )
}

/// The chunks of a GLB file, every length checked against the file.
fn split_glb(b: &[u8]) -> Result<Split<'_>> {
    let len = b.len();
    if len < 12 {
        return Err(bad(GltfError::GlbTooShort { length: len }));
    }
    let version = u32_at(b, 4);
    if version != 2 {
        return Err(bad(GltfError::GlbVersion { version }));
    }
    let declared = u32_at(b, 8) as usize;
    if declared != len {
        return Err(bad(GltfError::GlbLength {
            declared,
            actual: len,
        }));
    }
    let mut chunks = Vec::new();
    let mut at = 12usize;
    while at < len {
        if len - at < 8 {
            return Err(bad(GltfError::GlbChunkHeader {
                chunk: chunks.len(),
                at,
                left: len - at,
            }));
        }
        let n = u32_at(b, at) as usize;
        let kind = [b[at + 4], b[at + 5], b[at + 6], b[at + 7]];
        let body = at + 8;
        if n > len - body {
            return Err(bad(GltfError::GlbChunkLength {
                chunk: chunks.len(),
                kind: chunk_name(kind),
                declared: n,
                left: len - body,
            }));
        }
        chunks.push((kind, &b[body..body + n]));
        at = body + n;
    }
    let Some(&(first, json)) = chunks.first() else {
        return Err(bad(GltfError::GlbNoChunks));
    };
    if &first != b"JSON" {
        return Err(bad(GltfError::GlbFirstChunk {
            kind: chunk_name(first),
        }));
    }
    let mut bin = None;
    for (i, &(kind, data)) in chunks.iter().enumerate().skip(1) {
        match &kind {
            b"JSON" => return Err(bad(GltfError::GlbSecondJson { chunk: i })),
            b"BIN\0" if i == 1 => bin = Some(data),
            b"BIN\0" => {
                return Err(bad(GltfError::GlbLateBin { chunk: i }));
            }
            // The specification: unknown chunk types are ignored.
            _ => {}
        }
    }
    Ok(Split {
        json,
        bin,
        notes: unaligned(&chunks),
    })
}

/// A note per chunk whose length is not a multiple of 4. The specification
/// requires every chunk to start and end 4-byte aligned and lets readers
/// refuse a file that is not; futurist copies the bytes it reads, so it
/// reads such a file and says so.
fn unaligned(chunks: &[([u8; 4], &[u8])]) -> Vec<String> {
    chunks
        .iter()
        .enumerate()
        .filter(|(_, (_, data))| data.len() % 4 != 0)
        .map(|(i, (kind, data))| {
            format!(
                "GLB chunk {i} ({}) is {} bytes, not a multiple of 4 as the GLB specification requires; read anyway",
                chunk_name(*kind),
                data.len()
            )
        })
        .collect()
}

fn chunk_name(kind: [u8; 4]) -> String {
    match &kind {
        b"JSON" => "JSON".into(),
        b"BIN\0" => "BIN".into(),
        _ => format!(
            "of unknown type {:?}",
            String::from_utf8_lossy(&kind).trim_end_matches('\0')
        ),
    }
}

/// A short form of a JSON value for a message.
fn show(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s
    }
}

/// The top-level arrays: JSON name and singular noun.
const ARRAYS: [(&str, &str); 14] = [
    ("accessors", "accessor"),
    ("animations", "animation"),
    ("buffers", "buffer"),
    ("bufferViews", "bufferView"),
    ("cameras", "camera"),
    ("images", "image"),
    ("materials", "material"),
    ("meshes", "mesh"),
    ("nodes", "node"),
    ("samplers", "sampler"),
    ("scenes", "scene"),
    ("skins", "skin"),
    ("textures", "texture"),
    ("extensionsRequired", "extension"),
];

/// Every place glTF 2.0 holds an index into a top-level array: a path
/// (`*` every element of an array, `#` every value of an object) and the array.
const REFS: [(&str, &str); 28] = [
    ("scene", "scenes"),
    ("scenes/*/nodes/*", "nodes"),
    ("nodes/*/children/*", "nodes"),
    ("nodes/*/mesh", "meshes"),
    ("nodes/*/skin", "skins"),
    ("nodes/*/camera", "cameras"),
    ("meshes/*/primitives/*/attributes/#", "accessors"),
    ("meshes/*/primitives/*/indices", "accessors"),
    ("meshes/*/primitives/*/material", "materials"),
    ("meshes/*/primitives/*/targets/*/#", "accessors"),
    ("skins/*/inverseBindMatrices", "accessors"),
    ("skins/*/joints/*", "nodes"),
    ("skins/*/skeleton", "nodes"),
    ("accessors/*/bufferView", "bufferViews"),
    ("accessors/*/sparse/indices/bufferView", "bufferViews"),
    ("accessors/*/sparse/values/bufferView", "bufferViews"),
    ("bufferViews/*/buffer", "buffers"),
    ("animations/*/channels/*/target/node", "nodes"),
    ("animations/*/samplers/*/input", "accessors"),
    ("animations/*/samplers/*/output", "accessors"),
    ("textures/*/sampler", "samplers"),
    ("textures/*/source", "images"),
    ("images/*/bufferView", "bufferViews"),
    (
        "materials/*/pbrMetallicRoughness/baseColorTexture/index",
        "textures",
    ),
    (
        "materials/*/pbrMetallicRoughness/metallicRoughnessTexture/index",
        "textures",
    ),
    ("materials/*/normalTexture/index", "textures"),
    ("materials/*/occlusionTexture/index", "textures"),
    ("materials/*/emissiveTexture/index", "textures"),
];

/// Calls `f(path, value)` for every value at `pattern` under `v`.
fn visit<'v>(
    v: &'v Value,
    pattern: &[&str],
    path: &mut String,
    f: &mut dyn FnMut(&str, &'v Value) -> Result<()>,
) -> Result<()> {
    let Some((&seg, rest)) = pattern.split_first() else {
        return f(path, v);
    };
    let len = path.len();
    match seg {
        "*" => {
            for (i, e) in v.as_array().into_iter().flatten().enumerate() {
                path.push_str(&format!("[{i}]"));
                visit(e, rest, path, f)?;
                path.truncate(len);
            }
        }
        "#" => {
            for (k, e) in v.as_object().into_iter().flatten() {
                path.push_str(&format!(".{k}"));
                visit(e, rest, path, f)?;
                path.truncate(len);
            }
        }
        key => {
            if let Some(e) = v.get(key) {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(key);
                visit(e, rest, path, f)?;
                path.truncate(len);
            }
        }
    }
    Ok(())
}

/// `v` is an index below `len` into an array of `noun`s.
fn check_index(path: &str, v: &Value, len: usize, noun: &str) -> Result<()> {
    let Some(i) = v.as_u64() else {
        return Err(bad(GltfError::NotAnIndex {
            path: path.into(),
            found: show(v),
        }));
    };
    if i > u64::from(u32::MAX) {
        return Err(bad(GltfError::IndexTooLarge {
            path: path.into(),
            index: i,
        }));
    }
    if i >= len as u64 {
        return Err(bad(GltfError::IndexPastArray {
            path: path.into(),
            index: i,
            len,
            noun: noun.into(),
        }));
    }
    Ok(())
}

const PATHS: [&str; 4] = ["translation", "rotation", "scale", "weights"];
const INTERPOLATIONS: [&str; 3] = ["LINEAR", "STEP", "CUBICSPLINE"];

/// Checks every index and the enumerations the gltf crate unwraps unchecked.
pub(super) fn check_json(root: &Value) -> Result<()> {
    let Some(obj) = root.as_object() else {
        return Err(bad(GltfError::NotAnObject { found: show(root) }));
    };
    let mut len = std::collections::HashMap::new();
    for (name, noun) in ARRAYS {
        match obj.get(name) {
            None => {}
            Some(Value::Array(a)) => {
                len.insert(name, (a.len(), noun));
            }
            Some(other) => {
                return Err(bad(GltfError::NotAnArray {
                    name: (*name).into(),
                    found: show(other),
                }));
            }
        }
    }
    for (pattern, target) in REFS {
        let segs: Vec<&str> = pattern.split('/').collect();
        let (n, noun) = len.get(target).copied().unwrap_or((
            0,
            ARRAYS
                .iter()
                .find(|(a, _)| *a == target)
                .map_or("item", |(_, n)| n),
        ));
        visit(root, &segs, &mut String::new(), &mut |path, v| {
            check_index(path, v, n, noun)
        })?;
    }
    // Channels index their own animation's samplers.
    for (a, anim) in obj
        .get("animations")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .enumerate()
    {
        let samplers = anim.get("samplers").and_then(Value::as_array);
        for (s, sampler) in samplers.into_iter().flatten().enumerate() {
            if let Some(v) = sampler.get("interpolation")
                && !v.as_str().is_some_and(|s| INTERPOLATIONS.contains(&s))
            {
                return Err(bad(GltfError::Interpolation {
                    animation: a,
                    sampler: s,
                    found: show(v),
                }));
            }
        }
        let n = samplers.map_or(0, Vec::len);
        let channels = anim.get("channels").and_then(Value::as_array);
        for (c, ch) in channels.into_iter().flatten().enumerate() {
            let at = format!("animations[{a}].channels[{c}]");
            if let Some(v) = ch.get("sampler") {
                check_index(&format!("{at}.sampler"), v, n, "animation sampler")?;
            }
            if let Some(v) = ch.get("target").and_then(|t| t.get("path"))
                && !v.as_str().is_some_and(|s| PATHS.contains(&s))
            {
                return Err(bad(GltfError::TargetPath {
                    animation: a,
                    channel: c,
                    found: show(v),
                }));
            }
        }
    }
    Ok(())
}
