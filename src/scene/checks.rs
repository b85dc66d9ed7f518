//! The glTF 2.0 rules the Khronos glTF-Validator reports as errors that the
//! loader's other checks do not already refuse, and [`HARMLESS`]: the errors
//! futurist may read through because they cannot change the geometry or the
//! motion it reads.

/// Validator error codes that cannot change what futurist makes, each with
/// the JSON pointer prefix it is harmless under ("" for anywhere) and why.
pub const HARMLESS: &[(&str, &str, &str)] = &[];

/// Whether the validator's error `code` at JSON `pointer` is [`HARMLESS`].
#[must_use]
pub fn harmless(code: &str, pointer: &str) -> bool {
    HARMLESS
        .iter()
        .any(|(c, under, _)| *c == code && pointer.starts_with(under))
}
