//! Reading an input: which reader a file goes to, and the options readers take.
//!
//! [`open`] picks the reader by the file's content first and its extension
//! second, so a `.glb` renamed `.bin` still reads and a text file named `.glb`
//! is refused as what it is. Every reader returns the same [`Scene`] (metres,
//! +Y up, clips in seconds) and says in [`Scene::source`] what it read and
//! what it converted.
//!
//! Guarantees: a refused input gives one [`crate::Error`] naming the file;
//! nothing is read past the [`Limits`].

use std::path::Path;

use super::Scene;
use crate::error::Result;
use crate::limits::Limits;

/// What a reader is told beside the bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadOptions {
    /// Size caps on what is read.
    pub limits: Limits,
    /// A mesh sequence's frames per second.
    pub frame_rate: f32,
    /// The body a skeleton without a mesh (BVH) is given.
    pub body: Body,
    /// A skeleton's limb radius, as a fraction of each bone's length.
    pub limb: f32,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            limits: Limits::default(),
            frame_rate: 24.0,
            body: Body::Capsules,
            limb: 0.15,
        }
    }
}

impl ReadOptions {
    /// The defaults, with [`Limits::from_env`].
    ///
    /// # Errors
    /// A limit variable that is not a number.
    pub fn from_env() -> Result<Self> {
        Ok(ReadOptions {
            limits: Limits::from_env()?,
            ..ReadOptions::default()
        })
    }
}

/// The body a skeleton without a mesh is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Body {
    /// A printable figure: a capsule per bone, a ball per joint, a torso at the root.
    Capsules,
    /// Marey's thin-limbed figure: a thin rod per bone.
    Sticks,
}

/// The kinds of input, as their names tell (content decides in [`open`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// `.glb`, `.gltf` (and anything not named otherwise).
    Gltf,
    /// `.fbx`.
    Fbx,
    /// `.bvh` motion capture.
    Bvh,
    /// A mesh per frame: a `####` pattern or a folder of numbered files.
    Sequence,
}

impl InputKind {
    /// The kind `input`'s name says (a folder or a `#` in the file name is a sequence).
    pub fn of_name(input: &Path) -> InputKind {
        let name = input
            .file_name()
            .map(|n| n.to_string_lossy().to_lowercase());
        let ext = input
            .extension()
            .map(|e| e.to_string_lossy().to_lowercase());
        if input.is_dir() || name.is_some_and(|n| n.contains('#')) {
            return InputKind::Sequence;
        }
        match ext.as_deref() {
            Some("fbx") => InputKind::Fbx,
            Some("bvh") => InputKind::Bvh,
            _ => InputKind::Gltf,
        }
    }
}

/// What a reader found: the format it read and what it converted on the way
/// (units, axes, resampled keys), for `inspect` and the report.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Source {
    /// The format as read, for example "glTF 2.0 (.glb)".
    pub format: String,
    /// Each conversion made, one line each ("centimetres to metres (x 0.01)").
    pub converted: Vec<String>,
}

/// Reads `input` with the reader its content (then its extension) calls for.
///
/// # Errors
/// What the chosen reader refuses, with the file's name.
pub fn open(input: &Path, options: &ReadOptions) -> Result<Scene> {
    if input.is_dir() || (!input.is_file() && InputKind::of_name(input) == InputKind::Sequence) {
        return super::sequence::load(input, options);
    }
    if super::bvh::is_bvh(input) {
        return super::bvh::read(input, options);
    }
    if super::fbx::claims(input) {
        return super::fbx::load_path(input, options);
    }
    super::gltf::load_path_with(input, &options.limits)
}
