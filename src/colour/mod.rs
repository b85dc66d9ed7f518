//! Colour for outputs that show time: palettes that map a time in [0, 1] to
//! an sRGB colour ([`palette`]). The writers that store colours are in
//! [`crate::mesh::formats`] ([`MeshFormat::coloured_bytes`] and
//! [`MeshFormat::parts_bytes`]); the coloured preview is
//! [`crate::render::render_coloured`].
//!
//! Colours are 8-bit sRGB ([`palette::Rgb`]) everywhere in the library; a
//! format whose colours are linear (glTF) is converted when written, with
//! [`palette::srgb_to_linear`] and back with [`palette::linear_to_srgb`], so
//! that a round trip gives the same bytes.
//!
//! [`MeshFormat::coloured_bytes`]: crate::mesh::formats::MeshFormat::coloured_bytes
//! [`MeshFormat::parts_bytes`]: crate::mesh::formats::MeshFormat::parts_bytes

pub mod palette;
