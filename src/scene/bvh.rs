//! BVH motion capture: a skeleton and its motion, read into the same
//! [`Scene`] as glTF and given a body ([`super::body`]).
//!
//! Read: `HIERARCHY`, `ROOT`s with their `JOINT`s and `End Site`s, each
//! `OFFSET`, `CHANNELS` in any order of `X|Y|Zposition` and
//! `X|Y|Zrotation` (names case-insensitive); then `MOTION`, `Frames:`,
//! `Frame Time:` and one line of values per frame.
//!
//! The scene: a node per joint and per End Site (rest translation = its
//! `OFFSET`, rest rotation identity), in file order; one clip named after
//! the file's stem, keys at `k × Frame Time` seconds, LINEAR. A joint's
//! rotation channels compose in the order listed, intrinsically (`Zrotation
//! Xrotation Yrotation` is `Rz · Rx · Ry`, degrees); its position channels
//! replace the matching components of its translation (as Blender reads and
//! writes them). BVH has no units and is +Y up: coordinates are read as
//! metres and `size` fits the figure like any input; nothing is rotated.
//!
//! Guarantees: a refused file gives one line naming the file and the line
//! (a [`BvhError`]); nothing is allocated past the [`Limits`] (nodes, depth,
//! `Frames × channels` against the keyframe limit, checked before the
//! values are read; the body's triangles before it is built); the hierarchy
//! is read without recursion, so depth costs no stack. Every number is
//! finite and within ±[`MAX_VALUE`]; every frame line has exactly the
//! values the `CHANNELS` add up to; `Frame Time` is within
//! [`MIN_FRAME_TIME`]`..=`[`MAX_FRAME_TIME`] seconds.

use std::path::Path;

use glam::{Quat, Vec3};

use super::open::{ReadOptions, Source};
use super::{Channel, Clip, Interpolation, Node, Part, Property, Scene};
use crate::error::{Error, Result};
use crate::limits::{self, Limits};

/// Largest magnitude of any number in a BVH file (offsets, positions,
/// degrees).
pub const MAX_VALUE: f64 = 1e7;
/// Shortest `Frame Time` read (seconds): 100 000 frames per second.
pub const MIN_FRAME_TIME: f64 = 1e-5;
/// Longest `Frame Time` read (seconds).
pub const MAX_FRAME_TIME: f64 = 3600.0;

/// Why a BVH file cannot be read: the file, the line (1-based) when one is
/// to blame, and the rule it breaks, in one line: `walk.bvh: line 7: OFFSET
/// needs 3 numbers, found 2`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {}{rule}", path.display(), line.map_or(String::new(), |l| format!("line {l}: ")))]
pub struct BvhError {
    /// The file.
    pub path: Box<Path>,
    /// The line, counting from 1, or none when the file as a whole is to blame.
    pub line: Option<usize>,
    /// The rule broken, in words.
    pub rule: String,
}

/// A refusal before the file's name is known.
#[derive(Debug)]
pub(crate) struct Fail {
    line: Option<usize>,
    rule: String,
}

impl Fail {
    fn at(self, path: &Path) -> Error {
        Error::Bvh(Box::new(BvhError {
            path: path.into(),
            line: self.line,
            rule: self.rule,
        }))
    }
}

type Parse<T> = std::result::Result<T, Fail>;

fn fail<T>(line: usize, rule: impl Into<String>) -> Parse<T> {
    Err(Fail {
        line: Some(line),
        rule: rule.into(),
    })
}

/// A token from the file as an error shows it: escaped, at most 40 characters.
fn shown(t: &str) -> String {
    t.chars().take(40).flat_map(char::escape_default).collect()
}

/// One channel of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Chan {
    /// `Xposition` (0), `Yposition` (1), `Zposition` (2).
    Position(usize),
    /// `Xrotation` (0), `Yrotation` (1), `Zrotation` (2), degrees.
    Rotation(usize),
}

impl Chan {
    fn parse(t: &str) -> Option<Chan> {
        let t = t.to_ascii_lowercase();
        let axis = match t.as_bytes().first()? {
            b'x' => 0,
            b'y' => 1,
            b'z' => 2,
            _ => return None,
        };
        match &t[1..] {
            "position" => Some(Chan::Position(axis)),
            "rotation" => Some(Chan::Rotation(axis)),
            _ => None,
        }
    }
}

/// A ROOT, JOINT or End Site as read.
#[derive(Debug, Clone)]
pub(crate) struct Joint {
    pub name: String,
    pub parent: Option<usize>,
    pub offset: Option<Vec3>,
    pub channels: Option<Vec<Chan>>,
    pub end_site: bool,
    /// The line it starts on.
    pub line: usize,
}

/// The MOTION section.
#[derive(Debug, Clone)]
pub(crate) struct Motion {
    pub frames: usize,
    pub frame_time: f64,
    /// `frames × channels` values, frame by frame, in the CHANNELS' order.
    pub values: Vec<f32>,
}

/// A parsed file.
#[derive(Debug, Clone)]
pub(crate) struct Bvh {
    pub joints: Vec<Joint>,
    pub motion: Motion,
}

/// Tokens of the file, with the line each is on.
struct Cursor<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    line: usize,
    tokens: std::str::SplitWhitespace<'a>,
}

impl<'a> Cursor<'a> {
    fn new(text: &'a str) -> Self {
        Cursor {
            lines: text.lines().enumerate(),
            line: 1,
            tokens: "".split_whitespace(),
        }
    }

    /// The next token, over line ends.
    fn token(&mut self) -> Option<&'a str> {
        loop {
            if let Some(t) = self.tokens.next() {
                return Some(t);
            }
            let (i, l) = self.lines.next()?;
            self.line = i + 1;
            self.tokens = l.split_whitespace();
        }
    }

    /// The tokens left on the current line.
    fn rest(&mut self) -> Vec<&'a str> {
        self.tokens.by_ref().collect()
    }

    /// At most `n` more tokens of the current line.
    fn on_line(&mut self, n: usize) -> Vec<&'a str> {
        self.tokens.by_ref().take(n).collect()
    }

    /// The current line's tokens up to a `{` (taken too, and said), or all of them.
    fn up_to_brace(&mut self) -> (Vec<&'a str>, bool) {
        let mut words = Vec::new();
        for t in self.tokens.by_ref() {
            if t == "{" {
                return (words, true);
            }
            words.push(t);
        }
        (words, false)
    }

    /// The next line that is not blank, whole, with its number.
    fn line(&mut self) -> Option<(usize, &'a str)> {
        self.tokens = "".split_whitespace();
        loop {
            let (i, l) = self.lines.next()?;
            self.line = i + 1;
            if !l.trim().is_empty() {
                return Some((i + 1, l));
            }
        }
    }

    fn expect(&mut self, word: &str, after: &str) -> Parse<()> {
        match self.token() {
            Some(t) if t.eq_ignore_ascii_case(word) => Ok(()),
            Some(t) => fail(
                self.line,
                format!("expected '{word}' after {after}, found '{}'", shown(t)),
            ),
            None => fail(
                self.line,
                format!("the file ends where '{word}' should follow {after}"),
            ),
        }
    }
}

/// A number: finite and within ±[`MAX_VALUE`].
fn number(t: &str, line: usize, what: &str) -> Parse<f32> {
    let Ok(v) = t.parse::<f64>() else {
        return fail(line, format!("{what} '{}' is not a number", shown(t)));
    };
    if !v.is_finite() || v.abs() > MAX_VALUE {
        return fail(
            line,
            format!(
                "{what} '{}' is not a finite number within ±{MAX_VALUE:e}",
                shown(t)
            ),
        );
    }
    Ok(v as f32)
}

/// Parses a whole file (the text of it), within `limits`.
pub(crate) fn parse(text: &str, limits: &Limits) -> Parse<Bvh> {
    let mut c = Cursor::new(text);
    match c.token() {
        Some(t) if t.eq_ignore_ascii_case("HIERARCHY") => {}
        Some(t) => return fail(c.line, format!("expected HIERARCHY, found '{}'", shown(t))),
        None => return fail(c.line, "the file is empty: no HIERARCHY"),
    }
    let joints = hierarchy(&mut c, limits)?;
    let channels = joints
        .iter()
        .map(|j| j.channels.as_ref().map_or(0, Vec::len))
        .sum();
    let motion = motion(&mut c, channels, text.len(), limits)?;
    Ok(Bvh { joints, motion })
}

/// The joints of the HIERARCHY, up to and including the `MOTION` keyword.
fn hierarchy(c: &mut Cursor, limits: &Limits) -> Parse<Vec<Joint>> {
    let mut joints: Vec<Joint> = Vec::new();
    let mut open: Vec<usize> = Vec::new();
    loop {
        let Some(tok) = c.token() else {
            let rule = match open.last() {
                Some(&j) => format!(
                    "the file ends inside '{}': a '}}' is missing",
                    joints[j].name
                ),
                None => "the file ends before MOTION".to_string(),
            };
            return fail(c.line, rule);
        };
        let line = c.line;
        let key = tok.to_ascii_uppercase();
        match key.as_str() {
            "ROOT" | "JOINT" | "END" => open_joint(c, &key, &mut joints, &mut open, limits)?,
            "OFFSET" => read_offset(c, &mut joints, &open)?,
            "CHANNELS" => read_channels(c, &mut joints, &open)?,
            "}" => close_joint(line, &joints, &mut open)?,
            "MOTION" => {
                if let Some(&j) = open.last() {
                    let name = &joints[j].name;
                    return fail(line, format!("MOTION inside '{name}': a '}}' is missing"));
                }
                if joints.is_empty() {
                    return fail(line, "MOTION before any ROOT");
                }
                if let Some(t) = c.rest().first() {
                    return fail(line, format!("unexpected '{}' after MOTION", shown(t)));
                }
                return Ok(joints);
            }
            _ => {
                return fail(
                    line,
                    format!("unexpected '{}' in the HIERARCHY", shown(tok)),
                );
            }
        }
    }
}

/// `ROOT name {`, `JOINT name {` or `End Site {`: a new joint, opened.
fn open_joint(
    c: &mut Cursor,
    key: &str,
    joints: &mut Vec<Joint>,
    open: &mut Vec<usize>,
    limits: &Limits,
) -> Parse<()> {
    let line = c.line;
    let parent = open.last().copied();
    let end_site = key == "END";
    if let Some(p) = parent
        && joints[p].end_site
    {
        return fail(line, "an End Site holds only its OFFSET");
    }
    match (key, parent) {
        ("ROOT", Some(p)) => {
            let name = &joints[p].name;
            return fail(line, format!("ROOT inside '{name}': a '}}' is missing"));
        }
        ("JOINT" | "END", None) => {
            return fail(
                line,
                format!("{} outside any ROOT", key.replace("END", "End Site")),
            );
        }
        _ => {}
    }
    if end_site {
        c.expect("Site", "End")?;
    }
    let (words, braced) = c.up_to_brace();
    let name = match (end_site, parent) {
        (true, Some(p)) => format!("{}/End Site", joints[p].name),
        _ if words.is_empty() => return fail(line, format!("{key} needs a name")),
        _ => super::display_name(&words.join(" ")),
    };
    if end_site && !words.is_empty() {
        return fail(
            line,
            format!("unexpected '{}' after End Site", shown(words[0])),
        );
    }
    if !braced {
        c.expect("{", &name)?;
    }
    if joints.len() >= limits.nodes {
        let e = limits::exceeded("more joints and End Sites", limits.nodes, "NODES");
        return fail(line, e.to_string());
    }
    if open.len() >= limits.depth {
        let e = limits::exceeded(
            "joints nested deeper",
            format!("{} levels", limits.depth),
            "DEPTH",
        );
        return fail(line, e.to_string());
    }
    joints.push(Joint {
        name,
        parent,
        offset: None,
        channels: None,
        end_site,
        line,
    });
    open.push(joints.len() - 1);
    Ok(())
}

/// `OFFSET x y z` of the open joint.
fn read_offset(c: &mut Cursor, joints: &mut [Joint], open: &[usize]) -> Parse<()> {
    let line = c.line;
    let Some(&j) = open.last() else {
        return fail(line, "OFFSET outside any joint");
    };
    if joints[j].offset.is_some() {
        return fail(line, format!("a second OFFSET in '{}'", joints[j].name));
    }
    let words = c.on_line(3);
    if words.len() != 3 {
        return fail(
            line,
            format!("OFFSET needs 3 numbers, found {}", words.len()),
        );
    }
    let mut v = [0.0f32; 3];
    for (k, w) in words.iter().enumerate() {
        v[k] = number(w, line, "OFFSET")?;
    }
    joints[j].offset = Some(Vec3::from(v));
    Ok(())
}

/// `CHANNELS n name…` of the open joint (not an End Site).
fn read_channels(c: &mut Cursor, joints: &mut [Joint], open: &[usize]) -> Parse<()> {
    let line = c.line;
    let Some(&j) = open.last() else {
        return fail(line, "CHANNELS outside any joint");
    };
    if joints[j].end_site {
        return fail(line, "an End Site has no CHANNELS");
    }
    if joints[j].channels.is_some() {
        return fail(line, format!("a second CHANNELS in '{}'", joints[j].name));
    }
    let count = c.on_line(1);
    let n = match count.first().map(|w| w.parse::<usize>()) {
        Some(Ok(n)) if n <= 6 => n,
        Some(_) => {
            let w = shown(count[0]);
            return fail(
                line,
                format!("CHANNELS count '{w}' is not a whole number 0 to 6"),
            );
        }
        None => return fail(line, "CHANNELS needs a count"),
    };
    let words = c.on_line(n);
    if words.len() != n {
        let found = words.len();
        return fail(line, format!("CHANNELS {n} lists {found} channels"));
    }
    let mut chans = Vec::with_capacity(n);
    for w in &words {
        let Some(ch) = Chan::parse(w) else {
            return fail(
                line,
                format!("'{}' is not a channel (Xposition … Zrotation)", shown(w)),
            );
        };
        if chans.contains(&ch) {
            return fail(line, format!("CHANNELS lists '{}' twice", shown(w)));
        }
        chans.push(ch);
    }
    joints[j].channels = Some(chans);
    Ok(())
}

/// `}`: closes the open joint, which must have had what it needs.
fn close_joint(line: usize, joints: &[Joint], open: &mut Vec<usize>) -> Parse<()> {
    let Some(j) = open.pop() else {
        return fail(line, "'}' without a joint to close");
    };
    let joint = &joints[j];
    if joint.offset.is_none() {
        return fail(
            line,
            format!("'{}' (line {}) has no OFFSET", joint.name, joint.line),
        );
    }
    if !joint.end_site && joint.channels.is_none() {
        return fail(
            line,
            format!("'{}' (line {}) has no CHANNELS", joint.name, joint.line),
        );
    }
    Ok(())
}

/// A `Name: value` header line of the MOTION section.
fn header<'a>(c: &mut Cursor<'a>, name: &str) -> Parse<(usize, &'a str)> {
    let Some((line, text)) = c.line() else {
        return fail(c.line, format!("the file ends where '{name}:' should be"));
    };
    let t = text.trim();
    let value = t
        .get(..name.len())
        .filter(|head| head.eq_ignore_ascii_case(name))
        .and_then(|_| t[name.len()..].trim_start().strip_prefix(':'));
    match value {
        Some(v) => Ok((line, v.trim())),
        None => fail(line, format!("expected '{name}:', found '{}'", shown(t))),
    }
}

/// The MOTION section after its keyword: `channels` values per frame line.
fn motion(c: &mut Cursor, channels: usize, bytes: usize, limits: &Limits) -> Parse<Motion> {
    let (line, text) = header(c, "Frames")?;
    let frames = match text.parse::<u64>() {
        Ok(n) => usize::try_from(n).unwrap_or(usize::MAX),
        Err(_) if !text.is_empty() && text.bytes().all(|b| b.is_ascii_digit()) => usize::MAX,
        Err(_) => {
            return fail(
                line,
                format!("Frames '{}' is not a whole number", shown(text)),
            );
        }
    };
    let count = frames.saturating_mul(channels);
    if count > limits.keyframes {
        let what = format!("{frames} frames of {channels} channels are {count} values");
        return fail(
            line,
            limits::exceeded(&what, limits.keyframes, "KEYFRAMES").to_string(),
        );
    }
    let (line, text) = header(c, "Frame Time")?;
    let frame_time = match text.parse::<f64>() {
        Ok(t) if (MIN_FRAME_TIME..=MAX_FRAME_TIME).contains(&t) => t,
        _ => {
            let rule = format!(
                "Frame Time '{}' is not a number of seconds from {MIN_FRAME_TIME:e} to \
                 {MAX_FRAME_TIME}",
                shown(text)
            );
            return fail(line, rule);
        }
    };
    // Each value takes two bytes at least: the text bounds the allocation too.
    let mut values = Vec::with_capacity(count.min(bytes / 2));
    let mut read = 0;
    while read < frames && channels > 0 {
        let Some((line, text)) = c.line() else {
            let rule = format!("the file ends after {read} of the {frames} frames 'Frames:' says");
            return fail(c.line, rule);
        };
        let before = values.len();
        for w in text.split_whitespace() {
            if values.len() - before == channels {
                let rule =
                    format!("frame {read} has more than the {channels} values of the CHANNELS");
                return fail(line, rule);
            }
            values.push(number(w, line, "value")?);
        }
        let n = values.len() - before;
        if n != channels {
            let rule = format!("frame {read} has {n} values; the CHANNELS add up to {channels}");
            return fail(line, rule);
        }
        read += 1;
    }
    if let Some((line, _)) = c.line() {
        return fail(
            line,
            format!("more lines than the {frames} frames 'Frames:' says"),
        );
    }
    Ok(Motion {
        frames,
        frame_time,
        values,
    })
}

/// Whether `path` is read as BVH: its first word is `HIERARCHY`, or it is
/// named `.bvh` and does not start as glTF does (`glTF`, or a JSON object).
/// Only a regular file is looked into (a stream is not read twice).
pub(crate) fn is_bvh(path: &Path) -> bool {
    use std::io::Read;
    let mut head = Vec::new();
    if let Ok(f) = std::fs::File::open(path)
        && f.metadata().is_ok_and(|m| m.is_file())
    {
        let _ = f.take(256).read_to_end(&mut head);
    }
    let text = String::from_utf8_lossy(&head);
    let text = text.trim_start_matches('\u{feff}').trim_start();
    let first = text.split_whitespace().next().unwrap_or("");
    if first.eq_ignore_ascii_case("HIERARCHY") {
        return true;
    }
    let gltf = head.starts_with(b"glTF") || text.starts_with('{');
    !gltf && super::InputKind::of_name(path) == super::InputKind::Bvh
}

/// Reads the BVH file `path` into a scene with the body `options` ask for.
///
/// # Errors
/// The file cannot be read, breaks the format or a limit: one line naming
/// the file and the line.
pub(crate) fn read(path: &Path, options: &ReadOptions) -> Result<Scene> {
    let bytes = limits::read_input(path, &options.limits, None)?;
    let text = String::from_utf8_lossy(&bytes);
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let bvh = parse(text, &options.limits).map_err(|f| f.at(path))?;
    let stem = path.file_stem().map_or_else(
        || "take".to_string(),
        |s| super::display_name(&s.to_string_lossy()),
    );
    scene(&bvh, &stem, options).map_err(|f| f.at(path))
}

/// The scene of a parsed file: nodes, the clip, the body.
pub(crate) fn scene(bvh: &Bvh, stem: &str, options: &ReadOptions) -> Parse<Scene> {
    let mut nodes: Vec<Node> = bvh
        .joints
        .iter()
        .map(|j| Node {
            name: j.name.clone(),
            translation: j.offset.unwrap_or(Vec3::ZERO),
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
            parent: j.parent,
            children: Vec::new(),
            weights: None,
        })
        .collect();
    for i in 0..nodes.len() {
        if let Some(p) = nodes[i].parent {
            nodes[p].children.push(i);
        }
    }
    let joint: Vec<bool> = bvh.joints.iter().map(|j| !j.end_site).collect();
    let whole = |rule: String| Fail { line: None, rule };
    let built = super::body::build(&nodes, &joint, options.body, options.limb, &options.limits)
        .map_err(whole)?;
    let clip = clip(bvh, stem)?;
    let m = &bvh.motion;
    let joints = joint.iter().filter(|&&j| j).count();
    let source = Source {
        format: format!(
            "BVH motion capture, {}, {} at {} fps",
            plural(joints, "joint"),
            plural(m.frames, "frame"),
            fps(m.frame_time)
        ),
        converted: vec![
            "no units in BVH: lengths read as metres, the figure fitted by `size`".into(),
            "+Y up, as BVH is: nothing rotated".into(),
            built.words,
        ],
    };
    Ok(Scene {
        parts: vec![Part {
            name: stem.to_string(),
            node: 0,
            mesh: 0,
            skin: Some(0),
            span: None,
        }],
        nodes,
        meshes: vec![built.mesh],
        skins: vec![built.skin],
        clips: clip.into_iter().collect(),
        warnings: Vec::new(),
        source,
    })
}

/// `n thing` or `n things`.
fn plural(n: usize, thing: &str) -> String {
    if n == 1 {
        format!("1 {thing}")
    } else {
        format!("{n} {thing}s")
    }
}

/// Frames per second of `frame_time`, to two decimals, trailing zeros cut.
fn fps(frame_time: f64) -> String {
    let s = format!("{:.2}", 1.0 / frame_time);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A joint's rotation at one frame: its rotation channels composed in the
/// order listed (intrinsic), degrees.
pub(crate) fn rotation(chans: &[Chan], values: &[f32]) -> glam::DQuat {
    let axes = [glam::DVec3::X, glam::DVec3::Y, glam::DVec3::Z];
    chans
        .iter()
        .zip(values)
        .fold(glam::DQuat::IDENTITY, |q, (c, &v)| match *c {
            Chan::Rotation(a) => {
                q * glam::DQuat::from_axis_angle(axes[a], f64::from(v).to_radians())
            }
            Chan::Position(_) => q,
        })
}

/// The take: a translation channel per joint with position channels, a
/// rotation channel per joint with rotation channels; `None` without
/// frames or channels.
fn clip(bvh: &Bvh, name: &str) -> Parse<Option<Clip>> {
    let m = &bvh.motion;
    let chans = |j: &Joint| j.channels.clone().unwrap_or_default();
    let width: usize = bvh.joints.iter().map(|j| chans(j).len()).sum();
    if m.frames == 0 || width == 0 {
        return Ok(None);
    }
    let times: Vec<f32> = (0..m.frames)
        .map(|k| (k as f64 * m.frame_time) as f32)
        .collect();
    if times.windows(2).any(|w| w[1] <= w[0]) {
        let rule = format!(
            "Frame Time {} is too short for {} frames",
            m.frame_time, m.frames
        );
        return Err(Fail { line: None, rule });
    }
    let mut channels = Vec::new();
    let mut first = 0;
    for (node, j) in bvh.joints.iter().enumerate() {
        let cs = chans(j);
        let frame = |k: usize| &m.values[k * width + first..k * width + first + cs.len()];
        let channel = |property, values, width| Channel {
            node,
            property,
            interpolation: Interpolation::Linear,
            times: times.clone(),
            values,
            width,
        };
        if cs.iter().any(|c| matches!(c, Chan::Position(_))) {
            let offset = j.offset.unwrap_or(Vec3::ZERO).to_array();
            let mut values = Vec::with_capacity(3 * m.frames);
            for k in 0..m.frames {
                let mut t = offset;
                for (c, &v) in cs.iter().zip(frame(k)) {
                    if let Chan::Position(a) = *c {
                        t[a] = v;
                    }
                }
                values.extend(t);
            }
            channels.push(channel(Property::Translation, values, 3));
        }
        if cs.iter().any(|c| matches!(c, Chan::Rotation(_))) {
            let mut values = Vec::with_capacity(4 * m.frames);
            for k in 0..m.frames {
                values.extend(rotation(&cs, frame(k)).as_quat().normalize().to_array());
            }
            channels.push(channel(Property::Rotation, values, 4));
        }
        first += cs.len();
    }
    let end = times[times.len() - 1];
    Ok(Some(Clip {
        name: name.to_string(),
        channels,
        start: 0.0,
        end,
    }))
}
