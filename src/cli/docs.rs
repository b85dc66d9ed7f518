//! `docs/cli.md`, rendered from the command line's own definition
//! ([`Cli`]), so the reference cannot drift from the flags.
//!
//! Every visible subcommand gets its about, its usage line as `--help`
//! prints it, every visible argument (short and long names, value name,
//! default, possible values with their help, help text) and its examples
//! (`after_help`). Hidden arguments and subcommands stay out; `-h`/`--help`
//! and `-V`/`--version` are said once, and the global `--quiet` is listed
//! once, under the top-level command.
//!
//! The tests compare the rendering with the committed `docs/cli.md` (and
//! write it when `FUTURIST_BLESS=1`), and check that every relative link
//! in the repository's Markdown names a file that exists inside it.
#![cfg(test)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::{Arg, ArgAction, Command, CommandFactory};

use super::Cli;

/// The command that regenerates `docs/cli.md`.
const BLESS: &str = "FUTURIST_BLESS=1 cargo test --release --bin futurist docs";

/// `docs/cli.md` as the current definition renders it.
fn markdown() -> String {
    let mut cmd = Cli::command();
    cmd.build();
    let mut out = String::new();
    let name = cmd.get_name().to_string();
    let _ = writeln!(out, "# The `{name}` command line\n");
    let _ = writeln!(
        out,
        "<!-- Generated from the clap definition by src/cli/docs.rs; do not edit by hand.\n     \
         Regenerate with: {BLESS} -->\n"
    );
    if let Some(about) = cmd.get_long_about().or(cmd.get_about()) {
        let _ = writeln!(out, "{about}\n");
    }
    usage(&mut out, &mut cmd);
    let _ = writeln!(
        out,
        "Every command takes `-h`, `--help` (this text, in the terminal); \
         `{name} --version` prints the version.\n"
    );
    arguments(&mut out, &cmd, false);
    let subs: Vec<&Command> = cmd.get_subcommands().filter(|s| shown(s)).collect();
    let _ = writeln!(out, "Commands:\n");
    for sub in &subs {
        let about = sub.get_about().map(|a| a.to_string()).unwrap_or_default();
        let anchor = format!("{name}-{}", sub.get_name());
        let _ = writeln!(out, "- [`{}`](#{anchor}): {about}", sub.get_name());
    }
    out.push('\n');
    for sub in subs {
        subcommand(&mut out, &name, &mut sub.clone());
    }
    while out.ends_with("\n\n") {
        out.pop();
    }
    out
}

/// A subcommand that is listed (not hidden, not clap's own `help`).
fn shown(cmd: &Command) -> bool {
    !cmd.is_hide_set() && cmd.get_name() != "help"
}

/// One subcommand's section.
fn subcommand(out: &mut String, parent: &str, cmd: &mut Command) {
    let _ = writeln!(out, "## {parent} {}\n", cmd.get_name());
    if let Some(about) = cmd.get_long_about().or(cmd.get_about()) {
        let _ = writeln!(out, "{about}\n");
    }
    usage(out, cmd);
    arguments(out, cmd, true);
    if let Some(after) = cmd.get_after_long_help().or(cmd.get_after_help()) {
        let _ = writeln!(out, "```text\n{}\n```\n", after.to_string().trim_end());
    }
}

/// The usage line, as `--help` prints it.
fn usage(out: &mut String, cmd: &mut Command) {
    let line = cmd.render_usage().to_string();
    let line = line.trim().trim_start_matches("Usage:").trim();
    let _ = writeln!(out, "```text\n{line}\n```\n");
}

/// The positional arguments, then the options; `sub` leaves out the
/// global ones, which the top-level section lists.
fn arguments(out: &mut String, cmd: &Command, sub: bool) {
    let listed = |a: &&Arg| {
        let left_out = a.is_hide_set()
            || matches!(a.get_id().as_str(), "help" | "version")
            || (sub && a.is_global_set());
        !left_out
    };
    let positional: Vec<&Arg> = cmd
        .get_arguments()
        .filter(listed)
        .filter(|a| a.is_positional())
        .collect();
    let options: Vec<&Arg> = cmd
        .get_arguments()
        .filter(listed)
        .filter(|a| !a.is_positional())
        .collect();
    for (title, args) in [("Arguments", positional), ("Options", options)] {
        if args.is_empty() {
            continue;
        }
        let title = if sub || title == "Arguments" {
            title
        } else {
            "Options of every command"
        };
        let _ = writeln!(out, "{title}:\n");
        for arg in args {
            argument(out, arg);
        }
        out.push('\n');
    }
}

/// One argument as a list item: its names and value, then what it is.
fn argument(out: &mut String, arg: &Arg) {
    let takes = arg.get_action().takes_values();
    let values: Vec<String> = arg
        .get_value_names()
        .map(|v| v.iter().map(|n| format!("<{n}>")).collect())
        .unwrap_or_else(|| vec![format!("<{}>", arg.get_id().as_str().to_uppercase())]);
    let mut head = if arg.is_positional() {
        values.join(" ")
    } else {
        let mut names: Vec<String> = arg
            .get_short_and_visible_aliases()
            .unwrap_or_default()
            .iter()
            .map(|c| format!("-{c}"))
            .collect();
        names.extend(
            arg.get_long_and_visible_aliases()
                .unwrap_or_default()
                .iter()
                .map(|l| format!("--{l}")),
        );
        let names = names.join(", ");
        if takes {
            format!("{names} {}", values.join(" "))
        } else {
            names
        }
    };
    head = format!("`{head}`");
    let mut notes = Vec::new();
    if arg.is_required_set() {
        notes.push("required".to_string());
    }
    if matches!(arg.get_action(), ArgAction::Append) {
        notes.push("repeatable".to_string());
    }
    if !notes.is_empty() {
        head = format!("{head} ({})", notes.join(", "));
    }
    let help = arg
        .get_long_help()
        .or(arg.get_help())
        .map(|h| h.to_string())
        .unwrap_or_default();
    let _ = writeln!(out, "- {head}: {}", indent(help.trim()));
    if takes {
        details(out, arg);
    }
}

/// An argument's default and possible values, as sub-items.
fn details(out: &mut String, arg: &Arg) {
    let defaults: Vec<String> = arg
        .get_default_values()
        .iter()
        .map(|d| format!("`{}`", d.to_string_lossy()))
        .collect();
    if !defaults.is_empty() {
        let _ = writeln!(out, "  - default: {}", defaults.join(", "));
    }
    let possible: Vec<_> = arg
        .get_possible_values()
        .into_iter()
        .filter(|p| !p.is_hide_set())
        .collect();
    if possible.is_empty() {
        return;
    }
    let described = possible.iter().any(|p| p.get_help().is_some());
    if !described {
        let names: Vec<String> = possible
            .iter()
            .map(|p| format!("`{}`", p.get_name()))
            .collect();
        let _ = writeln!(out, "  - values: {}", names.join(", "));
        return;
    }
    let _ = writeln!(out, "  - values:");
    for p in possible {
        match p.get_help() {
            Some(h) => {
                let _ = writeln!(out, "    - `{}`: {}", p.get_name(), h);
            }
            None => {
                let _ = writeln!(out, "    - `{}`", p.get_name());
            }
        }
    }
}

/// Continuation lines of a list item, indented under it.
fn indent(text: &str) -> String {
    text.lines()
        .map(str::trim_end)
        .collect::<Vec<_>>()
        .join("\n  ")
        .replace("\n  \n", "\n\n")
}

/// The repository's root.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn docs_cli_md_is_current() {
    let path = root().join("docs/cli.md");
    let rendered = markdown();
    if std::env::var_os("FUTURIST_BLESS").is_some_and(|v| v == "1") {
        let tmp = path.with_extension("md.tmp");
        std::fs::write(&tmp, &rendered).unwrap();
        std::fs::rename(&tmp, &path).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed != rendered {
        let line = committed
            .lines()
            .zip(rendered.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| committed.lines().count().min(rendered.lines().count()));
        panic!(
            "docs/cli.md is stale: run {BLESS} (first difference at line {})",
            line + 1
        );
    }
}

#[test]
fn docs_cli_md_lists_every_visible_flag_and_no_hidden_one() {
    let text = markdown();
    let mut cmd = Cli::command();
    cmd.build();
    for sub in cmd.get_subcommands().filter(|s| shown(s)) {
        assert!(text.contains(&format!("## futurist {}\n", sub.get_name())));
        for arg in sub.get_arguments() {
            let Some(long) = arg.get_long() else { continue };
            let written =
                text.contains(&format!("`--{long}")) || text.contains(&format!(", --{long}"));
            let wanted = !arg.is_hide_set();
            assert_eq!(written, wanted, "--{long} of {}", sub.get_name());
        }
    }
}

/// Relative links in `file`'s Markdown: `](target)`, less any `#anchor`
/// and ` "title"`, web addresses left out.
fn links(file: &Path) -> Vec<(String, Option<String>)> {
    let text = std::fs::read_to_string(file).unwrap();
    let mut found = Vec::new();
    let mut rest = text.as_str();
    while let Some(at) = rest.find("](") {
        rest = &rest[at + 2..];
        let Some(end) = rest.find(')') else { break };
        let target = rest[..end].split_whitespace().next().unwrap_or("");
        rest = &rest[end..];
        if target.contains("://") || target.starts_with("mailto:") {
            continue;
        }
        let (path, anchor) = match target.split_once('#') {
            Some((p, a)) => (p.to_string(), Some(a.to_string())),
            None => (target.to_string(), None),
        };
        found.push((path, anchor));
    }
    found
}

/// GitHub's anchors for a Markdown file's headings.
fn anchors(text: &str) -> Vec<String> {
    text.lines()
        .filter(|l| l.starts_with('#'))
        .map(|l| {
            l.trim_start_matches('#')
                .trim()
                .to_lowercase()
                .chars()
                .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
                .map(|c| if c == ' ' { '-' } else { c })
                .collect()
        })
        .collect()
}

#[test]
fn docs_links_resolve_inside_the_repository() {
    let root = root().canonicalize().unwrap();
    let mut files = vec![
        root.join("README.md"),
        root.join("ARCHITECTURE.md"),
        root.join("CHANGELOG.md"),
        root.join("tests/data/README.md"),
    ];
    for entry in std::fs::read_dir(root.join("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "md") {
            files.push(path);
        }
    }
    files.sort();
    for file in files.iter().filter(|f| f.exists()) {
        for (target, anchor) in links(file) {
            let dir = file.parent().unwrap();
            let to = if target.is_empty() {
                file.clone()
            } else {
                dir.join(&target)
            };
            let shown = format!(
                "{} -> {target}",
                file.strip_prefix(&root).unwrap().display()
            );
            let to = to
                .canonicalize()
                .unwrap_or_else(|_| panic!("{shown}: no such file"));
            assert!(to.starts_with(&root), "{shown}: outside the repository");
            let (Some(anchor), true) = (anchor, to.extension().is_some_and(|e| e == "md")) else {
                continue;
            };
            let text = std::fs::read_to_string(&to).unwrap();
            assert!(
                anchors(&text).contains(&anchor),
                "{shown}#{anchor}: no such heading"
            );
        }
    }
}
