//! The library's one error type. Every variant names the broken invariant and
//! the values involved, so the CLI can print it as a single line.
//!
//! Settings are named by their recipe keys (`count`, `bridge_radius`, …;
//! see [`crate::sculpt::recipe::Recipe`]), never by a command-line flag:
//! [`Error::describe`] lets a front end name them its own way (the CLI
//! says `--count`, `--bridge-radius`), and `Display` names them by key.
//!
//! Text the library hands over as words (warnings, print-check problems,
//! unit hints, [`Error::Invalid`]) names a setting as its key in backticks,
//! `` `min_wall` ``; [`name_settings`] lets a front end name those its own
//! way, as [`Error::describe`] does for errors.

use std::fmt::Write as _;
use std::path::PathBuf;

/// Everything that can go wrong in futurist's library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed.
    #[error("{}: {err}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        err: std::io::Error,
    },
    /// The glTF file is malformed or uses something futurist refuses.
    #[error("invalid glTF: {}{error}", file.as_ref().map_or(String::new(), |f| format!("{}: ", f.display())))]
    Gltf {
        /// The file, when the glTF was read from one.
        file: Option<PathBuf>,
        /// What is wrong with it.
        error: GltfError,
    },
    /// A setting breaks its rule (checked before any work; see
    /// [`crate::sculpt::Settings::validate`]).
    #[error("{}", self.describe(&|s| s.to_string()))]
    Setting {
        /// The setting, by its recipe key (`count`, `min_wall`, …).
        setting: &'static str,
        /// The rule it breaks.
        rule: Rule,
        /// The value it has, as given (empty when the rule names no value).
        value: String,
    },
    /// A recipe that cannot be read (see
    /// [`crate::sculpt::recipe::Recipe::from_toml`]).
    #[error(transparent)]
    Recipe(#[from] RecipeError),
    /// More of something than a limit allows. `needed` and `fixes` are
    /// phrases that name settings as `{key}` (see [`Error::describe`]).
    #[error("{}", self.describe(&|s| s.to_string()))]
    Limit {
        /// What the job would need, e.g. "24 copies".
        needed: String,
        /// The setting that holds the limit (`None`: a fixed limit).
        setting: Option<&'static str>,
        /// The limit.
        limit: u64,
        /// What would bring the job within it, e.g. "raise {max_copies}".
        fixes: &'static str,
    },
    /// The mesh cannot be reduced to `max_triangles` and stay printable.
    #[error("{}", self.describe(&|s| s.to_string()))]
    Reduce {
        /// The limit asked for.
        limit: usize,
        /// The fewest triangles of a printable try.
        smallest: usize,
    },
    /// The time range is empty or reversed.
    #[error("{}", self.describe(&|s| s.to_string()))]
    TimeRange {
        /// Start asked for (s).
        from: f32,
        /// End asked for (s).
        to: f32,
        /// The clip's start (s).
        start: f32,
        /// The clip's end (s).
        end: f32,
    },
    /// One placement of a composition is refused
    /// ([`crate::sculpt::place::compose_placed`]).
    #[error("{}", self.describe(&|s| s.to_string()))]
    Placement {
        /// Which (1-based).
        index: usize,
        /// Why.
        error: Box<Error>,
    },
    /// A mesh file (STL, 3MF, OBJ, PLY) that cannot be read
    /// ([`crate::mesh::formats::read_mesh`]).
    /// (Boxed: it is larger than the other variants.)
    #[error(transparent)]
    MeshRead(Box<MeshReadError>),
    /// A BVH motion capture file that cannot be read (boxed, as
    /// [`Error::MeshRead`]).
    #[error(transparent)]
    Bvh(Box<crate::scene::BvhError>),
    /// A request that cannot be satisfied (bad option value, unknown clip, …).
    #[error("{0}")]
    Invalid(String),
    /// The job would need more voxels than allowed (`max_voxels`).
    #[error("{}", self.describe(&|s| s.to_string()))]
    TooManyVoxels {
        /// Estimated narrow-band voxel count.
        estimated: u64,
        /// The limit in force.
        limit: u64,
    },
    /// OpenVDB threw an exception.
    #[error("OpenVDB: {0}")]
    Vdb(String),
    /// The job was cancelled (see [`crate::progress::Progress::cancel`]).
    #[error("cancelled")]
    Cancelled,
    /// The mesh failed the printability checks and was not written.
    #[error("mesh is not printable, not written: {0}")]
    NotPrintable(String),
}

/// The rule an [`Error::Setting`] breaks. Rules that name another setting
/// hold its recipe key.
#[derive(Debug, Clone, PartialEq)]
pub enum Rule {
    /// A finite number above zero.
    Positive,
    /// A finite number, zero or above.
    NonNegative,
    /// A whole number at least this.
    AtLeast(u64),
    /// A number in `lo..=hi`.
    Between(f64, f64),
    /// A number in `[0, 1)`.
    Fraction,
    /// A finite time in seconds.
    Time,
    /// A finite number.
    Finite,
    /// A positive number of seconds.
    PositiveSeconds,
    /// Cannot be given together with this other setting.
    Excludes(&'static str),
    /// Given without the setting it goes with (`base_thickness` without
    /// `base`).
    Requires(&'static str),
    /// Works only with these techniques (a phrase, e.g. "temporal or
    /// spatial"), not with the one chosen.
    Techniques {
        /// The techniques it works with.
        allowed: &'static str,
        /// The technique chosen.
        chosen: &'static str,
    },
    /// A value this setting cannot read: what it expects (e.g.
    /// "XxYxZ in millimetres, e.g. 220x220x250").
    Format(String),
    /// A value refused here: why, and the value to use instead.
    Refused {
        /// Why.
        why: &'static str,
        /// The value that works.
        instead: &'static str,
    },
    /// More than another setting allows (a fillet wider than the sculpture).
    PastSetting {
        /// The other setting, by recipe key.
        other: &'static str,
        /// Its value (mm).
        limit: f64,
        /// What it is, in words ("the sculpture's longest side").
        what: &'static str,
    },
    /// A dilation (mm) wider than the narrow band can hold at this voxel.
    BandTooWide {
        /// The dilation in voxels.
        voxels: f64,
        /// The voxel edge (mm).
        voxel: f64,
        /// The most voxels a band can hold for it.
        most: f64,
    },
}

/// Why a mesh file cannot be read: the file, its format, where in it, and
/// the rule it breaks. Its `Display` is one line, `FILE: [ENTRY: ][object
/// "NAME": ]WHERE RULE`, e.g. `cube.ply: vertex 3 (counting from 0, as its
/// triangles do) has a coordinate that is not a finite number (NaN, 0, 0)`
/// or `cube.obj: line 7: vertex needs x y z`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.line())]
pub struct MeshReadError {
    /// The file (empty while a reader works on bytes; the reading function
    /// sets it).
    pub path: Box<std::path::Path>,
    /// Its format (none: the extension names no mesh format).
    pub format: Option<crate::mesh::formats::MeshFormat>,
    /// The package part a 3MF's error is in (`3D/3dmodel.model`,
    /// `Metadata/Slic3r_PE_model.config`), or none.
    pub entry: Option<Box<str>>,
    /// The object or part, when the file holds several, or none.
    pub object: Option<Box<str>>,
    /// Where in the file or entry, when one place is to blame.
    pub at: Option<At>,
    /// The rule broken, in words: a sentence after a prefix place (`line
    /// 7: vertex needs x y z`), the rest of one after a subject place
    /// (`face 4 refers past the 8 vertices`).
    pub rule: String,
}

/// A place in a mesh file, as [`MeshReadError`] names it.
#[derive(Debug, Clone, PartialEq)]
pub enum At {
    /// A byte offset into the file, or into the 3MF package part named.
    Byte(u64),
    /// A line of a text format or header, from 1.
    Line(usize),
    /// An XML element, by the start of its tag (`<item objectid="1"…`).
    Element(String),
    /// A vertex, counted as the format's faces count them: from 1 in OBJ
    /// (`from_one`), from 0 elsewhere.
    Vertex {
        /// Its index.
        index: usize,
        /// Whether the index counts from 1.
        from_one: bool,
    },
    /// A corner of an STL facet, both counted from 1.
    Corner {
        /// The facet.
        facet: usize,
        /// The corner, 1 to 3.
        corner: usize,
    },
    /// A face as the file writes it (a triangle or polygon), counted from 0.
    Face(usize),
    /// A triangle as read (polygons split into fans, parts one after the
    /// other), counted from 0.
    Triangle(usize),
}

impl std::fmt::Display for At {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            At::Byte(n) => write!(f, "byte {n}"),
            At::Line(n) => write!(f, "line {n}"),
            At::Element(tag) => write!(f, "{tag}>"),
            At::Vertex {
                index,
                from_one: true,
            } => write!(f, "vertex {index} (counting from 1, as OBJ faces do)"),
            At::Vertex { index, .. } => {
                write!(f, "vertex {index} (counting from 0, as its triangles do)")
            }
            At::Corner { facet, corner } => write!(f, "facet {facet} corner {corner}"),
            At::Face(n) => write!(f, "face {n}"),
            At::Triangle(n) => write!(f, "triangle {n}"),
        }
    }
}

impl At {
    /// Whether the place is the subject of the rule's sentence (`vertex 3
    /// has …`) rather than a prefix before it (`line 7: …`).
    fn is_subject(&self) -> bool {
        matches!(
            self,
            At::Vertex { .. } | At::Corner { .. } | At::Face(_) | At::Triangle(_)
        )
    }
}

impl MeshReadError {
    /// A rule broken in a file of `format`, not yet placed.
    pub fn new(format: Option<crate::mesh::formats::MeshFormat>, rule: impl Into<String>) -> Self {
        MeshReadError {
            path: PathBuf::new().into_boxed_path(),
            format,
            entry: None,
            object: None,
            at: None,
            rule: rule.into(),
        }
    }

    /// The same, at `at`.
    #[must_use]
    pub fn at(mut self, at: At) -> Self {
        self.at = Some(at);
        self
    }

    /// The same, in package part `entry`.
    #[must_use]
    pub fn entry(mut self, entry: impl Into<String>) -> Self {
        self.entry = Some(entry.into().into_boxed_str());
        self
    }

    /// The same, in object or part `object`.
    #[must_use]
    pub fn object(mut self, object: impl Into<String>) -> Self {
        self.object = Some(object.into().into_boxed_str());
        self
    }

    /// The same, in file `path`.
    #[must_use]
    pub fn path(mut self, path: impl Into<PathBuf>) -> Self {
        self.path = path.into().into_boxed_path();
        self
    }

    /// The one line `Display` gives.
    fn line(&self) -> String {
        let mut s = String::new();
        if !self.path.as_os_str().is_empty() {
            let _ = write!(s, "{}: ", self.path.display());
        }
        if let Some(e) = &self.entry {
            let _ = write!(s, "{e}: ");
        }
        if let Some(o) = &self.object {
            let _ = write!(s, "object {o:?}: ");
        }
        match &self.at {
            Some(at) if at.is_subject() => {
                let _ = write!(s, "{at} ");
            }
            Some(at) => {
                let _ = write!(s, "{at}: ");
            }
            None => {}
        }
        s.push_str(&self.rule);
        s
    }
}

/// What is wrong with a glTF file, with the indices and values involved
/// (as the gltf crate's own `BufferLength { buffer, expected, actual }`).
/// `what` fields name an accessor in context, e.g. "accessor 3 (POSITION of
/// mesh 'body')".
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GltfError {
    /// A buffer holds fewer bytes than it declares.
    #[error("buffer {buffer} has {actual} bytes, declares {expected}")]
    BufferLength {
        /// Buffer index.
        buffer: usize,
        /// Declared byte length.
        expected: usize,
        /// Bytes there are.
        actual: usize,
    },
    /// A bufferView reaches past the end of its buffer.
    #[error(
        "bufferView {view} (offset {offset}, length {length}) runs past buffer {buffer} ({buffer_length} bytes)"
    )]
    ViewPastBuffer {
        /// BufferView index.
        view: usize,
        /// Its byte offset.
        offset: usize,
        /// Its byte length.
        length: usize,
        /// Buffer index.
        buffer: usize,
        /// The buffer's length.
        buffer_length: usize,
    },
    /// An accessor's elements reach past the end of its bufferView.
    #[error(
        "{what}: {count} elements of {element} bytes at offset {offset} (stride {stride}) run past bufferView {view} ({view_length} bytes)"
    )]
    AccessorPastView {
        /// The accessor.
        what: String,
        /// Elements.
        count: usize,
        /// Bytes per element.
        element: usize,
        /// Byte offset in the view.
        offset: usize,
        /// Byte stride.
        stride: usize,
        /// BufferView index.
        view: usize,
        /// The view's length.
        view_length: usize,
    },
    /// An accessor's indices reach past the end of its bufferView.
    #[error(
        "accessor {accessor}: {count} indices run past bufferView {view} ({view_length} bytes)"
    )]
    IndicesPastView {
        /// Accessor index.
        accessor: usize,
        /// Indices.
        count: usize,
        /// BufferView index.
        view: usize,
        /// The view's length.
        view_length: usize,
    },
    /// A byte stride smaller than one element.
    #[error("{what}: byteStride {stride} is smaller than an element ({element} bytes)")]
    Stride {
        /// The accessor.
        what: String,
        /// Its stride.
        stride: usize,
        /// Bytes per element.
        element: usize,
    },
    /// An accessor of the wrong type (`VEC3` where `VEC4` is needed).
    #[error("{what}: type {found} where {expected} was expected")]
    AccessorType {
        /// The accessor.
        what: String,
        /// Its type.
        found: String,
        /// The types that would do.
        expected: String,
    },
    /// Indices that are not unsigned integer scalars.
    #[error(
        "accessor {accessor}: indices must be unsigned integer scalars, not {component} {dimensions}"
    )]
    IndexType {
        /// Accessor index.
        accessor: usize,
        /// Its component type.
        component: String,
        /// Its type.
        dimensions: String,
    },
    /// A vertex index past the vertices there are.
    #[error("accessor {accessor}: index {index} out of range ({vertices} vertices)")]
    IndexOutOfRange {
        /// Accessor index.
        accessor: usize,
        /// The index.
        index: u32,
        /// Vertices there are.
        vertices: usize,
    },
    /// A sparse index past the accessor's elements.
    #[error("{what}: sparse index {index} out of range ({count} elements)")]
    SparseIndex {
        /// The accessor.
        what: String,
        /// The index.
        index: usize,
        /// Elements.
        count: usize,
    },
    /// A value that is not finite.
    #[error("{what}: element {element} is not finite ({value})")]
    NotFinite {
        /// The accessor.
        what: String,
        /// Element index.
        element: usize,
        /// The value.
        value: f32,
    },
    /// A node with a transform that is not finite.
    #[error("node {node} ('{name}') has a non-finite transform")]
    NodeTransform {
        /// Node index.
        node: usize,
        /// Its name.
        name: String,
    },
    /// A node that is the child of two nodes.
    #[error("node {node} has two parents ({first} and {second})")]
    TwoParents {
        /// Node index.
        node: usize,
        /// One parent.
        first: usize,
        /// The other.
        second: usize,
    },
    /// The node hierarchy loops.
    #[error("node hierarchy has a cycle through node {node}")]
    Cycle {
        /// A node on the cycle.
        node: usize,
    },
    /// A skin naming a node that does not exist.
    #[error("skin {skin} names node {node}, which does not exist")]
    SkinNode {
        /// Skin index.
        skin: usize,
        /// The node it names.
        node: usize,
    },
    /// A skin with a different number of inverse bind matrices and joints.
    #[error("skin {skin}: {matrices} inverse bind matrices for {joints} joints")]
    InverseBindMatrices {
        /// Skin index.
        skin: usize,
        /// Matrices.
        matrices: usize,
        /// Joints.
        joints: usize,
    },
    /// A vertex weighted to a joint its skin does not have.
    #[error("mesh '{mesh}' uses joint {joint} but skin {skin} has {joints} joints")]
    JointOutOfRange {
        /// Mesh name.
        mesh: String,
        /// The joint.
        joint: usize,
        /// Skin index.
        skin: usize,
        /// Joints the skin has.
        joints: usize,
    },
    /// An animation channel targeting a node that does not exist.
    #[error("clip '{clip}': channel targets missing node {node}")]
    ChannelNode {
        /// Clip name.
        clip: String,
        /// The node.
        node: usize,
    },
    /// A file shorter than the 12-byte GLB header.
    #[error("truncated GLB: {length} bytes, the header alone needs 12")]
    GlbTooShort {
        /// The file's length.
        length: usize,
    },
    /// A GLB container version other than 2.
    #[error("GLB version {version}: futurist reads glTF 2.0 (GLB version 2)")]
    GlbVersion {
        /// The version in the header.
        version: u32,
    },
    /// A GLB header whose length is not the file's.
    #[error("{}", glb_length(*declared, *actual))]
    GlbLength {
        /// The length the header declares.
        declared: usize,
        /// The file's length.
        actual: usize,
    },
    /// Fewer bytes left than a chunk header needs.
    #[error("GLB chunk {chunk} at byte {at}: {left} bytes left, a chunk header needs 8")]
    GlbChunkHeader {
        /// Chunk index.
        chunk: usize,
        /// Where it starts.
        at: usize,
        /// Bytes left in the file.
        left: usize,
    },
    /// A chunk declaring more bytes than follow it.
    #[error("GLB chunk {chunk} ({kind}) declares {declared} bytes, only {left} follow")]
    GlbChunkLength {
        /// Chunk index.
        chunk: usize,
        /// Its type, as printed (`JSON`, `BIN`, or its bytes).
        kind: String,
        /// Its declared length.
        declared: usize,
        /// Bytes after its header.
        left: usize,
    },
    /// A GLB with nothing after its header.
    #[error("GLB has no chunks (a JSON chunk must follow the header)")]
    GlbNoChunks,
    /// A GLB whose first chunk is not JSON.
    #[error("GLB's first chunk is {kind}, it must be JSON")]
    GlbFirstChunk {
        /// Its type, as printed.
        kind: String,
    },
    /// A second JSON chunk.
    #[error("GLB chunk {chunk} is a second JSON chunk")]
    GlbSecondJson {
        /// Chunk index.
        chunk: usize,
    },
    /// A BIN chunk after the second.
    #[error("GLB chunk {chunk} is BIN: only the second chunk may be BIN")]
    GlbLateBin {
        /// Chunk index.
        chunk: usize,
    },
    /// JSON that is not JSON, or not of glTF's shape (serde_json's message).
    #[error("JSON: {0}")]
    Json(String),
    /// The JSON's top level is not an object.
    #[error("the JSON is {found}, a glTF file is an object")]
    NotAnObject {
        /// What it is, as shown.
        found: String,
    },
    /// A top-level array that is not an array.
    #[error("{name} must be an array, got {found}")]
    NotAnArray {
        /// Its name (`nodes`, `meshes`, …).
        name: String,
        /// What it is, as shown.
        found: String,
    },
    /// An index that is not a whole number.
    #[error("{path} must be an index (a whole number from 0), got {found}")]
    NotAnIndex {
        /// Where, as a JSON path (`nodes[2].mesh`).
        path: String,
        /// What it is, as shown.
        found: String,
    },
    /// An index beyond 32 bits.
    #[error("{path} is {index}, beyond the largest glTF index ({})", u32::MAX)]
    IndexTooLarge {
        /// Where, as a JSON path.
        path: String,
        /// The index.
        index: u64,
    },
    /// An index past the array it points into.
    #[error("{}", index_past(path, *index, *len, noun))]
    IndexPastArray {
        /// Where, as a JSON path.
        path: String,
        /// The index.
        index: u64,
        /// The array's length.
        len: usize,
        /// What the array holds (`node`, `animation sampler`).
        noun: String,
    },
    /// A sampler interpolation glTF does not have.
    #[error(
        "animations[{animation}].samplers[{sampler}].interpolation is {found}; glTF has LINEAR, STEP and CUBICSPLINE"
    )]
    Interpolation {
        /// Animation index.
        animation: usize,
        /// Sampler index.
        sampler: usize,
        /// What it is, as shown.
        found: String,
    },
    /// A channel target path futurist does not animate.
    #[error(
        "animations[{animation}].channels[{channel}].target.path is {found}; futurist animates translation, rotation, scale and weights"
    )]
    TargetPath {
        /// Animation index.
        animation: usize,
        /// Channel index.
        channel: usize,
        /// What it is, as shown.
        found: String,
    },
    /// An `EXT_meshopt_compression` bufferView that is malformed or does not
    /// decode.
    #[error("bufferView {view} (EXT_meshopt_compression): {problem}")]
    Meshopt {
        /// The bufferView.
        view: usize,
        /// What is wrong.
        problem: String,
    },
    /// A `KHR_draco_mesh_compression` primitive that is malformed or does not
    /// decode.
    #[error("mesh {mesh} primitive {primitive} (KHR_draco_mesh_compression): {problem}")]
    Draco {
        /// Mesh index.
        mesh: usize,
        /// Primitive index in the mesh.
        primitive: usize,
        /// What is wrong.
        problem: String,
    },
    /// A `%` in a URI not followed by two hex digits.
    #[error("bad %-escape in URI {uri:?}")]
    UriEscape {
        /// The URI.
        uri: String,
    },
    /// A URI whose %-escapes decode to bytes that are not UTF-8.
    #[error("URI is not UTF-8 after decoding: {uri:?}")]
    UriNotUtf8 {
        /// The URI.
        uri: String,
    },
    /// A buffer URI with a scheme other than `data:`.
    #[error("buffer URI {uri:?}: only relative paths and data: URIs are allowed")]
    UriScheme {
        /// The URI.
        uri: String,
    },
    /// A buffer URI that is absolute or climbs out with `..`.
    #[error("buffer URI {uri:?} leaves the input's folder (absolute paths and '..' are refused)")]
    UriLeavesFolder {
        /// The URI.
        uri: String,
    },
    /// An external buffer in a glTF read from no folder (bytes or a stream).
    #[error("buffer {buffer} is an external file ({uri:?}) but no folder was given")]
    ExternalWithoutFolder {
        /// Buffer index.
        buffer: usize,
        /// Its URI.
        uri: String,
    },
    /// An external buffer that could not be read.
    #[error("buffer {buffer} ({}): {cause}", path.display())]
    BufferFile {
        /// Buffer index.
        buffer: usize,
        /// The file.
        path: PathBuf,
        /// Why, in words.
        cause: String,
    },
    /// A buffer naming the BIN chunk of a file that has none.
    #[error("buffer {buffer} refers to a GLB BIN chunk the file does not have")]
    MissingBin {
        /// Buffer index.
        buffer: usize,
    },
    /// A `data:` URI without a comma.
    #[error("buffer {buffer}: malformed data: URI")]
    DataUri {
        /// Buffer index.
        buffer: usize,
    },
    /// A `data:` URI that is not base64.
    #[error("buffer {buffer}: data: URI is not base64")]
    DataUriNotBase64 {
        /// Buffer index.
        buffer: usize,
    },
    /// A `data:` URI whose base64 does not decode.
    #[error("buffer {buffer}: bad base64: {error}")]
    Base64 {
        /// Buffer index.
        buffer: usize,
        /// The decoder's message.
        error: String,
    },
    /// A MAT2 or MAT3 accessor where futurist reads none.
    #[error("{what}: MAT2/MAT3 accessors are not used by futurist")]
    MatrixAccessor {
        /// The accessor.
        what: String,
    },
    /// An accessor without a bufferView declaring more zeros than futurist fills.
    #[error(
        "{what} has no bufferView and declares {count} elements (all zeros until sparse values replace some); futurist fills at most {most} per accessor"
    )]
    TooManyZeros {
        /// The accessor.
        what: String,
        /// Elements it declares.
        count: usize,
        /// The most futurist fills.
        most: usize,
    },
    /// An accessor that read a different number of values than it declares.
    #[error("{what}: read {read} values, expected {expected}")]
    ValueCount {
        /// The accessor.
        what: String,
        /// Values read.
        read: usize,
        /// Values declared.
        expected: usize,
    },
    /// Indices without a bufferView.
    #[error("accessor {accessor}: indices without a bufferView")]
    IndicesWithoutView {
        /// Accessor index.
        accessor: usize,
    },
    /// A mesh whose default morph weights are not finite.
    #[error("mesh '{mesh}' has non-finite default weights")]
    DefaultWeights {
        /// Mesh name.
        mesh: String,
    },
    /// A triangle primitive without positions.
    #[error("mesh '{mesh}' primitive {primitive} has no POSITION")]
    NoPosition {
        /// Mesh name.
        mesh: String,
        /// Primitive index.
        primitive: usize,
    },
    /// Joints or weights for a different number of vertices than POSITION.
    #[error(
        "mesh '{mesh}' primitive {primitive}: JOINTS_{set}/WEIGHTS_{set} have {joints}/{weights} vertices, POSITION has {vertices}"
    )]
    SkinVertices {
        /// Mesh name.
        mesh: String,
        /// Primitive index.
        primitive: usize,
        /// The attribute set (`JOINTS_0`: 0).
        set: u32,
        /// Vertices JOINTS has.
        joints: usize,
        /// Vertices WEIGHTS has.
        weights: usize,
        /// Vertices POSITION has.
        vertices: usize,
    },
    /// Primitives of one mesh with different numbers of morph targets.
    #[error("mesh '{mesh}': primitives have different morph target counts ({first} and {other})")]
    MorphTargetCounts {
        /// Mesh name.
        mesh: String,
        /// Targets of the primitives before.
        first: usize,
        /// Targets of this one.
        other: usize,
    },
    /// A morph target with a different number of deltas than vertices.
    #[error("mesh '{mesh}' morph target {target}: {deltas} deltas for {vertices} vertices")]
    MorphDeltas {
        /// Mesh name.
        mesh: String,
        /// Target index.
        target: usize,
        /// Deltas it has.
        deltas: usize,
        /// Vertices of the primitive.
        vertices: usize,
    },
    /// An animation sampler with a different number of values than its keys need.
    #[error(
        "clip '{clip}': sampler for node {node} {property} has {values} values for {keys} keys (expected {expected})"
    )]
    KeyValues {
        /// Clip name.
        clip: String,
        /// The node animated.
        node: usize,
        /// What is animated (`Translation`, `Weights`, …).
        property: String,
        /// Values there are.
        values: usize,
        /// Keys there are.
        keys: usize,
        /// Values the keys need.
        expected: usize,
    },
    /// An animation sampler without keys.
    #[error("clip '{clip}': a sampler has no keys")]
    NoKeys {
        /// Clip name.
        clip: String,
    },
    /// Key times that do not increase.
    #[error("clip '{clip}': key times must increase, but key {key} is {time} after {previous}")]
    KeyTimes {
        /// Clip name.
        clip: String,
        /// The key (its index).
        key: usize,
        /// Its time (s).
        time: f32,
        /// The time of the key before (s).
        previous: f32,
    },
    /// A rule of the glTF 2.0 specification the file breaks, as the Khronos
    /// glTF-Validator reports it (see `scene::checks`).
    #[error("{path}: {rule}")]
    Spec {
        /// Where, as a JSON path (`accessors[3].count`).
        path: String,
        /// What is wrong there.
        rule: String,
    },
    /// The gltf crate's own message.
    #[error("{0}")]
    Other(String),
}

/// Why a recipe could not be read. `line` is the line of the recipe text
/// the problem is on (0 when the recipe came without its text).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecipeError {
    /// The text is not TOML (the toml crate's message).
    #[error("{}{message}", at_line(*line))]
    Syntax {
        /// Line.
        line: usize,
        /// The parser's message.
        message: String,
    },
    /// A key that names no setting.
    #[error(
        "{}unknown key '{key}' (a recipe's keys are the settings' names, e.g. count, spacing_rel)",
        at_line(*line)
    )]
    UnknownKey {
        /// The key.
        key: String,
        /// Line.
        line: usize,
    },
    /// A value of the wrong kind for its key.
    #[error("{}'{key}': {message}", at_line(*line))]
    BadValue {
        /// The key.
        key: String,
        /// Line.
        line: usize,
        /// What is wrong with the value.
        message: String,
    },
    /// A placement key (`offset`, `rotate_z`, `scale_by`) in a recipe that
    /// places nothing, or `place` inside a `[[place]]` table.
    #[error(
        "{}'{key}' belongs in a [[place]] table of a composition",
        at_line(*line)
    )]
    Misplaced {
        /// The key.
        key: String,
        /// Line.
        line: usize,
    },
    /// A key the recipe must give for what is asked of it.
    #[error("the recipe gives no {key}")]
    Missing {
        /// The key (`input`, `output`).
        key: &'static str,
    },
}

fn glb_length(declared: usize, actual: usize) -> String {
    if declared > actual {
        format!("truncated GLB: header declares {declared} bytes, file has {actual}")
    } else {
        format!(
            "GLB header declares {declared} bytes but the file has {actual} ({} bytes after the end)",
            actual - declared
        )
    }
}

fn index_past(path: &str, index: u64, len: usize, noun: &str) -> String {
    match len {
        0 => format!("{path} is {index}, but the file has no {noun}s"),
        1 => format!("{path} is {index}, but there is only 1 {noun} (index 0)"),
        _ => format!(
            "{path} is {index}, but there are only {len} {noun}s (0 to {})",
            len - 1
        ),
    }
}

fn at_line(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!("line {line}: ")
    }
}

/// Result alias for the library.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// [`Error::Setting`] for `setting`, whose value is `value`.
    pub(crate) fn setting(
        setting: &'static str,
        rule: Rule,
        value: impl std::fmt::Display,
    ) -> Self {
        Error::Setting {
            setting,
            rule,
            value: value.to_string(),
        }
    }

    /// [`Error::Limit`] of `max_copies`: the job `needed` more copies (or
    /// stamps, or samples) than `limit`; `fixes` says what would bring it
    /// within.
    pub(crate) fn max_copies(needed: impl Into<String>, limit: usize, fixes: &'static str) -> Self {
        Error::Limit {
            needed: needed.into(),
            setting: Some("max_copies"),
            limit: limit as u64,
            fixes,
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            err: source,
        }
    }

    /// The one-line message, with every setting named by `name` (given a
    /// recipe key such as `min_wall`, a front end returns what its users
    /// type, e.g. `--min-wall`). `Display` is this with the keys as they are.
    pub fn describe(&self, name: &dyn Fn(&str) -> String) -> String {
        match self {
            Error::Setting {
                setting,
                rule,
                value,
            } => describe_rule(&name(setting), rule, value, name),
            Error::TooManyVoxels { estimated, limit } => format!(
                "this sculpture needs about {estimated} voxels, more than {} {limit}; \
                 lower {}, raise {}, or raise {}",
                name("max_voxels"),
                name("resolution"),
                name("voxel"),
                name("max_voxels")
            ),
            Error::Limit {
                needed,
                setting,
                limit,
                fixes,
            } => format!(
                "{}: more than {}{limit}; {}",
                fill(needed, name),
                setting.map_or(String::new(), |s| name(s) + " "),
                fill(fixes, name)
            ),
            Error::Reduce { limit, smallest } => format!(
                "cannot reduce the mesh to {} {limit} within {} and keep it printable \
                 (smallest printable try: {smallest} triangles); raise {} or {}, or lower {}",
                name("max_triangles"),
                name("tolerance"),
                name("max_triangles"),
                name("tolerance"),
                name("resolution")
            ),
            Error::TimeRange {
                from,
                to,
                start,
                end,
            } => format!(
                "time range {} {from} {} {to} is empty or reversed (clip runs {start}..{end} s)",
                name("from"),
                name("to")
            ),
            Error::Placement { index, error } => {
                format!("place {index}: {}", error.describe(name))
            }
            // The library's own words; the parsers' and crates' messages
            // (`Recipe`, `Gltf`, …) keep their backticks as they are.
            Error::Invalid(_) | Error::NotPrintable(_) => name_settings(&self.to_string(), name),
            other => other.to_string(),
        }
    }
}

/// `text` with every setting it names as `` `key` `` (a lowercase recipe
/// key, or a setting of `check`/`render` such as `units`) named by `name`:
/// the words of a warning, a print-check problem or a hint as a front end
/// says them (the CLI: `` `min_wall` `` -> `--min-wall`). Other text in
/// backticks is passed to `name` too; a namer returns it as it came
/// (`` `key` ``) for words it does not know.
pub fn name_settings(text: &str, name: &dyn Fn(&str) -> String) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(open) = rest.find('`') {
        let after = &rest[open + 1..];
        let Some(close) = after.find('`') else {
            break;
        };
        let word = &after[..close];
        out.push_str(&rest[..open]);
        let is_key = word.starts_with(|c: char| c.is_ascii_lowercase())
            && word
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
        if is_key {
            out.push_str(&name(word));
            rest = &after[close + 1..];
        } else {
            out.push('`');
            rest = after;
        }
    }
    out.push_str(rest);
    out
}

/// `text` with every `{key}` named by `name`.
pub fn fill(text: &str, name: &dyn Fn(&str) -> String) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(open) = rest.find('{') {
        let Some(close) = rest[open..].find('}') else {
            break;
        };
        out.push_str(&rest[..open]);
        out.push_str(&name(&rest[open + 1..open + close]));
        rest = &rest[open + close + 1..];
    }
    out.push_str(rest);
    out
}

/// `{setting} {rule}` in words.
fn describe_rule(setting: &str, rule: &Rule, value: &str, name: &dyn Fn(&str) -> String) -> String {
    let mut s = String::from(setting);
    let _ = match rule {
        Rule::Positive => write!(s, " must be positive, got {value}"),
        Rule::NonNegative => write!(s, " must be zero or positive, got {value}"),
        Rule::AtLeast(n) => write!(s, " must be at least {n}, got {value}"),
        Rule::Between(lo, hi) => write!(s, " must be between {lo} and {hi}, got {value}"),
        Rule::Fraction => write!(s, " must be in [0, 1), got {value}"),
        Rule::Time => write!(s, " must be a time in seconds, got {value}"),
        Rule::Finite => write!(s, " must be finite, got {value}"),
        Rule::PositiveSeconds => write!(s, " must be a positive number of seconds, got {value}"),
        Rule::Excludes(other) => write!(s, " cannot be used with {}", name(other)),
        Rule::Requires(other) => write!(s, " goes with {}", name(other)),
        Rule::Techniques { allowed, chosen } => {
            write!(
                s,
                " works with {} {allowed}, not {chosen}",
                name("technique")
            )
        }
        Rule::Format(expected) => write!(s, " \"{value}\": expected {expected}"),
        Rule::Refused { why, instead } => write!(s, " {value}: {why}; use {setting} {instead}"),
        Rule::PastSetting { other, limit, what } => write!(
            s,
            " {value} mm is more than {what} ({} {limit} mm); lower {setting} or raise {}",
            name(other),
            name(other)
        ),
        Rule::BandTooWide {
            voxels,
            voxel,
            most,
        } => write!(
            s,
            " {value} mm is {voxels:.0} voxels of {voxel} mm, more than the {most:.0} voxels \
             ({:.3} mm) a band can hold; lower {setting} or raise {}",
            most * voxel,
            name("voxel")
        ),
    };
    s
}

impl From<MeshReadError> for Error {
    fn from(e: MeshReadError) -> Self {
        Error::MeshRead(Box::new(e))
    }
}

impl From<cxx::Exception> for Error {
    fn from(e: cxx::Exception) -> Self {
        // Clamp: exception text from C++ is not under our control.
        let mut msg: String = e.what().chars().take(300).collect();
        msg = msg.replace('\n', " ");
        Error::Vdb(msg)
    }
}
