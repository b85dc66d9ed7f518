//! Time as colour, the output side (#15): palettes, coloured and multi-part
//! writers read back by other readers (the gltf crate, ply-rs) and by ours,
//! a structural check of the 3MF against the core and materials specs, the
//! band file names, the coloured preview, `futurist check` on parts, and
//! colours read back (`read_mesh_coloured`) and rendered by `futurist render`.

use std::collections::{HashMap, HashSet};
use std::process::Command;

use futurist::colour::palette::{Palette, Rgb};
use futurist::mesh::TriMesh;
use futurist::mesh::formats::{self, MeshFormat, Part};

/// CIE L* of an 8-bit sRGB colour (D65), computed here independently of the library.
fn lightness(c: Rgb) -> f64 {
    let lin = |v: u8| {
        let v = f64::from(v) / 255.0;
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    let y = 0.2126 * lin(c[0]) + 0.7152 * lin(c[1]) + 0.0722 * lin(c[2]);
    if y > 216.0 / 24389.0 {
        116.0 * y.cbrt() - 16.0
    } else {
        y * 24389.0 / 27.0
    }
}

/// Linear light to 8-bit sRGB, as glTF viewers display `COLOR_0`.
fn to_srgb(l: f32) -> u8 {
    let l = f64::from(l);
    let v = if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (v * 255.0).round() as u8
}

/// A box with a distinct colour at each corner.
fn coloured_box() -> (TriMesh, Vec<Rgb>) {
    let mesh = TriMesh::cuboid([1.0, 2.0, 3.0], [11.5, 22.25, 33.0]);
    let colours = (0..8u8)
        .map(|k| [k * 30, 255 - k * 20, (u16::from(k) * 77 % 251) as u8])
        .collect();
    (mesh, colours)
}

/// Three boxes in a row, 2 mm apart.
fn three_boxes() -> Vec<TriMesh> {
    (0..3)
        .map(|k| {
            let x = k as f32 * 12.0;
            TriMesh::cuboid([x, 0.0, 0.0], [x + 10.0, 5.0, 4.0 + k as f32])
        })
        .collect()
}

fn parts_of(meshes: &[TriMesh]) -> Vec<Part<'_>> {
    let colours = Palette::default().bands(meshes.len());
    meshes
        .iter()
        .zip(colours)
        .enumerate()
        .map(|(k, (mesh, colour))| Part {
            name: format!("band{}", k + 1),
            mesh,
            colour,
        })
        .collect()
}

fn write_temp(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn named_palettes_have_matplotlibs_endpoints_and_monotone_lightness() {
    let ends: [(&str, Rgb, Rgb); 4] = [
        ("viridis", [68, 1, 84], [253, 231, 37]),
        ("magma", [0, 0, 4], [252, 253, 191]),
        ("plasma", [13, 8, 135], [240, 249, 33]),
        ("cividis", [0, 34, 78], [254, 232, 56]),
    ];
    assert_eq!(
        Palette::NAMES,
        ends.iter().map(|e| e.0).collect::<Vec<_>>().as_slice()
    );
    assert_eq!(Palette::default(), Palette::parse("viridis").unwrap());
    for (name, first, last) in ends {
        let p = Palette::parse(&name.to_uppercase()).unwrap();
        assert_eq!(p.name(), name);
        assert_eq!((p.at(0.0), p.at(1.0)), (first, last), "{name}");
        assert_eq!(p.at(-3.0), first);
        assert_eq!(p.at(f32::NAN), first);
        assert_eq!(p.at(7.0), last);
        // L* rises through the whole map, never falling back more than 1 unit.
        let l: Vec<f64> = (0..=1000)
            .map(|k| lightness(p.at(k as f32 / 1000.0)))
            .collect();
        let mut highest = f64::MIN;
        for (k, &v) in l.iter().enumerate() {
            highest = highest.max(v);
            assert!(
                highest - v <= 1.0,
                "{name}: L* falls to {v} at u = {k}/1000"
            );
        }
        assert!(l[1000] - l[0] > 50.0, "{name}: L* {} to {}", l[0], l[1000]);
        let bands = p.bands(5);
        assert_eq!(bands.len(), 5);
        assert_eq!((bands[0], bands[4], bands[2]), (first, last, p.at(0.5)));
    }
}

#[test]
fn a_two_colour_ramp_has_exact_endpoints() {
    let p = Palette::parse(" #ff0000 , #0000Fa").unwrap();
    assert_eq!(p.name(), "#FF0000,#0000FA");
    assert_eq!((p.at(0.0), p.at(1.0)), ([255, 0, 0], [0, 0, 250]));
    assert_eq!(p.at(0.5), [128, 0, 125]);
    assert_eq!(p.bands(1), vec![p.at(0.5)]);
    assert_eq!(p.bands(2), vec![[255, 0, 0], [0, 0, 250]]);
    assert!(p.bands(0).is_empty());
    assert_eq!(Palette::parse("#FF0000,#0000FA").unwrap(), p);
}

#[test]
fn bad_palettes_are_refused_in_one_line_naming_the_choices() {
    for bad in [
        "",
        "nope",
        "#12345,#000000",
        "#000000",
        "#000000,#00000g",
        "ff0000,0000ff",
        "viri\ndis\x1b[2J",
    ] {
        let e = Palette::parse(bad).unwrap_err().to_string();
        assert!(!e.contains('\n') && !e.contains('\x1b'), "{e:?}");
        assert!(e.starts_with("palette \""), "{e}");
        for n in Palette::NAMES {
            assert!(e.contains(n), "{e}");
        }
        assert!(e.contains("#RRGGBB,#RRGGBB"), "{e}");
    }
}

#[test]
fn glb_colour_0_reads_back_through_the_gltf_crate() {
    let (mesh, colours) = coloured_box();
    let bytes = MeshFormat::Glb
        .coloured_bytes(&mesh, &colours, [9, 9, 9])
        .unwrap();
    assert_eq!(
        bytes,
        MeshFormat::Glb
            .coloured_bytes(&mesh, &colours, [9, 9, 9])
            .unwrap()
    );
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
    let blob = gltf.blob.clone().unwrap();
    let meshes: Vec<_> = gltf.document.meshes().collect();
    assert_eq!(meshes.len(), 1);
    let prim = meshes[0].primitives().next().unwrap();
    let reader = prim.reader(|_| Some(&blob[..]));
    let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let expected: Vec<[f32; 3]> = mesh
        .positions
        .iter()
        .map(|p| [p[0] * 0.001, p[2] * 0.001, -p[1] * 0.001])
        .collect();
    assert_eq!(positions, expected, "metres, +Y up, as the plain GLB");
    let read: Vec<Rgb> = reader
        .read_colors(0)
        .unwrap()
        .into_rgb_f32()
        .map(|c| c.map(to_srgb))
        .collect();
    assert_eq!(read, colours);
    let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert_eq!(indices, mesh.triangles.concat());
    let pbr = prim.material().pbr_metallic_roughness();
    assert_eq!(pbr.base_color_factor(), [1.0; 4], "white, so COLOR_0 shows");
    assert_eq!(pbr.metallic_factor(), 0.0);
}

#[test]
fn glb_parts_are_named_nodes_under_one_root_with_their_colours() {
    let boxes = three_boxes();
    let parts = parts_of(&boxes);
    let bytes = MeshFormat::Glb.parts_bytes(&parts).unwrap();
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
    let blob = gltf.blob.clone().unwrap();
    let scene = gltf.document.default_scene().unwrap();
    let roots: Vec<_> = scene.nodes().collect();
    assert_eq!(roots.len(), 1);
    let children: Vec<_> = roots[0].children().collect();
    assert_eq!(children.len(), 3);
    for (node, part) in children.iter().zip(&parts) {
        assert_eq!(node.name(), Some(part.name.as_str()));
        let mesh = node.mesh().unwrap();
        let prim = mesh.primitives().next().unwrap();
        let material = prim.material();
        assert_eq!(material.name(), Some(part.name.as_str()));
        let c = material.pbr_metallic_roughness().base_color_factor();
        assert_eq!([c[0], c[1], c[2]].map(to_srgb), part.colour);
        let reader = prim.reader(|_| Some(&blob[..]));
        assert_eq!(reader.read_positions().unwrap().count(), 8);
        let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
        assert_eq!(indices, part.mesh.triangles.concat());
    }
}

#[test]
fn ply_colours_read_back_through_ply_rs_and_geometry_through_ours() {
    use ply_rs::ply::Property;
    let (mesh, colours) = coloured_box();
    let bytes = MeshFormat::Ply
        .coloured_bytes(&mesh, &colours, [0; 3])
        .unwrap();
    let parser = ply_rs::parser::Parser::<ply_rs::ply::DefaultElement>::new();
    let ply = parser
        .read_ply(&mut std::io::Cursor::new(bytes.clone()))
        .unwrap();
    let vertices = &ply.payload["vertex"];
    assert_eq!(vertices.len(), 8);
    for (k, v) in vertices.iter().enumerate() {
        let f = |n: &str| match v[n] {
            Property::Float(x) => x,
            ref p => panic!("{n}: {p:?}"),
        };
        let u = |n: &str| match v[n] {
            Property::UChar(x) => x,
            ref p => panic!("{n}: {p:?}"),
        };
        assert_eq!([f("x"), f("y"), f("z")], mesh.positions[k]);
        assert_eq!([u("red"), u("green"), u("blue")], colours[k]);
    }
    let faces: Vec<[u32; 3]> = ply.payload["face"]
        .iter()
        .map(|f| match &f["vertex_indices"] {
            Property::ListUInt(i) => [i[0], i[1], i[2]],
            p => panic!("{p:?}"),
        })
        .collect();
    assert_eq!(faces, mesh.triangles);
    let dir = tempfile::tempdir().unwrap();
    let back = formats::read_mesh(&write_temp(&dir, "c.ply", &bytes)).unwrap();
    assert_eq!(back, mesh);
}

#[test]
fn ply_vertex_properties_around_x_y_z_are_skipped_binary_and_ascii() {
    let mesh = TriMesh::cuboid([0.5, -1.0, 2.0], [3.0, 4.0, 5.25]);
    let header = |format: &str| {
        format!(
            "ply\nformat {format} 1.0\nelement vertex 8\nproperty uchar flag\nproperty float x\n\
             property float y\nproperty double z\nproperty uchar red\nproperty uchar green\n\
             property uchar blue\nproperty short s\nproperty uint u\nelement face 12\n\
             property list uchar int vertex_indices\nend_header\n"
        )
    };
    let mut binary = header("binary_little_endian").into_bytes();
    let mut ascii = header("ascii");
    for (k, p) in mesh.positions.iter().enumerate() {
        binary.push(k as u8);
        binary.extend(p[0].to_le_bytes());
        binary.extend(p[1].to_le_bytes());
        binary.extend(f64::from(p[2]).to_le_bytes());
        binary.extend([1, 2, 3]);
        binary.extend((-7i16).to_le_bytes());
        binary.extend(70000u32.to_le_bytes());
        ascii.push_str(&format!("{k} {} {} {} 1 2 3 -7 70000\n", p[0], p[1], p[2]));
    }
    for t in &mesh.triangles {
        binary.push(3);
        for i in t {
            binary.extend(i.to_le_bytes());
        }
        ascii.push_str(&format!("3 {} {} {}\n", t[0], t[1], t[2]));
    }
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in [("b.ply", binary), ("a.ply", ascii.into_bytes())] {
        let back = formats::read_mesh(&write_temp(&dir, name, &bytes)).unwrap();
        assert_eq!(back, mesh, "{name}");
    }
}

#[test]
fn obj_vertex_colours_are_written_and_read_past() {
    let (mesh, colours) = coloured_box();
    let bytes = MeshFormat::Obj
        .coloured_bytes(&mesh, &colours, [0; 3])
        .unwrap();
    let text = String::from_utf8(bytes.clone()).unwrap();
    let v: Vec<&str> = text.lines().filter(|l| l.starts_with("v ")).collect();
    assert_eq!(v.len(), 8);
    assert_eq!(v[1], "v 11.5 2 3 0.117647 0.921569 0.301961");
    for (line, c) in v.iter().zip(&colours) {
        let w: Vec<f32> = line[2..].split(' ').map(|x| x.parse().unwrap()).collect();
        assert_eq!(w.len(), 6);
        for k in 0..3 {
            assert_eq!((w[3 + k] * 255.0).round() as u8, c[k]);
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let back = formats::read_mesh(&write_temp(&dir, "c.obj", &bytes)).unwrap();
    assert_eq!(back, mesh);
}

#[test]
fn obj_and_ply_parts_read_back_as_one_mesh() {
    let boxes = three_boxes();
    let parts = parts_of(&boxes);
    let obj = String::from_utf8(MeshFormat::Obj.parts_bytes(&parts).unwrap()).unwrap();
    let groups: Vec<&str> = obj.lines().filter(|l| l.starts_with("o ")).collect();
    assert_eq!(groups, ["o band1", "o band2", "o band3"]);
    let ply = MeshFormat::Ply.parts_bytes(&parts).unwrap();
    let parser = ply_rs::parser::Parser::<ply_rs::ply::DefaultElement>::new();
    let read = parser
        .read_ply(&mut std::io::Cursor::new(ply.clone()))
        .unwrap();
    let red: Vec<_> = read.payload["vertex"]
        .iter()
        .map(|v| v["red"].clone())
        .collect();
    for (k, part) in parts.iter().enumerate() {
        for r in &red[k * 8..k * 8 + 8] {
            assert_eq!(*r, ply_rs::ply::Property::UChar(part.colour[0]));
        }
    }
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in [("p.obj", obj.into_bytes()), ("p.ply", ply)] {
        let back = formats::read_mesh(&write_temp(&dir, name, &bytes)).unwrap();
        assert_eq!(back.positions.len(), 24, "{name}");
        assert_eq!(back.triangles.len(), 36, "{name}");
        assert_eq!(
            formats::read_mesh_parts(&dir.path().join(name))
                .unwrap()
                .len(),
            1
        );
    }
}

#[test]
fn stl_holds_no_colour_and_counts_must_match() {
    let (mesh, colours) = coloured_box();
    let formats = [
        MeshFormat::Stl,
        MeshFormat::ThreeMf,
        MeshFormat::Obj,
        MeshFormat::Ply,
        MeshFormat::Glb,
    ];
    for f in formats {
        assert_eq!(f.holds_colour(), f != MeshFormat::Stl);
        let short = f.coloured_bytes(&mesh, &colours[..7], [0; 3]);
        assert!(matches!(short, Err(futurist::Error::Invalid(_))), "{f:?}");
        if f.holds_colour() {
            let a = f.coloured_bytes(&mesh, &colours, [0; 3]).unwrap();
            assert_eq!(a, f.coloured_bytes(&mesh, &colours, [0; 3]).unwrap());
            let boxes = three_boxes();
            let p = f.parts_bytes(&parts_of(&boxes)).unwrap();
            assert_eq!(p, f.parts_bytes(&parts_of(&boxes)).unwrap(), "{f:?}");
            assert!(f.parts_bytes(&[]).is_err());
        }
    }
    let e = MeshFormat::Stl
        .coloured_bytes(&mesh, &colours, [0; 3])
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "STL holds no colour: write .3mf, .glb, .ply or .obj, or use `colour` bands N (one STL per band)"
    );
    assert!(
        MeshFormat::Stl
            .parts_bytes(&parts_of(&three_boxes()))
            .is_err()
    );
}

#[test]
fn band_paths_sit_beside_the_output() {
    let p = formats::band_paths(std::path::Path::new("out/walk.stl"), 3);
    assert_eq!(
        p,
        [
            "out/walk_band1.stl",
            "out/walk_band2.stl",
            "out/walk_band3.stl"
        ]
        .map(std::path::PathBuf::from)
    );
    assert_eq!(
        formats::band_paths(std::path::Path::new("a.b.3mf"), 1),
        [std::path::PathBuf::from("a.b_band1.3mf")]
    );
    assert_eq!(
        formats::band_paths(std::path::Path::new("noext"), 2),
        ["noext_band1", "noext_band2"].map(std::path::PathBuf::from)
    );
    assert!(formats::band_paths(std::path::Path::new("x.stl"), 0).is_empty());
}

/// An XML start tag's name and attributes (no nesting needed: 3MF models
/// hold no text but metadata).
struct Tag {
    name: String,
    attrs: HashMap<String, String>,
}

/// The start tags of an XML document in order, parsed strictly enough for
/// these files: `name="value"` pairs separated by spaces.
fn tags(xml: &str) -> Vec<Tag> {
    let mut out = Vec::new();
    for chunk in xml.split('<').skip(1) {
        let body = chunk.split('>').next().unwrap();
        if body.starts_with('/') || body.starts_with('?') {
            continue;
        }
        let body = body.trim_end_matches('/');
        let (name, mut rest) = body.split_once(' ').unwrap_or((body, ""));
        let mut attrs = HashMap::new();
        while let Some(eq) = rest.find("=\"") {
            let key = rest[..eq].trim().to_string();
            let after = &rest[eq + 2..];
            let close = after.find('"').expect("closing quote");
            assert!(
                attrs
                    .insert(key.clone(), after[..close].to_string())
                    .is_none(),
                "{name}: {key} twice"
            );
            rest = &after[close + 1..];
        }
        assert!(rest.trim().is_empty(), "{name}: trailing {rest:?}");
        out.push(Tag {
            name: name.to_string(),
            attrs,
        });
    }
    out
}

/// What a 3MF model declares, checked against the core and materials specs.
#[derive(Default, Debug)]
struct Model {
    /// Base-material groups and colour groups: id -> their colours.
    bases: HashMap<u32, Vec<String>>,
    colour_groups: HashMap<u32, Vec<String>>,
    /// Mesh objects by id.
    meshes: HashMap<u32, MeshObject>,
    /// Components objects: id -> the object ids they reference.
    components: HashMap<u32, Vec<u32>>,
    build: Vec<u32>,
}

/// A mesh object: name, vertices, triangles, per-triangle colour indices.
type MeshObject = (Option<String>, Vec<[f32; 3]>, Vec<[u32; 3]>, Vec<[u32; 3]>);

fn colour_ok(c: &str) -> bool {
    c.len() >= 7
        && c.starts_with('#')
        && (c.len() == 7 || c.len() == 9)
        && c[1..].bytes().all(|b| b.is_ascii_hexdigit())
}

/// PrusaSlicer's account of an object's parts, beside a multi-part 3MF.
const SLIC3R_CONFIG: &str = "Metadata/Slic3r_PE_model.config";

/// Unzips a 3MF, checks its package and model structure, returns the model.
fn checked_3mf(bytes: &[u8]) -> Model {
    let entries = formats::unzip(bytes).unwrap();
    let mut names: HashSet<&str> = entries.keys().map(String::as_str).collect();
    let config = names.remove(SLIC3R_CONFIG);
    assert_eq!(
        names,
        HashSet::from(["[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model"])
    );
    let types = tags(std::str::from_utf8(&entries["[Content_Types].xml"]).unwrap());
    let defaults: HashMap<&str, &str> = types
        .iter()
        .filter(|t| t.name == "Default")
        .map(|t| {
            (
                t.attrs["Extension"].as_str(),
                t.attrs["ContentType"].as_str(),
            )
        })
        .collect();
    assert_eq!(
        defaults["rels"],
        "application/vnd.openxmlformats-package.relationships+xml"
    );
    assert_eq!(
        defaults["model"],
        "application/vnd.ms-package.3dmanufacturing-3dmodel+xml"
    );
    // Every part of the package has a content type.
    assert_eq!(defaults.get("config"), config.then_some(&"application/xml"));
    let rels = tags(std::str::from_utf8(&entries["_rels/.rels"]).unwrap());
    let start: Vec<&Tag> = rels
        .iter()
        .filter(|t| {
            t.name == "Relationship"
                && t.attrs["Type"] == "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"
        })
        .collect();
    assert_eq!(start.len(), 1);
    assert_eq!(start[0].attrs["Target"], "/3D/3dmodel.model");

    let xml = std::str::from_utf8(&entries["3D/3dmodel.model"]).unwrap();
    let all = tags(xml);
    let model = all.iter().find(|t| t.name == "model").unwrap();
    assert_eq!(
        model.attrs["xmlns"],
        "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
    );
    assert_eq!(model.attrs["unit"], "millimeter");
    assert!(!model.attrs.contains_key("requiredextensions"));
    let uses_m = all.iter().any(|t| t.name.starts_with("m:"));
    if uses_m {
        assert_eq!(
            model.attrs["xmlns:m"],
            "http://schemas.microsoft.com/3dmanufacturing/material/2015/02"
        );
    }
    let mut m = Model::default();
    let mut ids = HashSet::new();
    let num = |t: &Tag, k: &str| -> u32 { t.attrs[k].parse().unwrap() };
    // The resource being read: (kind, id).
    let mut open: Option<(&str, u32)> = None;
    for t in &all {
        match t.name.as_str() {
            "basematerials" | "m:colorgroup" | "object" => {
                let id = num(t, "id");
                assert!(id > 0 && ids.insert(id), "resource id {id} not unique");
                if t.name == "object" {
                    assert_eq!(t.attrs["type"], "model");
                    if let Some(pid) = t.attrs.get("pid") {
                        let pid: u32 = pid.parse().unwrap();
                        let group = m
                            .bases
                            .get(&pid)
                            .expect("object pid names a base group defined before it");
                        assert!(num(t, "pindex") < group.len() as u32);
                    }
                    m.meshes
                        .insert(id, (t.attrs.get("name").cloned(), vec![], vec![], vec![]));
                } else if t.name == "basematerials" {
                    m.bases.insert(id, vec![]);
                } else {
                    m.colour_groups.insert(id, vec![]);
                }
                open = Some((t.name.as_str(), id));
            }
            "base" => {
                let (_, id) = open.filter(|o| o.0 == "basematerials").unwrap();
                assert!(!t.attrs["name"].is_empty());
                let c = &t.attrs["displaycolor"];
                assert!(colour_ok(c), "{c}");
                m.bases.get_mut(&id).unwrap().push(c.clone());
            }
            "m:color" => {
                let (_, id) = open.filter(|o| o.0 == "m:colorgroup").unwrap();
                let c = &t.attrs["color"];
                assert!(colour_ok(c), "{c}");
                m.colour_groups.get_mut(&id).unwrap().push(c.clone());
            }
            "vertex" => {
                let (_, id) = open.filter(|o| o.0 == "object").unwrap();
                let c = |k: &str| t.attrs[k].parse::<f32>().unwrap();
                m.meshes
                    .get_mut(&id)
                    .unwrap()
                    .1
                    .push([c("x"), c("y"), c("z")]);
            }
            "triangle" => {
                let (_, id) = open.filter(|o| o.0 == "object").unwrap();
                let obj = m.meshes.get_mut(&id).unwrap();
                let v = [num(t, "v1"), num(t, "v2"), num(t, "v3")];
                assert!(v.iter().all(|&i| (i as usize) < obj.1.len()));
                obj.2.push(v);
                if let Some(pid) = t.attrs.get("pid") {
                    let pid: u32 = pid.parse().unwrap();
                    let n = m
                        .colour_groups
                        .get(&pid)
                        .or(m.bases.get(&pid))
                        .expect("triangle pid names a resource defined before its object")
                        .len() as u32;
                    // Without p2 and p3, p1 is the whole triangle's.
                    let p1 = num(t, "p1");
                    let p = ["p1", "p2", "p3"].map(|k| t.attrs.get(k).map_or(p1, |_| num(t, k)));
                    assert!(p.iter().all(|&i| i < n), "{p:?} of {n}");
                    obj.3.push(p);
                }
            }
            "components" => {
                let (_, id) = open.filter(|o| o.0 == "object").unwrap();
                m.meshes.remove(&id);
                m.components.insert(id, vec![]);
            }
            "component" => {
                let (_, id) = open.filter(|o| o.0 == "object").unwrap();
                let child = num(t, "objectid");
                assert!(
                    m.meshes.contains_key(&child),
                    "component {child} is no mesh object"
                );
                m.components.get_mut(&id).unwrap().push(child);
            }
            "item" => {
                let id = num(t, "objectid");
                assert!(ids.contains(&id));
                m.build.push(id);
            }
            _ => {}
        }
    }
    m
}

#[test]
fn a_coloured_3mf_is_valid_core_and_materials() {
    let (mesh, mut colours) = coloured_box();
    colours[5] = colours[2];
    let base = [200, 100, 50];
    let bytes = MeshFormat::ThreeMf
        .coloured_bytes(&mesh, &colours, base)
        .unwrap();
    let m = checked_3mf(&bytes);
    assert_eq!(m.bases.len(), 1);
    assert_eq!(m.bases.values().next().unwrap(), &["#C86432"]);
    assert_eq!(m.colour_groups.len(), 1);
    let group = m.colour_groups.values().next().unwrap();
    assert_eq!(group.len(), 7, "one m:color per distinct colour");
    assert_eq!(m.meshes.len(), 1);
    let (_, v, t, p) = m.meshes.values().next().unwrap();
    assert_eq!((v, t), (&mesh.positions, &mesh.triangles));
    assert_eq!(p.len(), t.len(), "every triangle coloured");
    for (tri, props) in t.iter().zip(p) {
        for k in 0..3 {
            let c = colours[tri[k] as usize];
            assert_eq!(
                group[props[k] as usize],
                format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2])
            );
        }
    }
    assert_eq!(m.build, [*m.meshes.keys().next().unwrap()]);
    let dir = tempfile::tempdir().unwrap();
    let back = formats::read_mesh(&write_temp(&dir, "c.3mf", &bytes)).unwrap();
    assert_eq!(back, mesh);
}

#[test]
fn a_multi_part_3mf_is_one_object_of_prusaslicer_volumes_and_reads_back_part_by_part() {
    let boxes = three_boxes();
    let parts = parts_of(&boxes);
    let bytes = MeshFormat::ThreeMf.parts_bytes(&parts).unwrap();
    let m = checked_3mf(&bytes);
    assert_eq!(m.bases.len(), 1);
    let bases = m.bases.values().next().unwrap();
    assert_eq!(bases.len(), 3);
    for (base, part) in bases.iter().zip(&parts) {
        let c = part.colour;
        assert_eq!(base, &format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2]));
    }
    // One mesh object holding the parts one after the other, built once.
    assert!(m.components.is_empty());
    assert_eq!(m.meshes.len(), 1);
    let (&id, (name, v, t, p)) = m.meshes.iter().next().unwrap();
    assert_eq!(m.build, [id]);
    assert_eq!(name.as_deref(), Some("sculpture"));
    let (mut at, mut expected) = (0, Vec::new());
    for part in &parts {
        assert_eq!(
            &v[at..at + part.mesh.positions.len()],
            &part.mesh.positions[..]
        );
        expected.extend(part.mesh.triangles.iter().map(|t| t.map(|i| i + at as u32)));
        at += part.mesh.positions.len();
    }
    assert_eq!((v.len(), t), (at, &expected));
    assert_eq!(p.len(), t.len(), "every triangle has its part's base");

    // PrusaSlicer's config: the object's volumes cover its triangles once, in order.
    let entries = formats::unzip(&bytes).unwrap();
    let config = tags(std::str::from_utf8(&entries[SLIC3R_CONFIG]).unwrap());
    let objects: Vec<&Tag> = config.iter().filter(|t| t.name == "object").collect();
    assert_eq!(objects.len(), 1);
    assert_eq!(objects[0].attrs["id"], id.to_string());
    let mut volumes: Vec<(usize, usize, HashMap<&str, &str>)> = Vec::new();
    for tag in &config {
        match tag.name.as_str() {
            "volume" => {
                let n = |k: &str| tag.attrs[k].parse::<usize>().unwrap();
                volumes.push((n("firstid"), n("lastid"), HashMap::new()));
            }
            "metadata" if tag.attrs["type"] == "volume" => {
                let meta = &mut volumes.last_mut().expect("metadata in a volume").2;
                meta.insert(&tag.attrs["key"], &tag.attrs["value"]);
            }
            "metadata" => assert_eq!(
                (tag.attrs["type"].as_str(), tag.attrs["key"].as_str()),
                ("object", "name")
            ),
            _ => {}
        }
    }
    assert_eq!(volumes.len(), parts.len());
    let mut next = 0;
    for (k, ((first, last, meta), part)) in volumes.iter().zip(&parts).enumerate() {
        assert_eq!(*first, next, "volume {k} starts where the one before ended");
        assert_eq!(last + 1 - first, part.mesh.triangles.len());
        assert_eq!(meta["name"], part.name);
        assert_eq!(meta["volume_type"], "ModelPart");
        assert!(p[*first..=*last].iter().all(|&q| q == [k as u32; 3]));
        next = last + 1;
    }
    assert_eq!(next, t.len(), "the volumes cover every triangle");
    // Orca and Bambu Studio read it with PrusaSlicer's loader: an
    // Application naming PrusaSlicer, no model relationships.
    let model = std::str::from_utf8(&entries["3D/3dmodel.model"]).unwrap();
    let (_, app) = model.split_once("<metadata name=\"Application\">").unwrap();
    assert!(app.split('<').next().unwrap().contains("PrusaSlicer"));
    assert!(!entries.contains_key("3D/_rels/3dmodel.model.rels"));

    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "parts.3mf", &bytes);
    let read = formats::read_mesh_parts(&path).unwrap();
    assert_eq!(read.len(), 3);
    for ((name, mesh), part) in read.iter().zip(&parts) {
        assert_eq!((name, mesh), (&part.name, part.mesh));
    }
    let whole = formats::read_mesh(&path).unwrap();
    assert_eq!(whole.triangles.len(), 36);
    let empty = TriMesh::default();
    let mut with_empty = parts.clone();
    with_empty[1].mesh = &empty;
    let e = MeshFormat::ThreeMf.parts_bytes(&with_empty).unwrap_err();
    assert!(e.to_string().contains("\"band2\" has no triangles"), "{e}");
}

#[test]
fn coloured_previews_shade_the_colours_and_the_plain_one_is_unchanged() {
    use futurist::render::{View, render, render_coloured};
    let (mesh, _) = coloured_box();
    let view = View {
        pixels: 96,
        ..View::default()
    };
    let plain = render(&mesh, &view).unwrap();
    let none = render_coloured(&mesh, None, &view).unwrap();
    assert_eq!(plain.png_bytes().unwrap(), none.png_bytes().unwrap());
    let red = vec![[230, 20, 20]; 8];
    let coloured = render_coloured(&mesh, Some(&red), &view).unwrap();
    assert_eq!(coloured.covered, plain.covered);
    let mut reds = 0;
    for (a, b) in plain.rgb.chunks(3).zip(coloured.rgb.chunks(3)) {
        if a != b {
            assert!(b[0] > 3 * b[1] && b[0] > 3 * b[2], "{b:?}");
            reds += 1;
        }
    }
    assert!(
        reds as u64 >= plain.covered * 9 / 10,
        "{reds} of {}",
        plain.covered
    );
    assert!(render_coloured(&mesh, Some(&red[..3]), &view).is_err());
}

fn futurist_check(path: &std::path::Path) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_futurist"))
        .args(["--quiet", "check"])
        .arg(path)
        .args(["--min-wall", "0"])
        .output()
        .unwrap();
    (
        out.status.code().unwrap(),
        String::from_utf8(out.stdout).unwrap(),
    )
}

#[test]
fn check_reports_each_part_of_a_multi_part_3mf() {
    let dir = tempfile::tempdir().unwrap();
    let mut boxes = three_boxes();
    let good = write_temp(
        &dir,
        "good.3mf",
        &MeshFormat::ThreeMf.parts_bytes(&parts_of(&boxes)).unwrap(),
    );
    let (code, out) = futurist_check(&good);
    assert_eq!(code, 0, "{out}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 5, "{out}");
    assert!(lines[0].ends_with("good.3mf: 3 parts"), "{out}");
    for (k, line) in lines.iter().enumerate().skip(1).take(3) {
        assert!(
            line.starts_with(&format!("  part {k} \"band{k}\": 12 triangles")),
            "{out}"
        );
        assert!(line.ends_with(": printable"), "{out}");
    }
    assert_eq!(lines[4], "  printable (every part)");
    boxes[1].triangles.pop();
    let bad = write_temp(
        &dir,
        "bad.3mf",
        &MeshFormat::ThreeMf.parts_bytes(&parts_of(&boxes)).unwrap(),
    );
    let (code, out) = futurist_check(&bad);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("  part 2 \"band2\": 11 triangles"), "{out}");
    assert!(out.ends_with("  NOT printable (part 2)\n"), "{out}");
    // One solid: the output of before parts existed.
    let one = write_temp(
        &dir,
        "one.3mf",
        &MeshFormat::ThreeMf.bytes(&three_boxes()[0]),
    );
    let (code, out) = futurist_check(&one);
    assert_eq!(code, 0, "{out}");
    assert_eq!(out.lines().count(), 2, "{out}");
    assert!(out.ends_with(": 12 triangles, volume 200.0 mm³, 1 body, bbox 10.0 x 5.0 x 4.0 mm, closed, manifold, outward: printable\n  printable\n"), "{out}");
}

/// What `read_mesh_coloured` gives for `bytes` written as `name`.
fn read_coloured(name: &str, bytes: &[u8]) -> (TriMesh, Option<Vec<Rgb>>) {
    let dir = tempfile::tempdir().unwrap();
    formats::read_mesh_coloured(&write_temp(&dir, name, bytes)).unwrap()
}

/// The formats that hold colour and that futurist reads, with a file name for each.
const COLOURED: [(MeshFormat, &str); 3] = [
    (MeshFormat::Ply, "c.ply"),
    (MeshFormat::Obj, "c.obj"),
    (MeshFormat::ThreeMf, "c.3mf"),
];

#[test]
fn coloured_files_read_back_with_their_colours_per_vertex() {
    let (mesh, colours) = coloured_box();
    for (format, name) in COLOURED {
        let bytes = format.coloured_bytes(&mesh, &colours, [9, 9, 9]).unwrap();
        let (back, c) = read_coloured(name, &bytes);
        assert_eq!(back, mesh, "{name}");
        assert_eq!(c.as_deref(), Some(&colours[..]), "{name}");
        // The geometry alone (for check) is what it was.
        let dir = tempfile::tempdir().unwrap();
        let plain = formats::read_mesh(&write_temp(&dir, name, &bytes)).unwrap();
        assert_eq!(plain, mesh, "{name}");
        // A file without colours gives none.
        let uncoloured = read_coloured(name, &format.bytes(&mesh));
        assert_eq!(uncoloured, (mesh.clone(), None), "{name}");
    }
    let stl = MeshFormat::Stl.bytes(&mesh);
    // STL holds none (its corners weld in another order).
    assert_eq!(read_coloured("c.stl", &stl).1, None);
}

#[test]
fn parts_read_back_in_their_colours_and_a_shared_vertex_takes_the_first_parts() {
    let boxes = three_boxes();
    let parts = parts_of(&boxes);
    let expected: Vec<Rgb> = parts.iter().flat_map(|p| [p.colour; 8]).collect();
    for (format, name) in COLOURED {
        let (back, c) = read_coloured(name, &format.parts_bytes(&parts).unwrap());
        assert_eq!(back.positions.len(), 24, "{name}");
        assert_eq!(c.as_deref(), Some(&expected[..]), "{name}");
    }
    // Two boxes sharing the face x = 10: its 4 vertices weld into one, in
    // the colour of the first part (the first corner in file order).
    let touching = [
        TriMesh::cuboid([0.0; 3], [10.0, 5.0, 5.0]),
        TriMesh::cuboid([10.0, 0.0, 0.0], [20.0, 5.0, 5.0]),
    ];
    let parts = parts_of(&touching);
    for (format, name) in COLOURED {
        let (back, c) = read_coloured(name, &format.parts_bytes(&parts).unwrap());
        let c = c.unwrap_or_else(|| panic!("{name}: no colours"));
        assert_eq!(back.positions.len(), 12, "{name}");
        for (p, c) in back.positions.iter().zip(&c) {
            let part = usize::from(p[0] > 10.0);
            assert_eq!(*c, parts[part].colour, "{name}: vertex {p:?}");
        }
    }
}

#[test]
fn ply_float_and_ascii_colours_read_and_a_partly_coloured_obj_has_none() {
    let (mesh, colours) = coloured_box();
    let ply = |format: &str, colour: &str, value: &dyn Fn(u8) -> String| {
        let mut s = format!(
            "ply\nformat {format} 1.0\nelement vertex 8\nproperty float x\nproperty float y\n\
             property float z\nproperty {colour} red\nproperty {colour} green\n\
             property {colour} blue\nelement face 12\nproperty list uchar int vertex_indices\n\
             end_header\n"
        );
        for (p, c) in mesh.positions.iter().zip(&colours) {
            let [r, g, b] = c.map(value);
            s += &format!("{} {} {} {r} {g} {b}\n", p[0], p[1], p[2]);
        }
        for t in &mesh.triangles {
            s += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
        }
        s
    };
    let unit = |v: u8| format!("{:.6}", f32::from(v) / 255.0);
    for (colour, value) in [
        ("uchar", &(|v: u8| v.to_string()) as &dyn Fn(u8) -> String),
        ("float", &unit),
        ("double", &unit),
    ] {
        let text = ply("ascii", colour, value);
        let (back, c) = read_coloured("a.ply", text.as_bytes());
        assert_eq!(back, mesh, "{colour}");
        assert_eq!(c.as_deref(), Some(&colours[..]), "{colour}");
    }
    // Binary float channels.
    let text = ply("ascii", "float", &unit);
    let header = text.split_inclusive("end_header\n").next().unwrap();
    let mut bin = header.replace("ascii", "binary_little_endian").into_bytes();
    for (p, c) in mesh.positions.iter().zip(&colours) {
        for v in p.iter().chain(&c.map(|v| f32::from(v) / 255.0)) {
            bin.extend(v.to_le_bytes());
        }
    }
    for t in &mesh.triangles {
        bin.push(3);
        for i in t {
            bin.extend(i.to_le_bytes());
        }
    }
    let (back, c) = read_coloured("b.ply", &bin);
    assert_eq!(back, mesh);
    assert_eq!(c.as_deref(), Some(&colours[..]));
    // An OBJ with a vertex without colours has none.
    let obj = MeshFormat::Obj
        .coloured_bytes(&mesh, &colours, [0; 3])
        .unwrap();
    let text = String::from_utf8(obj).unwrap();
    let v1 = text.lines().find(|l| l.starts_with("v ")).unwrap();
    let bare = v1.split(' ').take(4).collect::<Vec<_>>().join(" ");
    let partly = text.replacen(v1, &bare, 1);
    assert_eq!(read_coloured("p.obj", partly.as_bytes()), (mesh, None));
}

/// The pixels of `image` near pure red and near pure blue.
fn reds_and_blues(image: &futurist::render::Image) -> (usize, usize) {
    let near = |a: u8, b: u8, c: u8| a > 60 && u16::from(a) > 3 * u16::from(b.max(c));
    image.rgb.chunks(3).fold((0, 0), |(r, b), p| {
        (
            r + usize::from(near(p[0], p[1], p[2])),
            b + usize::from(near(p[2], p[0], p[1])),
        )
    })
}

fn futurist_render(input: &std::path::Path, output: &std::path::Path, extra: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_futurist"))
        .args(["--quiet", "render"])
        .arg(input)
        .arg("-o")
        .arg(output)
        .args(["--pixels", "160"])
        .args(extra)
        .output()
        .unwrap();
    // Quiet: nothing on stderr unless it failed.
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!((out.status.code(), stderr.as_ref()), (Some(0), ""));
}

#[test]
fn render_shows_a_files_colours_and_an_uncoloured_file_as_before() {
    use futurist::render::{View, render, render_coloured};
    // A bar coloured along x by the ramp from red to blue.
    let palette = Palette::parse("#FF0000,#0000FF").unwrap();
    let mesh = TriMesh::cuboid([0.0; 3], [60.0, 10.0, 10.0]);
    let colours: Vec<Rgb> = mesh
        .positions
        .iter()
        .map(|p| palette.at(p[0] / 60.0))
        .collect();
    assert_eq!(
        (palette.at(0.0), palette.at(1.0)),
        ([255, 0, 0], [0, 0, 255])
    );
    let dir = tempfile::tempdir().unwrap();
    let ply = write_temp(
        &dir,
        "bar.ply",
        &MeshFormat::Ply
            .coloured_bytes(&mesh, &colours, [0; 3])
            .unwrap(),
    );
    let view = |k: u32, n: u32| View {
        pixels: 160,
        azimuth: View::default().azimuth + 360.0 * k as f32 / n as f32,
        ..View::default()
    };
    let png = dir.path().join("bar.png");
    futurist_render(&ply, &png, &[]);
    let expected = render_coloured(&mesh, Some(&colours), &view(0, 1)).unwrap();
    assert_eq!(std::fs::read(&png).unwrap(), expected.png_bytes().unwrap());
    let (reds, blues) = reds_and_blues(&expected);
    let covered = expected.covered as usize;
    assert!(
        reds * 8 > covered && blues * 8 > covered,
        "{reds} red, {blues} blue of {covered}"
    );
    let grey = render(&mesh, &view(0, 1)).unwrap();
    assert_eq!(reds_and_blues(&grey), (0, 0));
    // A turntable, each view in colour.
    futurist_render(&ply, &dir.path().join("turn.png"), &["--turntable", "2"]);
    for k in 0..2 {
        let got = std::fs::read(dir.path().join(format!("turn_0{}.png", k + 1))).unwrap();
        let expected = render_coloured(&mesh, Some(&colours), &view(k, 2)).unwrap();
        assert_eq!(got, expected.png_bytes().unwrap(), "view {k}");
    }
    // An uncoloured STL: the grey picture, byte for byte.
    let stl = write_temp(&dir, "bar.stl", &MeshFormat::Stl.bytes(&mesh));
    let plain = dir.path().join("plain.png");
    futurist_render(&stl, &plain, &[]);
    assert_eq!(std::fs::read(&plain).unwrap(), grey.png_bytes().unwrap());
}
