//! The page and its scripts, embedded in the binary: the studio serves
//! nothing from disk and fetches nothing at run time. three.js is vendored
//! under assets/studio/vendor/three/ (see its SOURCE.md).

/// The page.
pub const INDEX: &str = include_str!("../../../assets/studio/index.html");

const JS: &str = "text/javascript; charset=utf-8";

/// Every asset: its path under `/assets/`, its type, its bytes.
const ASSETS: &[(&str, &str, &str)] = &[
    ("app.js", JS, include_str!("../../../assets/studio/app.js")),
    (
        "anim.js",
        JS,
        include_str!("../../../assets/studio/anim.js"),
    ),
    (
        "form.js",
        JS,
        include_str!("../../../assets/studio/form.js"),
    ),
    (
        "view.js",
        JS,
        include_str!("../../../assets/studio/view.js"),
    ),
    (
        "style.css",
        "text/css; charset=utf-8",
        include_str!("../../../assets/studio/style.css"),
    ),
    (
        "vendor/three/build/three.module.min.js",
        JS,
        include_str!("../../../assets/studio/vendor/three/build/three.module.min.js"),
    ),
    (
        "vendor/three/build/three.core.min.js",
        JS,
        include_str!("../../../assets/studio/vendor/three/build/three.core.min.js"),
    ),
    (
        "vendor/three/examples/jsm/controls/OrbitControls.js",
        JS,
        include_str!("../../../assets/studio/vendor/three/examples/jsm/controls/OrbitControls.js"),
    ),
    (
        "vendor/three/examples/jsm/loaders/GLTFLoader.js",
        JS,
        include_str!("../../../assets/studio/vendor/three/examples/jsm/loaders/GLTFLoader.js"),
    ),
    (
        "vendor/three/examples/jsm/utils/BufferGeometryUtils.js",
        JS,
        include_str!(
            "../../../assets/studio/vendor/three/examples/jsm/utils/BufferGeometryUtils.js"
        ),
    ),
    (
        "vendor/three/examples/jsm/utils/SkeletonUtils.js",
        JS,
        include_str!("../../../assets/studio/vendor/three/examples/jsm/utils/SkeletonUtils.js"),
    ),
];

/// The asset at `path` (under `/assets/`): its type and its text.
pub fn find(path: &str) -> Option<(&'static str, &'static str)> {
    ASSETS
        .iter()
        .find(|(p, _, _)| *p == path)
        .map(|(_, kind, body)| (*kind, *body))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every module the page's scripts import (by a relative path or
    /// through the import map's `three/addons/`) is embedded.
    #[test]
    fn every_import_is_embedded() {
        for (path, _, body) in ASSETS.iter().filter(|(p, _, _)| p.ends_with(".js")) {
            let dir = path.rsplit_once('/').map_or("", |(d, _)| d);
            for import in body
                .split("from '")
                .skip(1)
                .filter_map(|s| s.split_once('\''))
            {
                let target = import.0;
                let wanted = if let Some(rest) = target.strip_prefix("three/addons/") {
                    format!("vendor/three/examples/jsm/{rest}")
                } else if let Some(rest) = target.strip_prefix("./") {
                    if dir.is_empty() {
                        rest.to_string()
                    } else {
                        format!("{dir}/{rest}")
                    }
                } else if let Some(rest) = target.strip_prefix("../") {
                    let up = dir.rsplit_once('/').map_or("", |(d, _)| d);
                    format!("{up}/{rest}")
                } else {
                    continue;
                };
                assert!(
                    find(&wanted).is_some(),
                    "{path} imports {target}: {wanted} is not embedded"
                );
            }
        }
        assert!(INDEX.contains("/assets/app.js"));
    }
}
