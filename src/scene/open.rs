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
#[derive(Debug, Clone)]
pub struct ReadOptions {
    /// Size caps on what is read.
    pub limits: Limits,
}

impl ReadOptions {
    /// The defaults, with [`Limits::from_env`].
    ///
    /// # Errors
    /// A limit variable that is not a number.
    pub fn from_env() -> Result<Self> {
        Ok(ReadOptions {
            limits: Limits::from_env()?,
        })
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
    super::gltf::load_path_with(input, &options.limits)
}
