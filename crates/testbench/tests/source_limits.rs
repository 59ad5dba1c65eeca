//! The workspace's size rules, checked on its own sources: no library or
//! command-line source file over 1,000 lines and no function over 120 lines,
//! tests excepted (`tests/` and `benches/` folders, and a file's trailing
//! `#[cfg(test)] mod`).
//!
//! The scan is lexical: a function starts at a line whose first tokens are
//! `fn name` (after `pub`, `pub(crate)`, `const`, `async`, `unsafe`,
//! `extern "C"`) and ends where its braces balance, with braces inside string
//! and character literals and `//` comments ignored.

use std::path::{Path, PathBuf};

const MAX_FILE_LINES: usize = 1_000;
const MAX_FUNCTION_LINES: usize = 120;

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("the workspace root exists")
}

/// Every `.rs` file below `dir`, outside `tests/`, `benches/`, `fuzz/` and `target/`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.filter_map(Result::ok).map(|e| e.path()).collect();
    entries.sort();
    for path in entries {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if path.is_dir() {
            if !matches!(name, "tests" | "benches" | "fuzz" | "target") {
                sources(&path, out);
            }
        } else if name.ends_with(".rs") {
            out.push(path);
        }
    }
}

/// The lines of a file up to its trailing `#[cfg(test)] mod ...`.
fn non_test_lines(text: &str) -> Vec<&str> {
    let lines: Vec<&str> = text.lines().collect();
    let end = (0..lines.len())
        .find(|&i| {
            lines[i].trim() == "#[cfg(test)]"
                && lines
                    .get(i + 1)
                    .is_some_and(|next| next.trim_start().starts_with("mod "))
        })
        .unwrap_or(lines.len());
    lines[..end].to_vec()
}

/// The function name if `line` opens a function item.
fn function_name(line: &str) -> Option<&str> {
    let mut rest = line.trim_start();
    loop {
        let before = rest;
        for prefix in [
            "pub(crate) ",
            "pub(super) ",
            "pub ",
            "const ",
            "async ",
            "unsafe ",
        ] {
            if let Some(r) = rest.strip_prefix(prefix) {
                rest = r.trim_start();
            }
        }
        if let Some(r) = rest.strip_prefix("extern \"C\" ") {
            rest = r.trim_start();
        }
        if rest == before {
            break;
        }
    }
    let name = rest.strip_prefix("fn ")?;
    let end = name
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(name.len());
    (end > 0).then(|| &name[..end])
}

/// Net brace count of one line, ignoring literals and `//` comments.
fn brace_delta(line: &str) -> (i64, bool) {
    let mut delta = 0;
    let mut opened = false;
    let mut chars = line.chars().peekable();
    let mut in_string = false;
    while let Some(c) = chars.next() {
        if in_string {
            match c {
                '\\' => {
                    chars.next();
                }
                '"' => in_string = false,
                _ => {}
            }
            continue;
        }
        match c {
            '"' => in_string = true,
            '/' if chars.peek() == Some(&'/') => break,
            '\'' => {
                // A character literal such as '{' or '\n' (a lifetime has no closing quote).
                let mut probe = chars.clone();
                let first = probe.next();
                let second = probe.next();
                if first == Some('\\') {
                    chars.next();
                    chars.next();
                    for c in chars.by_ref() {
                        if c == '\'' {
                            break;
                        }
                    }
                } else if second == Some('\'') {
                    chars.next();
                    chars.next();
                }
            }
            '{' => {
                delta += 1;
                opened = true;
            }
            '}' => delta -= 1,
            _ => {}
        }
    }
    (delta, opened)
}

/// `(name, first line, length)` of every function in `lines`.
fn functions(lines: &[&str]) -> Vec<(String, usize, usize)> {
    let mut found = Vec::new();
    for (start, line) in lines.iter().enumerate() {
        let Some(name) = function_name(line) else {
            continue;
        };
        let mut depth = 0;
        let mut opened = false;
        for (offset, body_line) in lines[start..].iter().enumerate() {
            let (delta, opens) = brace_delta(body_line);
            depth += delta;
            opened |= opens;
            if !opened && body_line.trim_end().ends_with(';') {
                break; // a declaration without a body
            }
            if opened && depth <= 0 {
                found.push((name.to_string(), start + 1, offset + 1));
                break;
            }
        }
    }
    found
}

#[test]
fn the_scanner_measures_functions_and_skips_literals() {
    let text = "pub fn a() {\n    let s = \"}\";\n    let c = '{';\n}\nfn b<'x>(v: &'x u8) -> u8 {\n    *v // }\n}\nfn decl();\n";
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        functions(&lines),
        vec![("a".to_string(), 1, 4), ("b".to_string(), 5, 3)]
    );
    let with_tests = "fn x() {}\n#[cfg(test)]\nmod tests {\n fn long() {}\n}\n";
    assert_eq!(non_test_lines(with_tests).len(), 1);
}

#[test]
fn no_source_file_or_function_over_the_limits() {
    let root = workspace_root();
    let mut files = Vec::new();
    for top in ["crates", "xtask", "examples"] {
        sources(&root.join(top), &mut files);
    }
    assert!(files.len() > 50, "found only {} source files", files.len());
    let mut offenders = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).expect("a readable source file");
        let lines = non_test_lines(&text);
        let shown = file
            .strip_prefix(&root)
            .unwrap_or(file)
            .display()
            .to_string();
        if lines.len() > MAX_FILE_LINES {
            offenders.push(format!(
                "{shown}: {} lines (max {MAX_FILE_LINES})",
                lines.len()
            ));
        }
        for (name, line, length) in functions(&lines) {
            if length > MAX_FUNCTION_LINES {
                offenders.push(format!(
                    "{shown}:{line}: fn {name} is {length} lines (max {MAX_FUNCTION_LINES})"
                ));
            }
        }
    }
    assert!(
        offenders.is_empty(),
        "over the size limits:\n{}",
        offenders.join("\n")
    );
}
