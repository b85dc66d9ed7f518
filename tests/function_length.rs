//! No function in `src/` is longer than 80 lines, except the tables, matches and templates named
//! under "## Long on purpose" in ARCHITECTURE.md, the one list of them.
//!
//! The scanner is small and reads Rust as text: it skips comments (nested block comments too),
//! string, byte-string and raw-string literals, char and byte literals, and lifetimes, and counts
//! braces in what is left. A `fn` item is the keyword followed by a name; its body is the first
//! `{` outside parentheses and brackets after it (a `;` first means a declaration without a body),
//! and its length runs from the `fn` line to the line of the matching `}`, both counted. A nested
//! `fn` is measured on its own and counts in its parent's lines too; a closure is not an item.
//! It does not expand macros: a function written by `macro_rules!` (`fn $name`) is not measured.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// The longest a function may be, in lines from its `fn` line to its closing brace.
const MAX_LINES: usize = 80;

/// The heading in ARCHITECTURE.md whose list names the functions allowed to be longer.
const HEADING: &str = "## Long on purpose";

/// One `fn` item: its name, the line of its `fn` keyword (1-based) and its length in lines.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Function {
    name: String,
    line: usize,
    lines: usize,
}

/// What the scanner keeps of a source text: names, the punctuation that shapes items, and the
/// line each stands on. Literals, comments and lifetimes leave nothing.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Token {
    Ident(String),
    Punct(char),
}

/// Splits `text` into tokens with their 1-based lines.
fn tokens(text: &str) -> Vec<(Token, usize)> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut line = 1;
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        if c == '\n' {
            line += 1;
            i += 1;
        } else if c.is_whitespace() {
            i += 1;
        } else if c == '/' && next == Some('/') {
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            i = skip_block_comment(&chars, i, &mut line);
        } else if c == '"' {
            i = skip_string(&chars, i + 1, &mut line);
        } else if c == '\'' {
            i = skip_quote(&chars, i, &mut line);
        } else if c.is_alphanumeric() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            let word: String = chars[start..i].iter().collect();
            if let Some(end) = raw_string(&chars, &word, i, &mut line) {
                i = end;
            } else if matches!(word.as_str(), "b" | "c") && chars.get(i) == Some(&'"') {
                i = skip_string(&chars, i + 1, &mut line);
            } else {
                out.push((Token::Ident(word), line));
            }
        } else {
            out.push((Token::Punct(c), line));
            i += 1;
        }
    }
    out
}

/// From the `/` of a `/*`, past its matching `*/` (block comments nest in Rust).
fn skip_block_comment(chars: &[char], mut i: usize, line: &mut usize) -> usize {
    let mut depth = 0;
    while i < chars.len() {
        match (chars[i], chars.get(i + 1).copied()) {
            ('/', Some('*')) => {
                depth += 1;
                i += 2;
            }
            ('*', Some('/')) => {
                depth -= 1;
                i += 2;
                if depth == 0 {
                    return i;
                }
            }
            (c, _) => {
                *line += usize::from(c == '\n');
                i += 1;
            }
        }
    }
    i
}

/// From just after an opening `"`, past the closing one, minding backslash escapes.
fn skip_string(chars: &[char], mut i: usize, line: &mut usize) -> usize {
    while i < chars.len() {
        match chars[i] {
            '\\' => {
                // An escaped newline (a string's line continuation) is still a line.
                *line += usize::from(chars.get(i + 1) == Some(&'\n'));
                i += 2;
            }
            '"' => return i + 1,
            c => {
                *line += usize::from(c == '\n');
                i += 1;
            }
        }
    }
    i
}

/// After the word `r`, `br` or `cr` ending at `i`: if a raw string starts there (`#`s, then `"`),
/// the index past its end (`"` and as many `#`s). `r#name`, a raw identifier, is not one.
fn raw_string(chars: &[char], word: &str, i: usize, line: &mut usize) -> Option<usize> {
    if !matches!(word, "r" | "br" | "cr") {
        return None;
    }
    let mut j = i;
    while chars.get(j) == Some(&'#') {
        j += 1;
    }
    if chars.get(j) != Some(&'"') {
        return None;
    }
    let hashes = j - i;
    j += 1;
    while j < chars.len() {
        if chars[j] == '"' && (1..=hashes).all(|k| chars.get(j + k) == Some(&'#')) {
            return Some(j + 1 + hashes);
        }
        *line += usize::from(chars[j] == '\n');
        j += 1;
    }
    Some(j)
}

/// From a `'`: past a char literal (`'x'`, `'\''`, `'\u{7b}'`, `'{'`) or a lifetime (`'a`).
fn skip_quote(chars: &[char], i: usize, line: &mut usize) -> usize {
    match (chars.get(i + 1), chars.get(i + 2)) {
        (Some('\\'), _) => {
            let mut j = i + 3;
            while j < chars.len() && chars[j] != '\'' {
                j += 1;
            }
            j + 1
        }
        (Some(c), Some('\'')) => {
            *line += usize::from(*c == '\n');
            i + 3
        }
        _ => {
            let mut j = i + 1;
            while j < chars.len() && (chars[j].is_alphanumeric() || chars[j] == '_') {
                j += 1;
            }
            j
        }
    }
}

/// Every `fn` item with a body in `text`, in the order their `fn` keywords stand.
fn functions(text: &str) -> Vec<Function> {
    let toks = tokens(text);
    let mut found = Vec::new();
    for (at, (tok, line)) in toks.iter().enumerate() {
        if *tok != Token::Ident("fn".into()) {
            continue;
        }
        let Some((Token::Ident(name), _)) = toks.get(at + 1) else {
            continue; // `fn(u32) -> u32`, a pointer type, or `fn $name` in a macro
        };
        if let Some(close) = body_end(&toks[at + 2..]) {
            found.push(Function {
                name: name.clone(),
                line: *line,
                lines: close - line + 1,
            });
        }
    }
    found
}

/// Given the tokens after a `fn`'s name, the line of its body's closing brace, or `None` for a
/// declaration without a body.
fn body_end(toks: &[(Token, usize)]) -> Option<usize> {
    let mut nesting = 0usize; // ( and [ in the signature
    let mut depth = 0usize; // { once the body has opened
    for (tok, line) in toks {
        let Token::Punct(c) = tok else { continue };
        match (c, depth) {
            ('(' | '[', 0) => nesting += 1,
            (')' | ']', 0) => nesting = nesting.saturating_sub(1),
            (';', 0) if nesting == 0 => return None,
            ('{', _) if nesting == 0 => depth += 1,
            ('}', 1..) => {
                depth -= 1;
                if depth == 0 {
                    return Some(*line);
                }
            }
            _ => {}
        }
    }
    None
}

/// The entries listed under [`HEADING`]: each list item's first backticked `path::function`.
fn allowed(architecture: &str) -> Vec<String> {
    architecture
        .lines()
        .skip_while(|l| !l.starts_with(HEADING))
        .skip(1)
        .take_while(|l| !l.starts_with("## "))
        .filter_map(|l| l.trim_start().strip_prefix("- "))
        .filter_map(|item| item.split('`').nth(1))
        .map(str::to_string)
        .collect()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn no_function_in_src_is_over_80_lines_unless_listed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let architecture = fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    assert!(
        architecture.lines().any(|l| l.trim() == HEADING),
        "ARCHITECTURE.md has no heading {HEADING:?}"
    );
    let allowed = allowed(&architecture);
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    files.sort();
    let mut long = BTreeSet::new();
    let mut too_long = Vec::new();
    for path in &files {
        let text = fs::read_to_string(path).unwrap();
        let rel = path
            .strip_prefix(root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        for f in functions(&text).into_iter().filter(|f| f.lines > MAX_LINES) {
            let key = format!("{rel}::{}", f.name);
            if !allowed.contains(&key) {
                too_long.push(format!("{rel}:{} {} ({} lines)", f.line, f.name, f.lines));
            }
            long.insert(key);
        }
    }
    let stale: Vec<&String> = allowed.iter().filter(|a| !long.contains(*a)).collect();
    assert!(
        too_long.is_empty(),
        "functions over {MAX_LINES} lines, not under {HEADING:?} in ARCHITECTURE.md \
         (split them into named steps, or list a table, match or template there with why):\n  {}",
        too_long.join("\n  ")
    );
    assert!(
        stale.is_empty(),
        "listed under {HEADING:?} in ARCHITECTURE.md but not a function over {MAX_LINES} lines \
         in src/ (remove the line): {stale:?}"
    );
}

fn lengths(text: &str) -> Vec<(String, usize)> {
    functions(text)
        .into_iter()
        .map(|f| (f.name, f.lines))
        .collect()
}

#[test]
fn a_brace_in_a_string_or_char_does_not_count() {
    let text =
        "fn a() {\n    let s = \"}}\\\"}\";\n    let c = '}';\n    let e = '\\'';\n}\nfn b() {}\n";
    assert_eq!(lengths(text), [("a".into(), 5), ("b".into(), 1)]);
}

#[test]
fn raw_strings_and_raw_identifiers() {
    let text = "fn a() {\n    let s = r#\"}\n\"}\"#;\n    let t = br\"{\";\n    let r#fn = 1;\n}\n";
    assert_eq!(lengths(text), [("a".into(), 6)]);
}

#[test]
fn comments_nested_and_line() {
    let text = "fn a() {\n    // }\n    /* } /* } */ } */\n}\n";
    assert_eq!(lengths(text), [("a".into(), 4)]);
}

#[test]
fn a_nested_fn_is_measured_on_its_own() {
    let text = "fn outer() {\n    fn inner() {\n        1;\n    }\n    inner();\n}\n";
    assert_eq!(lengths(text), [("outer".into(), 6), ("inner".into(), 3)]);
}

#[test]
fn closures_lifetimes_and_fn_types_are_not_items() {
    let text = "fn a<'x>(f: fn(u32) -> u32, s: &'x str) -> impl Fn() + 'x {\n    \
                let g = |v: u32| {\n        v + 1\n    };\n    move || { g(1); }\n}\n";
    assert_eq!(lengths(text), [("a".into(), 6)]);
}

#[test]
fn declarations_without_a_body_are_skipped() {
    let text = "trait T {\n    fn a(&self) -> [u8; 4];\n    fn b(&self) {\n    }\n}\n";
    assert_eq!(lengths(text), [("b".into(), 2)]);
}

#[test]
fn the_list_is_read_from_its_heading_only() {
    let text = "# x\n- `src/a.rs::no`\n## Long on purpose\n\nWhy.\n\n- `src/a.rs::f`: a table\n  \
                - `src/b.rs::g` (to split)\n## Next\n- `src/c.rs::h`\n";
    assert_eq!(allowed(text), ["src/a.rs::f", "src/b.rs::g"]);
}
