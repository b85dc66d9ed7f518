//! Mesh sequences: a simulation cache, one OBJ, PLY or STL file per frame,
//! read as a [`Scene`].
//!
//! **Finding the frames.** `walk_####.obj` names frame N as `walk_` N
//! `.obj`, N zero-padded to the count of `#` (a longer number is taken
//! when it has no leading zero, as Blender and Houdini write frame 10000
//! of `####`); a folder holds one sequence: its `.obj`, `.ply` or `.stl`
//! files whose names end in a number, of one stem and extension. Frames
//! are sorted numerically; a gap in the numbering, two files of one
//! number, no match, or a folder of two sequences is refused in one line.
//! Frame N is at N / `frame_rate` seconds (the files' own numbering, so
//! `--from`, `--to` and `--at` are the cache's times).
//!
//! **Reading.** Each file is the whole scene at its frame, read by the
//! project's mesh readers (`mesh::formats`), which weld bit-identical
//! positions the same way for every format (STL has no shared vertices).
//! Before anything is parsed the files' sizes together are held to
//! `FUTURIST_MAX_INPUT_MB` and their count to `FUTURIST_MAX_KEYFRAMES`
//! (each frame is a key); the first frame's triangles times the frame
//! count are held to `FUTURIST_MAX_TRIANGLES` (an estimate, refused
//! before the rest is read), and the triangles of all frames together
//! as they are read, in batches. Every frame is held as a morph target,
//! so memory is about 12 bytes per vertex per frame beside the meshes.
//!
//! **The scene model.** Two consecutive frames *correspond* when their
//! welded meshes have the same vertex count and the same triangles (a
//! remesh with the same vertex count does not correspond: its vertices
//! are not the same points). Each run of corresponding frames is one
//! [`Part`] on a node of its own: its mesh is the run's first frame,
//! with one morph target per later frame (the frame's positions less
//! the first's), and the clip drives the node's weights with a LINEAR
//! channel that makes frame k one-hot at its time. Linear interpolation
//! of one-hot weights is linear interpolation of the vertices, so a time
//! between two corresponding frames is their vertices' linear blend, and
//! all of posing (`Scene::pose`, `vertex_poser`) works unchanged. A run
//! longer than [`CHUNK`] frames is cut into parts of at most that many,
//! the next starting on the last's frame (so the weights stay
//! `CHUNK²` floats a part, not frames²).
//!
//! Each such part has a [`Span`]: the times it exists, half-open
//! `[from, to)`. Between runs that do not correspond the boundary is the
//! midpoint of the two frames, so a time takes the nearer frame (the
//! later one at the exact midpoint); the first run has no start and the
//! last no end. The techniques skip a part at a time outside its span
//! ([`Scene::present`]); the parts with spans form one *track*
//! ([`Scene::tracks`]), the one object the sequence shows, so the spatial
//! snapshot follows the present part's centre across topology changes,
//! and motion elasticity follows points only into a part that
//! corresponds ([`Scene::counterpart`]). The report says which copies
//! took a nearer frame ([`Scene::nearest_frames`]); `inspect` shows the
//! runs ([`Scene::sequence_summary`]).
//!
//! Limits: coordinates are taken as metres, +Y up, as glTF's (Blender's
//! OBJ default; export PLY and STL with +Y up); materials, normals and
//! colours are not read; one object per frame (a frame's objects are one
//! mesh).

use std::path::{Path, PathBuf};

use glam::{Quat, Vec3};

use super::repair::close;
use super::{Channel, Clip, Interpolation, Mesh, Node, Part, Property, ReadOptions, Scene, Source};
use crate::error::{Error, Result};
use crate::limits::{self, Limits};
use crate::mesh::TriMesh;

/// Most frames one part holds as morph targets (a longer run is cut).
pub const CHUNK: usize = 256;

/// Frames read at a time between checks of the triangles read so far.
const BATCH: usize = 16;

/// The extensions a sequence's frames may have.
const EXTENSIONS: [&str; 3] = ["obj", "ply", "stl"];

/// One frame of a sequence: its number in the file name and its time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FrameAt {
    /// The number in its file name.
    pub number: u64,
    /// Its time (s): `number / frame_rate`.
    pub time: f32,
}

/// When a part exists: a mesh sequence's run of frames, `[from, to)`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Span {
    /// First time it exists (s; `-inf` for the first run).
    pub from: f32,
    /// Time from which it no longer exists (s; `+inf` for the last run).
    pub to: f32,
    /// Its frames, in order (its mesh is the first, its morph targets the rest).
    pub frames: Vec<FrameAt>,
    /// The sequence's frames per second.
    pub frame_rate: f32,
}

impl Span {
    /// Whether the part exists at `t`.
    pub fn holds(&self, t: f32) -> bool {
        t >= self.from && t < self.to
    }

    /// The time of its first and last frame.
    pub fn frame_times(&self) -> (f32, f32) {
        let first = self.frames.first().map_or(0.0, |f| f.time);
        (first, self.frames.last().map_or(first, |f| f.time))
    }
}

/// A mesh sequence as `inspect` shows it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SequenceSummary {
    /// Frames read.
    pub frames: usize,
    /// First and last frame number.
    pub numbers: [u64; 2],
    /// Frames per second.
    pub frame_rate: f32,
    /// Runs of corresponding frames, in order.
    pub runs: Vec<RunSummary>,
}

/// One run of corresponding frames.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// First and last frame number.
    pub numbers: [u64; 2],
    /// Welded vertices of each of its frames.
    pub vertices: usize,
    /// Triangles of each of its frames.
    pub triangles: usize,
    /// Its parts (more than one when it is longer than [`CHUNK`] frames).
    pub parts: Vec<usize>,
}

/// The files of a sequence, numbered, sorted, without gaps.
struct Found {
    /// How the sequence is named in messages (`walk_####.obj`).
    name: String,
    /// Frame numbers and files.
    files: Vec<(u64, PathBuf)>,
    /// Their extension, lowercase.
    ext: String,
}

/// Reads the sequence `input` names (a `####` pattern or a folder).
///
/// # Errors
/// No frames, a gap, two files of one number, a frame that does not read,
/// a [`Limits`] passed; each one line naming the sequence or the file.
pub fn load(input: &Path, options: &ReadOptions) -> Result<Scene> {
    let fps = options.frame_rate;
    if !(fps.is_finite() && fps > 0.0) {
        return Err(Error::Invalid(format!(
            "`frame_rate` must be a positive number of frames per second, got {fps}"
        )));
    }
    let found = if input.is_dir() {
        find_in_folder(input, &options.limits)?
    } else {
        find_by_pattern(input, &options.limits)?
    };
    let frames = read_frames(&found, &options.limits)?;
    Ok(build(&found, frames, fps))
}

/// Splits `stem` into the text before its trailing digits and the digits.
fn trailing_number(stem: &str) -> Option<(&str, &str)> {
    let digits = stem.len() - stem.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    (digits > 0).then(|| stem.split_at(stem.len() - digits))
}

/// The directory entries' file names, refusing a listing past `cap`.
fn names_in(dir: &Path, cap: usize, what: &str) -> Result<Vec<String>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut names = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        if entry
            .file_type()
            .is_ok_and(|t| t.is_file() || t.is_symlink())
        {
            names.push(entry.file_name().to_string_lossy().into_owned());
        }
        if names.len() > cap {
            return Err(limits::exceeded(
                &format!("{what}: more than {cap} files in {}", dir.display()),
                format!("{cap} frames"),
                "KEYFRAMES",
            ));
        }
    }
    names.sort();
    Ok(names)
}

/// Whether `dir` holds one mesh sequence (its numbered `.obj`, `.ply` or
/// `.stl` files of one stem, numbered without gaps), from the names alone:
/// nothing is read.
pub fn is_sequence_folder(dir: &Path) -> bool {
    dir.is_dir() && find_in_folder(dir, &Limits::default()).is_ok()
}

/// The frames of a folder: its files `<stem><number>.<ext>` of one stem
/// and one of [`EXTENSIONS`].
fn find_in_folder(dir: &Path, limits: &Limits) -> Result<Found> {
    let shown = dir.display().to_string();
    let cap = limits.keyframes.saturating_mul(4).max(1024);
    let mut groups: std::collections::BTreeMap<(String, String), Vec<(u64, PathBuf)>> =
        std::collections::BTreeMap::new();
    let mut width = usize::MAX;
    for name in names_in(dir, cap, &shown)? {
        let path = Path::new(&name);
        let (Some(stem), Some(ext)) = (path.file_stem(), path.extension()) else {
            continue;
        };
        let ext = ext.to_string_lossy().to_lowercase();
        let stem = stem.to_string_lossy();
        let Some((prefix, digits)) = trailing_number(&stem) else {
            continue;
        };
        if !EXTENSIONS.contains(&ext.as_str()) {
            continue;
        }
        let number = digits.parse::<u64>().map_err(|_| {
            Error::Invalid(format!(
                "mesh sequence {shown}: frame number too large in {name}"
            ))
        })?;
        width = width.min(digits.len());
        groups
            .entry((prefix.to_string(), ext))
            .or_default()
            .push((number, dir.join(&name)));
    }
    let hashes = "#".repeat(width.min(16));
    let patterns: Vec<String> = groups
        .keys()
        .map(|(p, e)| format!("{p}{hashes}.{e}"))
        .collect();
    let mut groups = groups.into_iter();
    match (groups.next(), groups.next()) {
        (None, _) => Err(Error::Invalid(format!(
            "mesh sequence {shown}: the folder holds no numbered .obj, .ply or .stl files"
        ))),
        (Some(_), Some(_)) => Err(Error::Invalid(format!(
            "mesh sequence {shown}: the folder holds more than one sequence ({}); name one as a pattern such as {}",
            patterns.join(", "),
            Path::new(&shown).join(&patterns[0]).display()
        ))),
        (Some(((prefix, ext), files)), None) => {
            let name = Path::new(&shown).join(format!("{prefix}{hashes}.{ext}"));
            checked_numbers(name.display().to_string(), files, ext, limits)
        }
    }
}

/// The frames a `####` pattern names.
fn find_by_pattern(pattern: &Path, limits: &Limits) -> Result<Found> {
    let shown = pattern.display().to_string();
    let bad = |rule: &str| Error::Invalid(format!("mesh sequence {shown}: {rule}"));
    let name = pattern
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| bad("names no file"))?;
    let start = name
        .find('#')
        .ok_or_else(|| bad("has no # for the frame number"))?;
    let count = name[start..].len() - name[start..].trim_start_matches('#').len();
    let (prefix, suffix) = (&name[..start], &name[start + count..]);
    if suffix.contains('#') {
        return Err(bad(
            "has more than one run of # (one frame number per name)",
        ));
    }
    let ext = suffix
        .rsplit_once('.')
        .map(|(_, e)| e.to_lowercase())
        .filter(|e| EXTENSIONS.contains(&e.as_str()))
        .ok_or_else(|| bad("must end in .obj, .ply or .stl"))?;
    let dir = match pattern.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(bad(&format!("no folder {}", dir.display())));
    }
    let cap = limits.keyframes.saturating_mul(4).max(1024);
    let mut files = Vec::new();
    for file in names_in(&dir, cap, &shown)? {
        let Some(digits) = file
            .strip_prefix(prefix)
            .and_then(|rest| rest.strip_suffix(suffix))
        else {
            continue;
        };
        let padded = digits.len() == count || (digits.len() > count && !digits.starts_with('0'));
        if padded && digits.bytes().all(|b| b.is_ascii_digit()) {
            let number = digits
                .parse::<u64>()
                .map_err(|_| bad(&format!("frame number too large in {file}")))?;
            files.push((number, dir.join(&file)));
        }
    }
    if files.is_empty() {
        return Err(bad(&format!(
            "no file matches (looked in {} for {prefix}{}{suffix})",
            dir.display(),
            "0".repeat(count)
        )));
    }
    checked_numbers(shown, files, ext, limits)
}

/// The frames sorted, refused when numbers repeat or skip, when there are
/// more than the keyframe limit, or when their bytes pass the input limit.
fn checked_numbers(
    name: String,
    mut files: Vec<(u64, PathBuf)>,
    ext: String,
    limits: &Limits,
) -> Result<Found> {
    files.sort();
    let bad = |rule: String| Error::Invalid(format!("mesh sequence {name}: {rule}"));
    for w in files.windows(2) {
        let ((a, pa), (b, pb)) = (&w[0], &w[1]);
        if a == b {
            return Err(bad(format!(
                "{} and {} are both frame {a}",
                pa.display(),
                pb.display()
            )));
        }
        if *b != a + 1 {
            let missing = if b - a == 2 {
                format!("frame {} is missing", a + 1)
            } else {
                format!("frames {} to {} are missing", a + 1, b - 1)
            };
            return Err(bad(format!(
                "{missing} (frames must be numbered without gaps; found {} to {a} and {b} to {})",
                files[0].0,
                files[files.len() - 1].0
            )));
        }
    }
    limits::check_count(
        files.len(),
        limits.keyframes,
        &format!("frames in mesh sequence {name}"),
        "KEYFRAMES",
    )?;
    let mut bytes = 0u64;
    for (_, path) in &files {
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
        bytes = bytes.saturating_add(meta.len());
    }
    if bytes > limits.input_bytes {
        return Err(limits::exceeded(
            &format!(
                "mesh sequence {name} is {} MB in all",
                bytes.div_ceil(1 << 20)
            ),
            format!("{} MB per input", limits.input_bytes >> 20),
            "INPUT_MB",
        ));
    }
    Ok(Found { name, files, ext })
}

/// Every frame's welded mesh, in order, within the triangle limit: the
/// first frame's count times the frames is refused before the rest are
/// read, then the frames are read in parallel batches, the total checked
/// after each.
fn read_frames(found: &Found, limits: &Limits) -> Result<Vec<TriMesh>> {
    use rayon::prelude::*;
    let read = |path: &PathBuf| -> Result<TriMesh> {
        let mesh = crate::mesh::formats::read_mesh_with(path, limits)?;
        if mesh.triangles.is_empty() {
            return Err(Error::Invalid(format!(
                "{}: a frame of mesh sequence {} has no triangles",
                path.display(),
                found.name
            )));
        }
        Ok(mesh)
    };
    let first = read(&found.files[0].1)?;
    let estimate = first.triangles.len().saturating_mul(found.files.len());
    limits::check_count(
        estimate,
        limits.triangles,
        &format!("triangles estimated over the frames of {}", found.name),
        "TRIANGLES",
    )?;
    let mut total = first.triangles.len();
    let mut frames = vec![first];
    for batch in found.files[1..].chunks(BATCH) {
        let read: Vec<Result<TriMesh>> = batch.par_iter().map(|(_, p)| read(p)).collect();
        for mesh in read {
            let mesh = mesh?;
            total = total.saturating_add(mesh.triangles.len());
            frames.push(mesh);
        }
        limits::check_count(
            total,
            limits.triangles,
            &format!("triangles over the frames of {} (or more)", found.name),
            "TRIANGLES",
        )?;
    }
    Ok(frames)
}

/// Whether two frames correspond: same vertex count, same triangles.
fn corresponds(a: &TriMesh, b: &TriMesh) -> bool {
    a.positions.len() == b.positions.len() && a.triangles == b.triangles
}

/// The parts' frame ranges (indices into the frames, inclusive): runs of
/// corresponding frames, each cut into pieces of at most [`CHUNK`] frames
/// that share their boundary frame.
fn chunks(frames: &[TriMesh]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=frames.len() {
        if i < frames.len() && corresponds(&frames[i - 1], &frames[i]) {
            continue;
        }
        let mut a = start;
        while i - a > CHUNK {
            out.push((a, a + CHUNK - 1));
            a += CHUNK - 1;
        }
        out.push((a, i - 1));
        start = i;
    }
    out
}

/// The scene of the frames: a part, node and mesh per chunk, one clip of
/// their weights (none for a single frame).
fn build(found: &Found, frames: Vec<TriMesh>, fps: f32) -> Scene {
    let at: Vec<FrameAt> = found
        .files
        .iter()
        .map(|&(number, _)| FrameAt {
            number,
            time: (number as f64 / f64::from(fps)) as f32,
        })
        .collect();
    let ranges = chunks(&frames);
    let spans = spans(&ranges, &at, fps);
    let mut scene = Scene {
        nodes: Vec::new(),
        meshes: Vec::new(),
        skins: Vec::new(),
        parts: Vec::new(),
        clips: Vec::new(),
        warnings: topology_warning(&ranges, &frames, &at)
            .into_iter()
            .collect(),
        source: source(found, at.len(), fps),
    };
    let mut channels = Vec::new();
    for (k, (&(a, b), span)) in ranges.iter().zip(spans).enumerate() {
        let name = match b > a {
            true => format!("frames {}-{}", at[a].number, at[b].number),
            false => format!("frame {}", at[a].number),
        };
        scene.nodes.push(Node {
            name: name.clone(),
            translation: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
            parent: None,
            children: Vec::new(),
            weights: None,
        });
        scene.meshes.push(run_mesh(&name, &frames[a..=b]));
        if b > a {
            channels.push(one_hot(k, &at[a..=b]));
        }
        scene.parts.push(Part {
            name,
            node: k,
            mesh: k,
            skin: None,
            span: Some(span),
        });
    }
    if at.len() > 1 {
        scene.clips.push(Clip {
            name: Path::new(&found.name)
                .file_name()
                .map_or(found.name.clone(), |n| n.to_string_lossy().into_owned()),
            channels,
            start: at[0].time,
            end: at[at.len() - 1].time,
        });
    }
    scene
}

/// What `inspect` and the report say was read.
fn source(found: &Found, frames: usize, fps: f32) -> Source {
    let first = found.files[0].0;
    let last = found.files[found.files.len() - 1].0;
    let mut converted = Vec::new();
    if found.ext == "stl" {
        converted
            .push("STL triangles welded into shared vertices (bit-identical positions)".into());
    }
    converted.push(format!("frame N at N / {fps} s"));
    Source {
        format: format!(
            "{} sequence {}: {frames} frames ({first} to {last}) at {fps} fps",
            found.ext.to_uppercase(),
            found.name
        ),
        converted,
    }
}

/// Each chunk's span: from the midpoint to the previous chunk's last frame
/// (or from its first frame, when the previous chunk ends on it), to the
/// next chunk's start; open at both ends of the sequence.
fn spans(ranges: &[(usize, usize)], at: &[FrameAt], fps: f32) -> Vec<Span> {
    let starts: Vec<f32> = ranges
        .iter()
        .enumerate()
        .map(|(k, &(a, _))| match k {
            0 => f32::NEG_INFINITY,
            _ if ranges[k - 1].1 == a => at[a].time,
            _ => 0.5 * (at[a - 1].time + at[a].time),
        })
        .collect();
    ranges
        .iter()
        .enumerate()
        .map(|(k, &(a, b))| Span {
            from: starts[k],
            to: starts.get(k + 1).copied().unwrap_or(f32::INFINITY),
            frames: at[a..=b].to_vec(),
            frame_rate: fps,
        })
        .collect()
}

/// A run's mesh: its first frame, closed, and a morph target per later
/// frame (that frame's positions less the first's).
fn run_mesh(name: &str, frames: &[TriMesh]) -> Mesh {
    let base = &frames[0];
    let v = |p: &[f32; 3]| Vec3::from_array(*p);
    let positions: Vec<Vec3> = base.positions.iter().map(v).collect();
    let targets = frames[1..]
        .iter()
        .map(|f| {
            f.positions
                .iter()
                .zip(&positions)
                .map(|(p, b)| v(p) - *b)
                .collect()
        })
        .collect();
    let mut triangles = base.triangles.clone();
    let repair = close(positions.len(), positions.len(), &mut triangles);
    Mesh {
        name: name.to_string(),
        influences: Vec::new(),
        default_weights: vec![0.0; frames.len() - 1],
        targets,
        positions,
        triangles,
        repair,
    }
}

/// The LINEAR weights channel of node `node` over `frames`: all zero at
/// the first (the mesh itself), target k - 1 alone at frame k.
fn one_hot(node: usize, frames: &[FrameAt]) -> Channel {
    let width = frames.len() - 1;
    let mut values = vec![0.0; frames.len() * width];
    for k in 1..frames.len() {
        values[k * width + k - 1] = 1.0;
    }
    Channel {
        node,
        property: Property::Weights,
        interpolation: Interpolation::Linear,
        times: frames.iter().map(|f| f.time).collect(),
        values,
        width,
    }
}

/// One warning naming the frames between which the topology changes.
fn topology_warning(
    ranges: &[(usize, usize)],
    frames: &[TriMesh],
    at: &[FrameAt],
) -> Option<String> {
    let changes: Vec<String> = ranges
        .windows(2)
        .filter(|w| w[0].1 != w[1].0)
        .map(|w| {
            let (a, b) = (w[0].1, w[1].0);
            format!(
                "{}->{} ({} -> {} vertices)",
                at[a].number,
                at[b].number,
                frames[a].positions.len(),
                frames[b].positions.len()
            )
        })
        .collect();
    if changes.is_empty() {
        return None;
    }
    let shown: Vec<&str> = changes.iter().take(8).map(String::as_str).collect();
    Some(format!(
        "the mesh changes {} time(s) between frames ({}{}): a time between such frames takes the nearer frame, and `elastic` cannot follow points across",
        changes.len(),
        shown.join(", "),
        if changes.len() > 8 { ", ..." } else { "" }
    ))
}

impl Scene {
    /// Whether part `part` exists at time `t` (always, but for a mesh
    /// sequence's runs outside their [`Span`]).
    pub fn present(&self, part: usize, t: f32) -> bool {
        self.parts[part].span.as_ref().is_none_or(|s| s.holds(t))
    }

    /// The parts as tracks, each the successive shapes of one object, in
    /// part order: a part without a span is a track alone; the parts with
    /// spans (a mesh sequence's runs, which tile time) are one track.
    pub fn tracks(&self) -> Vec<Vec<usize>> {
        let mut out: Vec<Vec<usize>> = Vec::new();
        let mut spanned: Option<usize> = None;
        for (i, p) in self.parts.iter().enumerate() {
            match (&p.span, spanned) {
                (None, _) => out.push(vec![i]),
                (Some(_), Some(k)) => out[k].push(i),
                (Some(_), None) => {
                    spanned = Some(out.len());
                    out.push(vec![i]);
                }
            }
        }
        out
    }

    /// The part of `track` that exists at `t`, if any.
    pub fn present_in(&self, track: &[usize], t: f32) -> Option<usize> {
        track.iter().copied().find(|&p| self.present(p, t))
    }

    /// The part that carries `part`'s points at time `t`: `part` itself
    /// when it exists then (or has no span), else the part of its track
    /// that exists at `t` when its mesh corresponds (the same vertex count
    /// and triangles: a long run cut into parts), else none.
    pub fn counterpart(&self, part: usize, t: f32) -> Option<usize> {
        if self.present(part, t) {
            return Some(part);
        }
        let q =
            (0..self.parts.len()).find(|&q| self.parts[q].span.is_some() && self.present(q, t))?;
        let (a, b) = (
            &self.meshes[self.parts[part].mesh],
            &self.meshes[self.parts[q].mesh],
        );
        (a.positions.len() == b.positions.len() && a.triangles == b.triangles).then_some(q)
    }

    /// `t`, or the nearest time at which `part` is posed on its own
    /// frames (its first or last frame's) when it does not exist at `t`.
    pub fn within_span(&self, part: usize, t: f32) -> f32 {
        match &self.parts[part].span {
            Some(s) if !s.holds(t) => {
                let (a, b) = s.frame_times();
                t.clamp(a, b)
            }
            _ => t,
        }
    }

    /// Why motion elasticity cannot follow the points of the parts that
    /// exist at `at` over `[from, to]`: the first frames in that window
    /// whose meshes do not correspond; `None` when they all do.
    pub fn uncorresponding(&self, at: f32, from: f32, to: f32) -> Option<String> {
        let track = self
            .tracks()
            .into_iter()
            .find(|t| self.parts[t[0]].span.is_some())?;
        let p = self.present_in(&track, at)?;
        let (a, b) = (from.min(at), to.max(at));
        for &q in &track {
            let s = self.parts[q].span.as_ref()?;
            let overlaps = s.from <= b && s.to > a;
            if overlaps && self.counterpart(p, a.max(s.from)) != Some(q) {
                let (mp, mq) = (
                    &self.meshes[self.parts[p].mesh],
                    &self.meshes[self.parts[q].mesh],
                );
                return Some(format!(
                    "`elastic` follows each point over its lag, from {a:.3} s to {b:.3} s, but the mesh sequence's {} ({} vertices) and {} ({} vertices) are not the same points (their vertex counts or triangles differ), so their points cannot be followed from one frame to the next; choose `at` and `stretch` within one run of frames (`futurist inspect` lists them) or use another technique",
                    self.parts[q].name,
                    mq.positions.len(),
                    self.parts[p].name,
                    mp.positions.len()
                ));
            }
        }
        None
    }
}

impl Scene {
    /// The report's words on copies of a mesh sequence at `times` that fell
    /// between two frames that do not correspond and took the nearer frame
    /// (at most one line; none for other scenes).
    pub fn nearest_frames(&self, times: impl IntoIterator<Item = f32>) -> Vec<String> {
        if self.parts.iter().all(|p| p.span.is_none()) {
            return Vec::new();
        }
        let mut taken: std::collections::BTreeSet<(u32, u64)> = Default::default();
        for t in times {
            let Some(p) = self
                .parts
                .iter()
                .position(|p| p.span.as_ref().is_some_and(|s| s.holds(t)))
            else {
                continue;
            };
            let s = self.parts[p].span.as_ref().expect("a span");
            let (first, last) = (s.frames[0], s.frames[s.frames.len() - 1]);
            // Before its first frame there is an earlier run (the first has
            // no start); after its last, a later one.
            let nearest = if t < first.time && s.from.is_finite() {
                Some(first.number)
            } else if t > last.time && s.to.is_finite() {
                Some(last.number)
            } else {
                None
            };
            if let Some(n) = nearest {
                // Times sort as their bits (they are not negative here, or
                // they sort among themselves as well as any order).
                taken.insert((t.to_bits(), n));
            }
        }
        if taken.is_empty() {
            return Vec::new();
        }
        let shown: Vec<String> = taken
            .iter()
            .take(12)
            .map(|&(t, n)| format!("{:.3} s took frame {n}", f32::from_bits(t)))
            .collect();
        vec![format!(
            "{} copies fell between mesh-sequence frames whose meshes differ and took the nearer frame: {}{}",
            taken.len(),
            shown.join(", "),
            if taken.len() > 12 { ", ..." } else { "" }
        )]
    }

    /// A mesh sequence's frames and runs, for `inspect`; none for other
    /// scenes.
    pub fn sequence_summary(&self) -> Option<SequenceSummary> {
        let spanned: Vec<usize> = (0..self.parts.len())
            .filter(|&p| self.parts[p].span.is_some())
            .collect();
        let span = |p: usize| self.parts[p].span.as_ref().expect("a span");
        let first = *spanned.first()?;
        let mut runs: Vec<RunSummary> = Vec::new();
        let mut frames = 0;
        for &p in &spanned {
            let s = span(p);
            let (a, b) = (s.frames[0].number, s.frames[s.frames.len() - 1].number);
            let m = &self.meshes[self.parts[p].mesh];
            match runs.last_mut() {
                // A long run cut into parts: the next starts on the last's frame.
                Some(r) if r.numbers[1] == a => {
                    r.numbers[1] = b;
                    r.parts.push(p);
                    frames += s.frames.len() - 1;
                }
                _ => {
                    runs.push(RunSummary {
                        numbers: [a, b],
                        vertices: m.positions.len(),
                        triangles: m.triangles.len(),
                        parts: vec![p],
                    });
                    frames += s.frames.len();
                }
            }
        }
        let last = runs.last().map_or(0, |r| r.numbers[1]);
        Some(SequenceSummary {
            frames,
            numbers: [span(first).frames[0].number, last],
            frame_rate: span(first).frame_rate,
            runs,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A triangle pair at height `y` (`extra`: one more vertex and triangle).
    fn frame(y: f32, extra: bool) -> TriMesh {
        let mut positions = vec![[0.0, y, 0.0], [1.0, y, 0.0], [0.0, y, 1.0], [1.0, y, 1.0]];
        let mut triangles = vec![[0, 1, 2], [2, 1, 3]];
        if extra {
            positions.push([2.0, y, 0.0]);
            triangles.push([1, 4, 3]);
        }
        TriMesh {
            positions,
            triangles,
        }
    }

    fn found(n: u64) -> Found {
        Found {
            name: "t_####.obj".into(),
            files: (0..n).map(|k| (k, PathBuf::new())).collect(),
            ext: "obj".into(),
        }
    }

    #[test]
    fn long_runs_are_cut_into_parts_that_share_a_frame_and_still_correspond() {
        // 600 corresponding frames, then 2 of another topology, at 10 fps.
        let mut frames: Vec<TriMesh> = (0..600).map(|k| frame(k as f32, false)).collect();
        frames.extend([frame(600.0, true), frame(601.0, true)]);
        assert_eq!(
            chunks(&frames),
            [(0, 255), (255, 510), (510, 599), (600, 601)]
        );
        let scene = build(&found(602), frames, 10.0);
        assert_eq!(scene.parts.len(), 4);
        assert!(scene.meshes.iter().all(|m| m.targets.len() < CHUNK));
        // Frame k at k / 10 s is at height k; between frames, linearly.
        for t in [0.0f32, 25.5, 25.55, 50.0, 59.9, 59.95] {
            let part = (0..4).find(|&p| scene.present(p, t)).unwrap();
            let pts = scene.posed_points(part, &scene.pose(Some(0), t));
            let want = if t < 59.95 { t * 10.0 } else { 600.0 };
            assert!(
                (pts[0].y - want).abs() < 1e-3,
                "t {t}: {} not {want}",
                pts[0].y
            );
        }
        // Elastic may follow points from part to part of one run, not across the change.
        assert_eq!(scene.counterpart(1, 20.0), Some(0));
        assert_eq!(scene.uncorresponding(26.0, 25.0, 26.0), None);
        assert_eq!(scene.counterpart(3, 59.0), None);
        let why = scene.uncorresponding(60.0, 59.5, 60.1).unwrap();
        assert!(
            why.contains("frames 510-599 (4 vertices) and frames 600-601 (5 vertices)"),
            "{why}"
        );
        // The report names copies that took a nearer frame, and only those.
        assert!(scene.nearest_frames([25.55, 59.9]).is_empty());
        let said = scene.nearest_frames([59.93, 59.97, 59.97]);
        assert!(
            said[0].starts_with("2 copies") && said[0].contains("59.970 s took frame 600"),
            "{said:?}"
        );
        let summary = scene.sequence_summary().unwrap();
        assert_eq!(summary.frames, 602);
        assert_eq!(summary.runs.len(), 2);
        assert_eq!(
            (summary.runs[0].numbers, summary.runs[0].parts.len()),
            ([0, 599], 3)
        );
    }
}
