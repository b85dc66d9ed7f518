//! 3D Manufacturing Format, unit millimetre, and PrusaSlicer's account of
//! an object's parts (`Metadata/Slic3r_PE_model.config`).
//!
//! Written: core 3MF (one mesh object, one build item), with a
//! materials-extension colour group for per-vertex colour (not a required
//! extension: readers without it load the geometry, with the base
//! material's colour), or core base materials per part and PrusaSlicer's
//! volume ranges for several parts (see [`MeshFormat::parts_bytes`]). The
//! package goes through [`super::package`]; the model text is
//! deterministic.
//!
//! Read through `quick-xml`, bounded: the package as [`super::package`]
//! reads it; no entity but the five XML predefines and numeric references
//! is expanded (a DTD's own entities are never read); elements nest at most
//! [`MAX_XML_DEPTH`] deep, components at most [`MAX_3MF_DEPTH`], and the
//! build places at most [`MAX_3MF_VERTICES`] vertices once components are
//! expanded. Build-item and component transforms are applied; base
//! materials and colour groups give corner colours; no other extension
//! (beam lattices, slices, textures) is read.

use std::borrow::Cow;
use std::collections::HashMap;

use quick_xml::Reader;
use quick_xml::events::{BytesStart, Event};

use super::package::{unzip_within, zip};
use super::{Format, MeshFormat, Part, RawPart, Rgb, escape_markup, one_line_name};
use crate::colour::palette::hex_string;
use crate::error::{At, Error, MeshReadError, Result};
use crate::limits::Limits;
use crate::mesh::TriMesh;

/// The 3MF format.
pub(super) struct ThreeMf;

impl Format for ThreeMf {
    fn extensions(&self) -> &'static [&'static str] {
        &["3mf"]
    }

    fn write(&self, mesh: &TriMesh) -> Vec<u8> {
        let mut model = model_start(
            mesh.positions.len(),
            mesh.triangles.len(),
            false,
            "futurist",
        );
        mesh_object(
            &mut model,
            "<object id=\"1\" type=\"model\">",
            mesh,
            Props::None,
        );
        three_mf_package(model, 1, &[])
    }

    fn write_coloured(&self, mesh: &TriMesh, colours: &[Rgb], base: Rgb) -> Result<Vec<u8>> {
        Ok(three_mf_coloured(mesh, colours, base))
    }

    fn write_parts(&self, parts: &[Part]) -> Result<Vec<u8>> {
        if let Some(p) = parts.iter().find(|p| p.mesh.triangles.is_empty()) {
            return Err(Error::Invalid(format!(
                "part {:?} has no triangles: a 3MF part (a PrusaSlicer volume) needs at least one",
                p.name
            )));
        }
        Ok(three_mf_parts(parts))
    }

    fn read(
        &self,
        bytes: &[u8],
        limits: &Limits,
    ) -> std::result::Result<Vec<RawPart>, MeshReadError> {
        let parts = parse_3mf(bytes, limits.inflated_bytes)?;
        if parts.is_empty() {
            return Ok(vec![RawPart::whole(Vec::new(), Vec::new(), None)]);
        }
        Ok(parts)
    }
}

/// A rule a 3MF file breaks.
fn bad(rule: impl Into<String>) -> MeshReadError {
    MeshReadError::new(Some(MeshFormat::ThreeMf), rule)
}

/// Entries of a ZIP archive (stored or deflated), by name: what a 3MF
/// package holds, within the default inflation limit.
///
/// # Errors
/// Not a ZIP archive, truncated, an entry packed another way or not as its
/// directory declares, or more than the limit inflated.
pub fn unzip(bytes: &[u8]) -> std::result::Result<HashMap<String, Vec<u8>>, String> {
    unzip_within(bytes, &|_| true, Limits::default().inflated_bytes)
}

/// The 3MF materials extension's namespace (colour groups).
const MATERIALS_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/material/2015/02";

/// A 3MF model's text up to its first resource, with room for `vertices`
/// and `triangles`; with the materials namespace as `m` when asked (not a
/// required extension: readers without it load the geometry) and
/// `application` as the `Application` metadata.
fn model_start(vertices: usize, triangles: usize, materials: bool, application: &str) -> String {
    let mut model = String::with_capacity(vertices * 48 + triangles * 70 + 512);
    model.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<model unit=\"millimeter\" xml:lang=\"en-US\" xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\"");
    if materials {
        model.push_str(" xmlns:m=\"");
        model.push_str(MATERIALS_NS);
        model.push('"');
    }
    model.push_str(">\n<metadata name=\"Application\">");
    model.push_str(&xml_escape(application));
    model.push_str("</metadata>\n<resources>\n");
    model
}

/// The properties of a mesh object's triangles.
#[derive(Clone, Copy)]
enum Props<'a> {
    /// None (the object's, if any).
    None,
    /// Per vertex: (property group id, each vertex's index in it), as
    /// `p1 p2 p3`.
    PerVertex(u32, &'a [u32]),
    /// Per triangle: (property group id, each triangle's index in it), as
    /// `p1`.
    PerTriangle(u32, &'a [u32]),
}

/// A mesh object: `open` (its start tag), its vertices and triangles, with
/// their properties `props`.
fn mesh_object(model: &mut String, open: &str, mesh: &TriMesh, props: Props) {
    use std::fmt::Write;
    model.push_str(open);
    model.push_str("\n<mesh>\n<vertices>\n");
    for p in &mesh.positions {
        let _ = writeln!(
            model,
            "<vertex x=\"{}\" y=\"{}\" z=\"{}\"/>",
            p[0], p[1], p[2]
        );
    }
    model.push_str("</vertices>\n<triangles>\n");
    for (k, t) in mesh.triangles.iter().enumerate() {
        let _ = write!(
            model,
            "<triangle v1=\"{}\" v2=\"{}\" v3=\"{}\"",
            t[0], t[1], t[2]
        );
        match props {
            Props::None => {}
            Props::PerVertex(pid, index) => {
                let [a, b, c] = t.map(|i| index[i as usize]);
                let _ = write!(model, " pid=\"{pid}\" p1=\"{a}\" p2=\"{b}\" p3=\"{c}\"");
            }
            Props::PerTriangle(pid, index) => {
                let _ = write!(model, " pid=\"{pid}\" p1=\"{}\"", index[k]);
            }
        }
        model.push_str("/>\n");
    }
    model.push_str("</triangles>\n</mesh>\n</object>\n");
}

/// A core base-material group `id`: one `base` per (name, colour).
fn base_materials(model: &mut String, id: u32, bases: &[(&str, Rgb)]) {
    use std::fmt::Write;
    let _ = writeln!(model, "<basematerials id=\"{id}\">");
    for (name, colour) in bases {
        let _ = writeln!(
            model,
            "<base name=\"{}\" displaycolor=\"{}\"/>",
            xml_escape(name),
            hex_string(*colour)
        );
    }
    model.push_str("</basematerials>\n");
}

/// The package of a 3MF `model` whose resources are written: the build of
/// object `item`, the content types and the start relationship, and the
/// `extra` entries (XML, as `.config` files are), zipped.
fn three_mf_package(mut model: String, item: u32, extra: &[(&str, Vec<u8>)]) -> Vec<u8> {
    use std::fmt::Write;
    let _ = write!(
        model,
        "</resources>\n<build>\n<item objectid=\"{item}\"/>\n</build>\n</model>\n"
    );
    let config = if extra.is_empty() {
        ""
    } else {
        "<Default Extension=\"config\" ContentType=\"application/xml\"/>"
    };
    let types = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Types xmlns=\"http://schemas.openxmlformats.org/package/2006/content-types\"><Default Extension=\"rels\" ContentType=\"application/vnd.openxmlformats-package.relationships+xml\"/><Default Extension=\"model\" ContentType=\"application/vnd.ms-package.3dmanufacturing-3dmodel+xml\"/>{config}</Types>\n"
    );
    let rels = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\"><Relationship Target=\"/3D/3dmodel.model\" Id=\"rel0\" Type=\"http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel\"/></Relationships>\n";
    let mut entries = vec![
        ("[Content_Types].xml", types.into_bytes()),
        ("_rels/.rels", rels.as_bytes().to_vec()),
        ("3D/3dmodel.model", model.into_bytes()),
    ];
    entries.extend(extra.iter().cloned());
    zip(&entries)
}

/// A 3MF of `mesh` with per-vertex colours: base materials (id 1, the one
/// `base` colour, the object's), a colour group (id 2, each distinct colour
/// once, in order of first use) and the object (id 3).
fn three_mf_coloured(mesh: &TriMesh, colours: &[Rgb], base: Rgb) -> Vec<u8> {
    use std::fmt::Write;
    let mut distinct: Vec<Rgb> = Vec::new();
    let mut seen: HashMap<Rgb, u32> = HashMap::new();
    let index: Vec<u32> = colours
        .iter()
        .map(|&c| {
            *seen.entry(c).or_insert_with(|| {
                distinct.push(c);
                distinct.len() as u32 - 1
            })
        })
        .collect();
    let mut model = model_start(mesh.positions.len(), mesh.triangles.len(), true, "futurist");
    base_materials(&mut model, 1, &[("base", base)]);
    model.push_str("<m:colorgroup id=\"2\">\n");
    for &c in &distinct {
        let _ = writeln!(model, "<m:color color=\"{}\"/>", hex_string(c));
    }
    model.push_str("</m:colorgroup>\n");
    mesh_object(
        &mut model,
        "<object id=\"3\" type=\"model\" pid=\"1\" pindex=\"0\">",
        mesh,
        Props::PerVertex(2, &index),
    );
    three_mf_package(model, 3, &[])
}

/// Where PrusaSlicer keeps its account of each object's parts (volumes).
const SLIC3R_MODEL_CONFIG: &str = "Metadata/Slic3r_PE_model.config";

/// The `Application` of a multi-part 3MF: OrcaSlicer and Bambu Studio give
/// a 3MF whose `Application` contains "PrusaSlicer" to PrusaSlicer's
/// loader, the one that reads [`SLIC3R_MODEL_CONFIG`].
const PARTS_APPLICATION: &str = "futurist (PrusaSlicer-compatible multi-part object)";

/// A 3MF of one object made of `parts` (none empty): base materials (id 1,
/// a base per part), the object (id 2, named "sculpture") whose mesh holds
/// the parts in order, each triangle with its part's base, and
/// [`SLIC3R_MODEL_CONFIG`] naming each part's range of triangles.
fn three_mf_parts(parts: &[Part]) -> Vec<u8> {
    use std::fmt::Write;
    let all = super::joined(parts);
    let mut model = model_start(
        all.positions.len(),
        all.triangles.len(),
        false,
        PARTS_APPLICATION,
    );
    let bases: Vec<(&str, Rgb)> = parts.iter().map(|p| (p.name.as_str(), p.colour)).collect();
    base_materials(&mut model, 1, &bases);
    let base_of: Vec<u32> = (0u32..)
        .zip(parts)
        .flat_map(|(k, p)| std::iter::repeat_n(k, p.mesh.triangles.len()))
        .collect();
    mesh_object(
        &mut model,
        "<object id=\"2\" type=\"model\" name=\"sculpture\" pid=\"1\" pindex=\"0\">",
        &all,
        Props::PerTriangle(1, &base_of),
    );
    let mut config = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<config>\n <object id=\"2\" instances_count=\"1\">\n  <metadata type=\"object\" key=\"name\" value=\"sculpture\"/>\n",
    );
    let mut first = 0;
    for p in parts {
        let last = first + p.mesh.triangles.len() - 1;
        let _ = write!(
            config,
            "  <volume firstid=\"{first}\" lastid=\"{last}\">\n   <metadata type=\"volume\" key=\"name\" value=\"{}\"/>\n   <metadata type=\"volume\" key=\"volume_type\" value=\"ModelPart\"/>\n  </volume>\n",
            xml_escape(&p.name)
        );
        first = last + 1;
    }
    config.push_str(" </object>\n</config>\n");
    three_mf_package(model, 2, &[(SLIC3R_MODEL_CONFIG, config.into_bytes())])
}

/// A name as 3MF attribute text: markup escaped, control characters (not
/// allowed in XML 1.0) as `_`.
fn xml_escape(s: &str) -> String {
    escape_markup(&one_line_name(s), "&apos;")
}

/// How deep XML elements may nest in a 3MF's model or config (3MF itself
/// needs six levels).
const MAX_XML_DEPTH: usize = 64;

/// The most vertices the parts of a 3MF may hold together once its
/// components are expanded (a few objects referencing each other many
/// times over would otherwise make billions).
const MAX_3MF_VERTICES: u64 = 1 << 27;

/// How deep 3MF components may nest.
const MAX_3MF_DEPTH: usize = 32;

/// Hands `f` the start and end tags of the XML `text` (package part
/// `entry`) in order; an empty element (`<a/>`) is one start tag marked
/// empty, with no end tag. Stops at the first error, `f`'s or the XML's:
/// malformed (end tags must match their starts), or elements deeper than
/// [`MAX_XML_DEPTH`].
fn xml_elements(
    text: &str,
    entry: &str,
    f: &mut dyn FnMut(Element) -> std::result::Result<(), MeshReadError>,
) -> std::result::Result<(), MeshReadError> {
    let mut reader = Reader::from_str(text);
    let mut depth = 0usize;
    loop {
        let event = reader.read_event().map_err(|e| {
            bad(format!("malformed XML: {e}"))
                .entry(entry)
                .at(At::Byte(reader.error_position()))
        })?;
        match event {
            Event::Start(e) => {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    return Err(bad(format!(
                        "XML elements nest deeper than {MAX_XML_DEPTH} levels"
                    ))
                    .entry(entry)
                    .at(At::Byte(reader.buffer_position())));
                }
                f(Element::Start(&e, false))?;
            }
            Event::Empty(e) => f(Element::Start(&e, true))?,
            Event::End(e) => {
                depth = depth.saturating_sub(1);
                f(Element::End(e.local_name().as_ref()))?;
            }
            Event::Eof => return Ok(()),
            _ => {}
        }
    }
}

/// What [`xml_elements`] hands on.
enum Element<'a> {
    /// A start tag, and whether it is also its end (`<a/>`).
    Start(&'a BytesStart<'a>, bool),
    /// An end tag's name without its namespace prefix.
    End(&'a str),
}

/// Attribute `name` (as written, with any prefix) of a start tag, as
/// written; the first when it is given twice.
fn attr<'a>(tag: &'a BytesStart, name: &str) -> Option<Cow<'a, str>> {
    tag.attributes()
        .with_checks(false)
        .map_while(std::result::Result::ok)
        .find(|a| a.key.0 == name)
        .map(|a| a.value)
}

/// Attribute `name` of a start tag as the text it stands for (the five
/// predefined entities and numeric references replaced; as written when it
/// holds another entity).
fn attr_text(tag: &BytesStart, name: &str) -> Option<String> {
    tag.attributes()
        .with_checks(false)
        .map_while(std::result::Result::ok)
        .find(|a| a.key.0 == name)
        .map(
            |a| match a.normalized_value(quick_xml::XmlVersion::Implicit1_0) {
                Ok(v) => v.into_owned(),
                Err(_) => a.value.into_owned(),
            },
        )
}

/// A start tag as a place in a message: `<` and its first 60 characters,
/// on one line.
fn element_at(tag: &BytesStart) -> At {
    let one_line = tag.split_whitespace().collect::<Vec<_>>().join(" ");
    At::Element(match one_line.char_indices().nth(60) {
        Some((at, _)) => format!("<{}…", &one_line[..at]),
        None => format!("<{one_line}"),
    })
}

/// Attribute `name` of `tag` as a number, or a rule broken at the tag.
fn number<T: std::str::FromStr>(
    tag: &BytesStart,
    name: &str,
) -> std::result::Result<T, MeshReadError>
where
    T::Err: std::fmt::Display,
{
    attr(tag, name)
        .ok_or_else(|| bad(format!("no {name}")).at(element_at(tag)))?
        .parse::<T>()
        .map_err(|e| bad(format!("{name}: {e}")).at(element_at(tag)))
}

/// A 3MF object as read: its name and its mesh, or its components (object
/// ids with their transforms).
#[derive(Default)]
struct Object3mf {
    id: u32,
    name: Option<String>,
    positions: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    components: Vec<(u32, Option<[f32; 12]>)>,
    /// The object's property (`pid`, `pindex`), for triangles without their own.
    property: (Option<u32>, Option<u32>),
    /// Each triangle's corner colours, while every triangle so far has them.
    colours: Option<Vec<[Rgb; 3]>>,
}

/// A colour as 3MF writes it, `#RRGGBB` or `#RRGGBBAA` (alpha dropped).
fn colour_3mf(s: &str) -> Option<Rgb> {
    let hex = s.trim().strip_prefix('#')?;
    if !(hex.len() == 6 || hex.len() == 8) || !hex.is_ascii() {
        return None;
    }
    let byte = |k: usize| u8::from_str_radix(&hex[2 * k..2 * k + 2], 16).ok();
    Some([byte(0)?, byte(1)?, byte(2)?])
}

/// A 3MF model as it is read, element by element.
#[derive(Default)]
struct Model3mf {
    /// Millimetres per unit of the model.
    scale: f32,
    objects: Vec<Object3mf>,
    /// The build: objects and their transforms.
    items: Vec<(u32, Option<[f32; 12]>)>,
    /// Colour groups (base materials, colour groups) by id.
    groups: HashMap<u32, Vec<Option<Rgb>>>,
    /// The colour group open.
    group: Option<u32>,
}

impl Model3mf {
    /// The model of the XML `text` of package part `entry`.
    fn read(text: &str, entry: &str) -> std::result::Result<Self, MeshReadError> {
        let mut model = Model3mf {
            scale: 1.0,
            ..Model3mf::default()
        };
        xml_elements(text, entry, &mut |e| match e {
            Element::Start(tag, empty) => {
                model.start(tag)?;
                if empty {
                    model.end(tag.local_name().as_ref());
                }
                Ok(())
            }
            Element::End(name) => {
                model.end(name);
                Ok(())
            }
        })?;
        Ok(model)
    }

    /// The end of element `name` (without its prefix).
    fn end(&mut self, name: &str) {
        if matches!(name, "basematerials" | "colorgroup") {
            self.group = None;
        }
    }

    /// A start tag: the core elements by their names as written, the
    /// colour groups' by their names without a prefix.
    fn start(&mut self, tag: &BytesStart) -> std::result::Result<(), MeshReadError> {
        match tag.local_name().as_ref() {
            "basematerials" | "colorgroup" => {
                self.group = attr(tag, "id").and_then(|i| i.parse::<u32>().ok());
                if let Some(g) = self.group {
                    self.groups.insert(g, Vec::new());
                }
                return Ok(());
            }
            e @ ("base" | "color") => {
                let key = if e == "base" { "displaycolor" } else { "color" };
                if let Some(g) = self.group.and_then(|g| self.groups.get_mut(&g)) {
                    g.push(attr(tag, key).and_then(|c| colour_3mf(&c)));
                }
                return Ok(());
            }
            _ => {}
        }
        match tag.name().0 {
            "model" => self.unit(tag)?,
            "object" => self.object(tag)?,
            "item" => self.items.push((number(tag, "objectid")?, transform(tag)?)),
            "vertex" => self.vertex(tag)?,
            "triangle" => self.triangle(tag)?,
            "component" => {
                let c = (number(tag, "objectid")?, transform(tag)?);
                self.current().components.push(c);
            }
            _ => {}
        }
        Ok(())
    }

    /// The model's unit, as millimetres per unit.
    fn unit(&mut self, tag: &BytesStart) -> std::result::Result<(), MeshReadError> {
        self.scale = match attr(tag, "unit").as_deref() {
            None | Some("millimeter") => 1.0,
            Some("micron") => 0.001,
            Some("centimeter") => 10.0,
            Some("meter") => 1000.0,
            Some("inch") => 25.4,
            Some("foot") => 304.8,
            Some(u) => return Err(bad(format!("unknown 3MF unit {u}"))),
        };
        Ok(())
    }

    fn object(&mut self, tag: &BytesStart) -> std::result::Result<(), MeshReadError> {
        let property = |n: &str| attr(tag, n).and_then(|v| v.parse::<u32>().ok());
        self.objects.push(Object3mf {
            id: number(tag, "id")?,
            name: attr_text(tag, "name"),
            property: (property("pid"), property("pindex")),
            colours: Some(Vec::new()),
            ..Object3mf::default()
        });
        Ok(())
    }

    /// The object being read; vertices before any object (not valid 3MF)
    /// are read as one of their own.
    fn current(&mut self) -> &mut Object3mf {
        if self.objects.is_empty() {
            self.objects.push(Object3mf::default());
        }
        self.objects.last_mut().expect("one pushed")
    }

    fn vertex(&mut self, tag: &BytesStart) -> std::result::Result<(), MeshReadError> {
        let o = self.current();
        let at = At::Vertex {
            index: o.positions.len(),
            from_one: false,
        };
        let c = |n: &str| -> std::result::Result<f32, MeshReadError> {
            let v = attr(tag, n).ok_or_else(|| bad(format!("has no {n}")).at(at.clone()))?;
            v.parse::<f32>()
                .map_err(|e| bad(format!("has {n} {v:?}: {e}")).at(at.clone()))
        };
        let p = [c("x")?, c("y")?, c("z")?];
        o.positions.push(p);
        Ok(())
    }

    fn triangle(&mut self, tag: &BytesStart) -> std::result::Result<(), MeshReadError> {
        // As `current`, with the colour groups borrowed beside the object.
        let groups = &self.groups;
        if self.objects.is_empty() {
            self.objects.push(Object3mf::default());
        }
        let o = self.objects.last_mut().expect("one pushed");
        let at = At::Triangle(o.triangles.len());
        let c = |n: &str| -> std::result::Result<u32, MeshReadError> {
            let v = attr(tag, n).ok_or_else(|| bad(format!("has no {n}")).at(at.clone()))?;
            v.parse::<u32>()
                .map_err(|e| bad(format!("has {n} {v:?}: {e}")).at(at.clone()))
        };
        let t = [c("v1")?, c("v2")?, c("v3")?];
        o.triangles.push(t);
        if o.colours.is_some() {
            // The triangle's own property, else its object's; p2 and p3 default to p1.
            let own = |n: &str| attr(tag, n).and_then(|v| v.parse::<u32>().ok());
            let in_group = own("pid").or(o.property.0).and_then(|g| groups.get(&g));
            let p1 = own("p1").or(o.property.1);
            let corner = |p: Option<u32>| in_group?.get(p? as usize).copied().flatten();
            let rgb = [p1, own("p2").or(p1), own("p3").or(p1)].map(corner);
            o.colours = match (o.colours.take(), rgb) {
                (Some(mut all), [Some(a), Some(b), Some(c)]) => {
                    all.push([a, b, c]);
                    Some(all)
                }
                _ => None,
            };
        }
        Ok(())
    }
}

/// 3MF's identity transform.
const IDENTITY_3MF: [f32; 12] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];

/// A tag's `transform` (12 numbers, row vectors: the last three are the
/// translation); none, or the identity, as `None`.
fn transform(tag: &BytesStart) -> std::result::Result<Option<[f32; 12]>, MeshReadError> {
    let Some(t) = attr(tag, "transform") else {
        return Ok(None);
    };
    let refuse = |rule: String| bad(rule).at(element_at(tag));
    let m: Vec<f32> = t
        .split_whitespace()
        .map(str::parse)
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| refuse(format!("transform: {e}")))?;
    let m: [f32; 12] = m
        .try_into()
        .map_err(|m: Vec<f32>| refuse(format!("transform has {} numbers, not 12", m.len())))?;
    if m.iter().any(|c| !c.is_finite()) {
        return Err(refuse("transform has a number that is not finite".into()));
    }
    Ok((m != IDENTITY_3MF).then_some(m))
}

/// A part of a mesh object as PrusaSlicer's config names it: its triangles
/// `first..=last` and its name, if given.
#[derive(Debug, PartialEq)]
struct Volume3mf {
    first: usize,
    last: usize,
    name: Option<String>,
}

/// The volumes of [`SLIC3R_MODEL_CONFIG`] by object id, in order: each
/// `<volume firstid lastid>` of an `<object id>`, named by its
/// `<metadata type="volume" key="name" value>`.
fn volumes_3mf(text: &str) -> std::result::Result<HashMap<u32, Vec<Volume3mf>>, MeshReadError> {
    let mut out: HashMap<u32, Vec<Volume3mf>> = HashMap::new();
    let mut object = None;
    let in_config = |e: MeshReadError| e.entry(SLIC3R_MODEL_CONFIG);
    xml_elements(text, SLIC3R_MODEL_CONFIG, &mut |e| {
        let Element::Start(tag, _) = e else {
            return Ok(());
        };
        match tag.name().0 {
            "object" => {
                let id = number(tag, "id").map_err(in_config)?;
                if out.insert(id, Vec::new()).is_some() {
                    return Err(in_config(bad(format!("object {id} twice"))));
                }
                object = Some(id);
            }
            "volume" => {
                let id = object.ok_or_else(|| in_config(bad("a volume outside any object")))?;
                let first = number(tag, "firstid").map_err(in_config)?;
                let last = number(tag, "lastid").map_err(in_config)?;
                out.entry(id).or_default().push(Volume3mf {
                    first,
                    last,
                    name: None,
                });
            }
            "metadata"
                if attr(tag, "type").as_deref() == Some("volume")
                    && attr(tag, "key").as_deref() == Some("name") =>
            {
                let volume = object
                    .and_then(|id| out.get_mut(&id))
                    .and_then(|v| v.last_mut());
                if let (Some(v), Some(name)) = (volume, attr_text(tag, "value")) {
                    v.name = Some(name);
                }
            }
            _ => {}
        }
        Ok(())
    })?;
    Ok(out)
}

/// How many vertices object `id` places, components expanded (`counts`
/// remembers each object's).
fn vertices_3mf(
    objects: &HashMap<u32, &Object3mf>,
    id: u32,
    depth: usize,
    counts: &mut HashMap<u32, u64>,
) -> std::result::Result<u64, MeshReadError> {
    if let Some(&n) = counts.get(&id) {
        return Ok(n);
    }
    let o = objects
        .get(&id)
        .ok_or_else(|| bad(format!("3MF refers to object {id}, which is not defined")))?;
    if depth > MAX_3MF_DEPTH {
        return Err(bad(format!(
            "3MF components nest deeper than {MAX_3MF_DEPTH} levels at object {id} (a cycle?)"
        )));
    }
    let mut n = o.positions.len() as u64;
    for &(child, _) in &o.components {
        n = n.saturating_add(vertices_3mf(objects, child, depth + 1, counts)?);
    }
    counts.insert(id, n);
    Ok(n)
}

/// The package parts a 3MF reader reads: its models and PrusaSlicer's
/// config.
fn wanted(name: &str) -> bool {
    name.ends_with(".model") || name == SLIC3R_MODEL_CONFIG
}

/// The mesh objects a 3MF's build places, components expanded and their
/// transforms applied, in millimetres; its package inflating to at most
/// `inflated` bytes.
fn parse_3mf(bytes: &[u8], inflated: u64) -> std::result::Result<Vec<RawPart>, MeshReadError> {
    let entries = unzip_within(bytes, &wanted, inflated).map_err(bad)?;
    let (name, model) = entries
        .iter()
        .filter(|(n, _)| n.ends_with(".model"))
        .min_by_key(|(n, _)| n.as_str())
        .ok_or_else(|| bad("3MF without a .model part"))?;
    let text = std::str::from_utf8(model).map_err(|e| {
        bad("is not UTF-8")
            .entry(name)
            .at(At::Byte(e.valid_up_to() as u64))
    })?;
    let model = Model3mf::read(text, name)?;
    let volumes = match entries.get(SLIC3R_MODEL_CONFIG) {
        None => HashMap::new(),
        Some(c) => volumes_3mf(std::str::from_utf8(c).map_err(|e| {
            bad("is not UTF-8")
                .entry(SLIC3R_MODEL_CONFIG)
                .at(At::Byte(e.valid_up_to() as u64))
        })?)?,
    };
    placed_3mf(model, &volumes)
}

/// The parts `model`'s build places, split by `volumes`.
fn placed_3mf(
    mut model: Model3mf,
    volumes: &HashMap<u32, Vec<Volume3mf>>,
) -> std::result::Result<Vec<RawPart>, MeshReadError> {
    let mut by_id = HashMap::new();
    for o in &model.objects {
        if by_id.insert(o.id, o).is_some() {
            return Err(bad(format!("3MF object id {} is defined twice", o.id)));
        }
    }
    // Without a build, every mesh object as it is.
    if model.items.is_empty() {
        model.items = model
            .objects
            .iter()
            .filter(|o| o.components.is_empty())
            .map(|o| (o.id, None))
            .collect();
    }
    let mut counts = HashMap::new();
    let mut total = 0u64;
    for &(id, _) in &model.items {
        total = total.saturating_add(vertices_3mf(&by_id, id, 0, &mut counts)?);
    }
    if total > MAX_3MF_VERTICES {
        return Err(bad(format!(
            "3MF components place {total} vertices in all, more than the {MAX_3MF_VERTICES} futurist reads"
        )));
    }
    for (id, v) in volumes {
        let Some(o) = by_id.get(id) else { continue };
        if let Some(v) = v
            .iter()
            .find(|v| v.first > v.last || v.last >= o.triangles.len())
        {
            return Err(bad(format!(
                "object {id} has a volume of triangles {}..={}, but {} triangles",
                v.first,
                v.last,
                o.triangles.len()
            ))
            .entry(SLIC3R_MODEL_CONFIG));
        }
    }
    let mut parts = Vec::new();
    for &(id, t) in &model.items {
        let mut chain: Vec<[f32; 12]> = t.into_iter().collect();
        expand_3mf(&by_id, volumes, id, &mut chain, &mut parts);
    }
    for p in &mut parts {
        for v in &mut p.positions {
            *v = v.map(|c| c * model.scale);
        }
    }
    Ok(parts)
}

/// `positions` placed by `chain` (the transforms from the build item
/// inwards), the innermost first.
fn place(chain: &[[f32; 12]], mut positions: Vec<[f32; 3]>) -> Vec<[f32; 3]> {
    for m in chain.iter().rev() {
        for p in &mut positions {
            let [x, y, z] = *p;
            *p = [0, 1, 2].map(|k| x * m[k] + y * m[3 + k] + z * m[6 + k] + m[9 + k]);
        }
    }
    positions
}

/// Appends object `id`'s meshes to `parts`, placed by `chain` (the
/// transforms from the build item inwards): a mesh object as one part, or
/// as a part per volume when `volumes` (checked in range) has its own.
/// The objects are checked to exist and to nest within bounds.
fn expand_3mf(
    objects: &HashMap<u32, &Object3mf>,
    volumes: &HashMap<u32, Vec<Volume3mf>>,
    id: u32,
    chain: &mut Vec<[f32; 12]>,
    parts: &mut Vec<RawPart>,
) {
    // Checked by `vertices_3mf` before.
    let o = objects[&id];
    if !o.components.is_empty() {
        for &(child, t) in &o.components {
            let depth = chain.len();
            chain.extend(t);
            expand_3mf(objects, volumes, child, chain, parts);
            chain.truncate(depth);
        }
        return;
    }
    let name = o.name.clone().unwrap_or_else(|| format!("object {id}"));
    let Some(split) = volumes.get(&id).filter(|v| !v.is_empty()) else {
        parts.push(RawPart {
            name: Some(name),
            positions: place(chain, o.positions.clone()),
            triangles: o.triangles.clone(),
            colours: o.colours.clone(),
        });
        return;
    };
    for (k, v) in split.iter().enumerate() {
        // As PrusaSlicer takes a volume: its triangles (in range, checked
        // before) and the vertices from the lowest to the highest they use.
        let triangles = &o.triangles[v.first..=v.last];
        let (lo, hi) = triangles
            .iter()
            .flatten()
            .fold((u32::MAX, 0), |(lo, hi), &i| (lo.min(i), hi.max(i)));
        let from = (lo as usize).min(o.positions.len());
        let to = (hi as usize + 1).clamp(from, o.positions.len());
        parts.push(RawPart {
            name: Some(
                v.name
                    .clone()
                    .unwrap_or_else(|| format!("{name} part {}", k + 1)),
            ),
            positions: place(chain, o.positions[from..to].to_vec()),
            // An index past the end stays past it, for the check.
            triangles: triangles.iter().map(|t| t.map(|i| i - lo)).collect(),
            // One colour per triangle read, so in range too.
            colours: o.colours.as_ref().map(|c| c[v.first..=v.last].to_vec()),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3MF package of `resources` and `build` (model text between them).
    fn package(resources: &str, build: &str) -> Vec<u8> {
        let mut model = model_start(0, 0, false, "futurist");
        model.push_str(resources);
        let mut bytes = three_mf_package(model, 0, &[]);
        if !build.is_empty() {
            let mut m = unzip(&bytes).unwrap();
            let text = String::from_utf8(m.remove("3D/3dmodel.model").unwrap()).unwrap();
            let text = text.replace("<item objectid=\"0\"/>", build);
            bytes = zip(&[("3D/3dmodel.model", text.into_bytes())]);
        }
        bytes
    }

    fn triangle_object(id: u32, name: &str) -> String {
        let mut s = String::new();
        let mesh = TriMesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]],
            triangles: vec![[0, 1, 2]],
        };
        let open = format!(
            "<object id=\"{id}\" type=\"model\" name=\"{}\">",
            xml_escape(name)
        );
        mesh_object(&mut s, &open, &mesh, Props::None);
        s
    }

    /// The corner colours of a 3MF's one part: `resources` then an object
    /// (id 9, its start tag's extra attributes `object`) of two triangles
    /// with the attributes `a` and `b`.
    fn colours_3mf(resources: &str, object: &str, a: &str, b: &str) -> Option<Vec<[Rgb; 3]>> {
        let res = format!(
            "{resources}<object id=\"9\" type=\"model\"{object}><mesh><vertices>\
             <vertex x=\"0\" y=\"0\" z=\"0\"/><vertex x=\"1\" y=\"0\" z=\"0\"/>\
             <vertex x=\"0\" y=\"1\" z=\"0\"/><vertex x=\"0\" y=\"0\" z=\"1\"/>\
             </vertices><triangles><triangle v1=\"0\" v2=\"1\" v3=\"2\"{a}/>\
             <triangle v1=\"0\" v2=\"3\" v3=\"1\"{b}/></triangles></mesh></object>\n"
        );
        let mut parts = parse_3mf(&package(&res, "<item objectid=\"9\"/>"), u64::MAX).unwrap();
        assert_eq!(parts.len(), 1);
        assert_eq!(parts[0].triangles.len(), 2, "geometry is read either way");
        parts.remove(0).colours
    }

    #[test]
    fn three_mf_colours_come_from_triangle_or_object_properties_or_not_at_all() {
        let bases = "<basematerials id=\"1\"><base name=\"a\" displaycolor=\"#FF000080\"/>\
                     <base name=\"b\" displaycolor=\"#00ff00\"/></basematerials>";
        let group = "<q:colorgroup id=\"2\"><q:color color=\"#0000FF\"/>\
                     <q:color color=\"#102030\"/></q:colorgroup>";
        let (r, g, b, c) = ([255, 0, 0], [0, 255, 0], [0, 0, 255], [16, 32, 48]);
        let both = format!("{bases}{group}");
        // The object's default for a triangle without its own; p2, p3 default to p1.
        assert_eq!(
            colours_3mf(
                &both,
                " pid=\"1\" pindex=\"1\"",
                "",
                " pid=\"2\" p1=\"1\" p3=\"0\""
            ),
            Some(vec![[g; 3], [c, c, b]])
        );
        assert_eq!(
            colours_3mf(
                &both,
                "",
                " pid=\"1\" p1=\"0\"",
                " pid=\"2\" p1=\"0\" p2=\"1\" p3=\"1\""
            ),
            Some(vec![[r; 3], [b, c, c]])
        );
        // A corner without a colour: none, and no error.
        for (res, object, a, b) in [
            (&both[..], "", "", " pid=\"1\" p1=\"0\""),
            (&both, " pid=\"1\" pindex=\"0\"", "", " pid=\"2\" p1=\"2\""),
            (&both, " pid=\"7\" pindex=\"0\"", "", ""),
            (
                "<basematerials id=\"1\"><base name=\"x\" displaycolor=\"red\"/></basematerials>",
                " pid=\"1\" pindex=\"0\"",
                "",
                "",
            ),
            (
                "<m:texture2dgroup id=\"1\" texid=\"5\"><m:tex2coord u=\"0\" v=\"0\"/></m:texture2dgroup>",
                " pid=\"1\" pindex=\"0\"",
                "",
                "",
            ),
        ] {
            assert_eq!(
                colours_3mf(res, object, a, b),
                None,
                "{object} {a} {b} {res}"
            );
        }
    }

    #[test]
    fn three_mf_components_and_items_are_placed_by_their_transforms() {
        let res = format!(
            "{}<object id=\"2\" type=\"model\"><components>\
             <component objectid=\"1\" transform=\"0 1 0 -1 0 0 0 0 1 10 0 0\"/>\
             <component objectid=\"1\"/></components></object>\n",
            triangle_object(1, "a&b \"c\"")
        );
        let parts = parse_3mf(
            &package(
                &res,
                "<item objectid=\"2\" transform=\"1 0 0 0 1 0 0 0 1 0 0 5\"/>",
            ),
            u64::MAX,
        )
        .unwrap();
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[0].name.as_deref(), Some("a&b \"c\""));
        // Rotated a quarter turn about z, moved 10 in x, then the item's 5 in z.
        assert_eq!(
            parts[0].positions,
            [[10.0, 0.0, 5.0], [10.0, 1.0, 5.0], [8.0, 0.0, 5.0]]
        );
        assert_eq!(
            parts[1].positions,
            [[0.0, 0.0, 5.0], [1.0, 0.0, 5.0], [0.0, 2.0, 5.0]]
        );
    }

    #[test]
    fn three_mf_cycles_missing_objects_and_twice_defined_ids_are_errors() {
        let cycle = "<object id=\"1\" type=\"model\"><components><component objectid=\"2\"/></components></object>\
                     <object id=\"2\" type=\"model\"><components><component objectid=\"1\"/></components></object>";
        let e = parse_3mf(&package(cycle, "<item objectid=\"1\"/>"), u64::MAX)
            .unwrap_err()
            .to_string();
        assert!(e.contains("nest deeper than 32"), "{e}");
        let e = parse_3mf(
            &package(&triangle_object(1, "x"), "<item objectid=\"7\"/>"),
            u64::MAX,
        )
        .unwrap_err()
        .to_string();
        assert_eq!(e, "3MF refers to object 7, which is not defined");
        let twice = format!("{}{}", triangle_object(1, "x"), triangle_object(1, "y"));
        let e = parse_3mf(&package(&twice, ""), u64::MAX)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "3MF object id 1 is defined twice");
        let e = parse_3mf(
            &package(
                &triangle_object(1, "x"),
                "<item objectid=\"1\" transform=\"1 0 0\"/>",
            ),
            u64::MAX,
        )
        .unwrap_err()
        .to_string();
        assert!(e.ends_with("transform has 3 numbers, not 12"), "{e}");
        // Doubling at each of 30 levels: a billion copies, refused.
        let mut bomb = triangle_object(1, "x");
        for id in 2..32 {
            bomb.push_str(&format!(
                "<object id=\"{id}\" type=\"model\"><components><component objectid=\"{0}\"/><component objectid=\"{0}\"/></components></object>",
                id - 1
            ));
        }
        let e = parse_3mf(&package(&bomb, "<item objectid=\"31\"/>"), u64::MAX)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "3MF components place 3221225472 vertices in all, more than the 134217728 futurist reads"
        );
    }

    #[test]
    fn prusaslicer_volumes_split_a_mesh_object_and_must_be_in_range() {
        // Two triangles on vertices 0..3 and 3..6; the item moves them 5 up.
        let corners = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let mesh = TriMesh {
            positions: [0.0, 1.0]
                .into_iter()
                .flat_map(|z| corners.map(|[x, y]| [x, y, z]))
                .collect(),
            triangles: vec![[0, 1, 2], [3, 4, 5]],
        };
        let with = |volumes: &str| {
            let mut model = model_start(6, 2, false, PARTS_APPLICATION);
            let open = "<object id=\"4\" type=\"model\" name=\"w\">";
            mesh_object(&mut model, open, &mesh, Props::None);
            let config = format!("<config><object id=\"4\">{volumes}</object></config>");
            let bytes = three_mf_package(model, 4, &[(SLIC3R_MODEL_CONFIG, config.into_bytes())]);
            let entries = unzip(&bytes).unwrap();
            let text = std::str::from_utf8(&entries["3D/3dmodel.model"]).unwrap();
            let moved = text.replace(
                "<item objectid=\"4\"/>",
                "<item objectid=\"4\" transform=\"1 0 0 0 1 0 0 0 1 0 0 5\"/>",
            );
            parse_3mf(
                &zip(&[
                    ("3D/3dmodel.model", moved.into_bytes()),
                    (SLIC3R_MODEL_CONFIG, entries[SLIC3R_MODEL_CONFIG].clone()),
                ]),
                u64::MAX,
            )
        };
        let parts = with(
            "<volume firstid=\"0\" lastid=\"0\"><metadata type=\"volume\" key=\"name\" value=\"a &amp; b\"/></volume>\
             <volume firstid=\"1\" lastid=\"1\"></volume>",
        )
        .unwrap();
        let names: Vec<&str> = parts.iter().filter_map(|p| p.name.as_deref()).collect();
        assert_eq!(names, ["a & b", "w part 2"]);
        assert_eq!(parts[1].triangles, [[0, 1, 2]]);
        assert_eq!(
            parts[1].positions,
            [[0.0, 0.0, 6.0], [1.0, 0.0, 6.0], [0.0, 1.0, 6.0]]
        );
        // No volume of its own: the object whole.
        assert_eq!(with("").unwrap().len(), 1);
        let e = with("<volume firstid=\"1\" lastid=\"2\"/>")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "Metadata/Slic3r_PE_model.config: object 4 has a volume of triangles 1..=2, but 2 triangles"
        );
        let e = with("<volume firstid=\"0\"/>").unwrap_err().to_string();
        assert!(e.ends_with(": no lastid"), "{e}");
    }

    #[test]
    fn xml_names_round_trip() {
        for s in ["plain", "a&b<c>\"d\" 'e'", "&amp; literal", "tab\there"] {
            let xml = format!("<object name=\"{}\"/>", xml_escape(s));
            let mut reader = Reader::from_str(&xml);
            let Ok(Event::Empty(tag)) = reader.read_event() else {
                panic!("{xml}")
            };
            assert_eq!(attr_text(&tag, "name").unwrap(), s.replace('\t', "_"));
        }
        let xml = "<object name=\"&#65;&#x42;&lt;\"/>";
        let Ok(Event::Empty(tag)) = Reader::from_str(xml).read_event() else {
            panic!("{xml}")
        };
        assert_eq!(attr_text(&tag, "name").unwrap(), "AB<");
        let xml = "<object name=\"&#65;&#x42;&bogus;\"/>";
        let Ok(Event::Empty(tag)) = Reader::from_str(xml).read_event() else {
            panic!("{xml}")
        };
        // An entity the XML does not predefine is not expanded.
        assert_eq!(attr_text(&tag, "name").unwrap(), "&#65;&#x42;&bogus;");
    }

    #[test]
    fn malformed_or_deep_xml_is_refused_with_its_place() {
        let e = parse_3mf(&package("<object id=\"1\"><mesh></object>", ""), u64::MAX).unwrap_err();
        assert_eq!(e.entry.as_deref(), Some("3D/3dmodel.model"));
        assert!(matches!(e.at, Some(At::Byte(_))), "{e}");
        assert!(e.to_string().contains("malformed XML"), "{e}");
        let deep = "<a>".repeat(MAX_XML_DEPTH + 1);
        let e = parse_3mf(&package(&deep, ""), u64::MAX).unwrap_err();
        assert!(e.to_string().contains("nest deeper than 64 levels"), "{e}");
        let e = parse_3mf(
            &package(
                "<object id=\"1\"><mesh><vertices><vertex x=\"1\" y=\"up\" z=\"0\"/>",
                "",
            ),
            u64::MAX,
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "vertex 0 (counting from 0, as its triangles do) has y \"up\": invalid float literal"
        );
    }
}
