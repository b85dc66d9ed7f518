//! What the studio lets a request do: who may ask (the per-run token, the
//! `Host` and `Origin` headers), which files it may read (the file or the
//! folder named on the command line) and what a page may ask for (never
//! more voxels or copies than the command line allows).
//!
//! Guarantees: a request without the token (query `token`, header
//! `x-futurist-token`, or the cookie the page's own address sets), with a
//! `Host` other than `127.0.0.1:PORT` / `localhost:PORT`, or with an
//! `Origin` other than the server's own is refused before any handler runs;
//! a file is served only when its canonical path is the named file or lies
//! under the named folder (no `..`, no absolute path, no symlink out) and
//! has an animation's extension, or is a folder there holding one mesh
//! sequence (listed as `name/`, the named folder itself as `./`).

use std::path::{Component, Path, PathBuf};

use anyhow::{Context, Result, bail};

/// Extensions of the animations a folder offers.
const ANIMATIONS: [&str; 4] = ["glb", "gltf", "fbx", "bvh"];

/// Most files a folder offers (the walk stops there).
const MAX_FILES: usize = 2000;

/// Deepest folder level walked under the named folder.
const MAX_DEPTH: usize = 6;

/// The per-run token: 128 random bits from the operating system, as hex.
pub fn new_token() -> Result<String> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes).map_err(|e| anyhow::anyhow!("no random source: {e}"))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// Whether `given` is `token`, in time independent of where they differ.
pub fn same_token(given: &str, token: &str) -> bool {
    given.len() == token.len()
        && given
            .bytes()
            .zip(token.bytes())
            .fold(0u8, |acc, (a, b)| acc | (a ^ b))
            == 0
}

/// The cookie that carries the token for the page's own requests (module
/// imports, the GLB), named by the port so two studios do not mix.
pub fn cookie_name(port: u16) -> String {
    format!("futurist-studio-{port}")
}

/// Why a request is refused before it reaches a handler, with its status.
pub fn refuse(
    port: u16,
    token: &str,
    host: Option<&str>,
    origin: Option<&str>,
    given: &[&str],
) -> Option<(u16, &'static str)> {
    let own = [format!("127.0.0.1:{port}"), format!("localhost:{port}")];
    if !host.is_some_and(|h| own.iter().any(|o| o.eq_ignore_ascii_case(h))) {
        return Some((
            403,
            "the Host header must be 127.0.0.1:PORT or localhost:PORT",
        ));
    }
    if let Some(o) = origin
        && !own
            .iter()
            .any(|h| o.eq_ignore_ascii_case(&format!("http://{h}")))
    {
        return Some((403, "requests from another site's page are refused"));
    }
    if !given.iter().any(|g| same_token(g, token)) {
        return Some((
            401,
            "missing or wrong token (open the address the studio printed)",
        ));
    }
    None
}

/// The cookie's value in a `Cookie` header.
pub fn cookie_value<'a>(header: &'a str, name: &str) -> Option<&'a str> {
    header.split(';').find_map(|kv| {
        let (k, v) = kv.trim().split_once('=')?;
        (k == name).then_some(v)
    })
}

/// The files the studio may read: one file, or the animations under a folder.
#[derive(Debug, Clone)]
pub struct Files {
    /// The canonical file or folder named on the command line.
    root: PathBuf,
    /// Whether `root` is a folder.
    folder: bool,
}

impl Files {
    /// The file or folder `named` (the working directory when `None`).
    ///
    /// # Errors
    /// A path that does not exist.
    pub fn new(named: Option<&Path>) -> Result<Files> {
        let named = named.unwrap_or(Path::new("."));
        let root = named
            .canonicalize()
            .with_context(|| format!("{}: cannot open", named.display()))?;
        Ok(Files {
            folder: root.is_dir(),
            root,
        })
    }

    /// The names a page may ask for, relative to the folder (or the file's
    /// own name), sorted.
    pub fn list(&self) -> Vec<String> {
        if !self.folder {
            return vec![self.file_name()];
        }
        if futurist::scene::is_sequence_folder(&self.root) {
            return vec!["./".into()];
        }
        let mut out = Vec::new();
        walk(&self.root, &self.root, 0, &mut out);
        out.sort();
        out
    }

    fn file_name(&self) -> String {
        self.root
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }

    /// The file a page names (`""` for the only one, or the first one),
    /// canonical.
    ///
    /// # Errors
    /// A name that is absolute, climbs out (`..`), leads out through a
    /// symlink, is no animation, or does not exist.
    pub fn resolve(&self, name: &str) -> Result<PathBuf> {
        if !self.folder {
            if name.is_empty() || name == self.file_name() {
                return Ok(self.root.clone());
            }
            bail!("only {} can be opened", self.file_name());
        }
        let name = if name.is_empty() {
            self.list().into_iter().next().unwrap_or_default()
        } else {
            name.to_string()
        };
        if let Some(folder) = name.strip_suffix('/') {
            return self.sequence(folder);
        }
        let rel = Path::new(&name);
        if name.is_empty() || !rel.components().all(|c| matches!(c, Component::Normal(_))) {
            bail!("{name:?} is not a file under the studio's folder");
        }
        let path = self
            .root
            .join(rel)
            .canonicalize()
            .with_context(|| format!("{name}: no such file"))?;
        if !path.starts_with(&self.root) || !path.is_file() || !is_animation(&path) {
            bail!("{name:?} is not an animation under the studio's folder");
        }
        Ok(path)
    }
}

impl Files {
    /// The sequence folder `folder` names (`.` for the named folder),
    /// canonical.
    fn sequence(&self, folder: &str) -> Result<PathBuf> {
        let rel = Path::new(folder);
        let plain = rel.components().all(|c| matches!(c, Component::Normal(_)));
        if !(folder == "." || (!folder.is_empty() && plain)) {
            bail!("{folder:?} is not a folder under the studio's folder");
        }
        let path = self
            .root
            .join(rel)
            .canonicalize()
            .with_context(|| format!("{folder}/: no such folder"))?;
        if !path.starts_with(&self.root) || !futurist::scene::is_sequence_folder(&path) {
            bail!("{folder:?} is not a mesh sequence under the studio's folder");
        }
        Ok(path)
    }
}

fn is_animation(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| ANIMATIONS.iter().any(|a| a.eq_ignore_ascii_case(e)))
}

/// Adds the animations under `dir` (no symlinks followed) to `out`.
fn walk(root: &Path, dir: &Path, depth: usize, out: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.flatten().collect();
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        if out.len() >= MAX_FILES {
            return;
        }
        let Ok(kind) = e.file_type() else { continue };
        let path = e.path();
        if kind.is_dir() && futurist::scene::is_sequence_folder(&path) {
            if let Ok(rel) = path.strip_prefix(root) {
                out.push(format!("{}/", rel.to_string_lossy().replace('\\', "/")));
            }
        } else if kind.is_dir() && depth < MAX_DEPTH {
            walk(root, &path, depth + 1, out);
        } else if kind.is_file()
            && is_animation(&path)
            && let Ok(rel) = path.strip_prefix(root)
        {
            out.push(rel.to_string_lossy().replace('\\', "/"));
        }
    }
}

/// An export's file stem: letters, digits, `-` and `_`, 1 to 64 of them.
///
/// # Errors
/// Anything else (a path, a dot, an empty name).
pub fn export_name(name: &str) -> Result<&str> {
    let ok = (1..=64).contains(&name.len())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !ok {
        bail!("an export's name is 1 to 64 letters, digits, '-' or '_'");
    }
    Ok(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A folder of numbered frames is offered as `name/` and resolved
    /// there; the named folder itself as `./`; nothing climbs out.
    #[test]
    fn sequence_folders_are_offered_and_confined() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().join("r");
        let (wave, other) = (root.join("wave"), root.join("notes"));
        std::fs::create_dir_all(&wave).unwrap();
        std::fs::create_dir_all(&other).unwrap();
        for k in 1..=3 {
            std::fs::write(wave.join(format!("w_{k:04}.obj")), "v 0 0 0\n").unwrap();
        }
        std::fs::write(other.join("readme.txt"), "x").unwrap();
        let files = Files::new(Some(&root)).unwrap();
        assert_eq!(files.list(), vec!["wave/".to_string()]);
        assert_eq!(
            files.resolve("wave/").unwrap(),
            wave.canonicalize().unwrap()
        );
        assert_eq!(files.resolve("").unwrap(), wave.canonicalize().unwrap());
        for bad in ["notes/", "../r/wave/", "/wave/", "./", "wave/../wave/"] {
            assert!(files.resolve(bad).is_err(), "{bad}");
        }
        let itself = Files::new(Some(&wave)).unwrap();
        assert_eq!(itself.list(), vec!["./".to_string()]);
        assert_eq!(itself.resolve("./").unwrap(), wave.canonicalize().unwrap());
    }

    #[test]
    fn hosts_origins_and_tokens() {
        let t = "abc123";
        let ok = refuse(8000, t, Some("127.0.0.1:8000"), None, &[t]);
        assert_eq!(ok, None);
        let local = Some("http://localhost:8000");
        assert_eq!(refuse(8000, t, Some("localhost:8000"), local, &[t]), None);
        let bad_host = refuse(8000, t, Some("evil.example:8000"), None, &[t]);
        assert_eq!(bad_host.map(|r| r.0), Some(403));
        let foreign = refuse(
            8000,
            t,
            Some("127.0.0.1:8000"),
            Some("http://evil.example"),
            &[t],
        );
        assert_eq!(foreign.map(|r| r.0), Some(403));
        let no_token = refuse(8000, t, Some("127.0.0.1:8000"), None, &["abc124"]);
        assert_eq!(no_token.map(|r| r.0), Some(401));
        assert_eq!(
            cookie_value("a=1; futurist-studio-8=x", "futurist-studio-8"),
            Some("x")
        );
        assert!(export_name("walk_2").is_ok());
        for bad in ["", "../x", "a.b", "a/b"] {
            assert!(export_name(bad).is_err(), "{bad}");
        }
        assert_eq!(new_token().map(|t| t.len()).ok(), Some(32));
    }
}
