//! Mutated copies of data/pepper.toml (lines dropped, values replaced by
//! extremes, cuts at every length, random byte edits): the configuration is
//! either accepted and valid or refused with a readable `ControllerError`;
//! parsing never panics.

use omnimpc_controller::{Config, ControllerError};
use proptest::prelude::*;

const PEPPER: &str = include_str!("../../../data/pepper.toml");

/// Parses `text`; the error, if any, must be readable. Returns the config.
fn parse(text: &str, what: &str) -> Option<Config> {
    match Config::from_toml_str(text, "mutated.toml") {
        Ok(config) => {
            assert!(config.validate().is_ok(), "{what}: accepted but invalid");
            Some(config)
        }
        Err(e) => {
            let text = e.to_string();
            assert!(!text.trim().is_empty(), "{what}: empty error text");
            assert!(!text.contains('\x1b'), "{what}: ANSI escape in {text:?}");
            // Parse and validation errors alike name the file.
            assert!(
                matches!(
                    e,
                    ControllerError::ConfigParse { .. } | ControllerError::InFile { .. }
                ) && text.starts_with("mutated.toml: "),
                "{what}: {text} names no file"
            );
            None
        }
    }
}

/// `(line index, value start, value end)` of every `key = value` line.
fn values() -> Vec<(usize, usize, usize)> {
    PEPPER
        .lines()
        .enumerate()
        .filter_map(|(i, line)| {
            let code = line.split('#').next().unwrap_or("");
            let eq = code.find('=')?;
            let start = eq + 1 + (code[eq + 1..].len() - code[eq + 1..].trim_start().len());
            Some((i, start, code.trim_end().len()))
        })
        .collect()
}

fn with_line(i: usize, f: impl Fn(&str) -> Option<String>) -> String {
    let mut out = String::new();
    for (k, line) in PEPPER.lines().enumerate() {
        let replaced = if k == i {
            f(line)
        } else {
            Some(line.to_owned())
        };
        if let Some(l) = replaced {
            out.push_str(&l);
            out.push('\n');
        }
    }
    out
}

#[test]
fn control_characters_of_the_input_are_escaped_in_the_error() {
    // Found by the `config_toml` fuzzer: the parser quotes the offending
    // line, raw ESC byte included.
    let text = PEPPER.replacen("# every", "# \x1b[31mevery", 1);
    let e = Config::from_toml_str(&text, "esc.toml").expect_err("ESC in a comment");
    let message = e.to_string();
    assert!(!message.contains('\x1b'), "{message:?}");
    assert!(message.contains("\\u{1b}"), "{message:?}");
}

#[test]
fn dropping_any_key_line_still_gives_a_valid_configuration() {
    // Every key has a default, so a file without any one of them is valid.
    for (i, _, _) in values() {
        let text = with_line(i, |_| None);
        let config = parse(&text, &format!("without line {}", i + 1));
        assert!(config.is_some(), "without line {}", i + 1);
    }
}

#[test]
fn extreme_values_are_accepted_only_when_valid() {
    let extremes = [
        "nan",
        "inf",
        "-inf",
        "-1",
        "0",
        "-0.0",
        "1e308",
        "5e-324",
        "9223372036854775807",
        "-9223372036854775808",
        "\"\"",
        "true",
        "[]",
        "{}",
    ];
    for (i, start, end) in values() {
        for x in extremes {
            let text = with_line(i, |line| {
                Some(format!("{}{x}{}", &line[..start], &line[end..]))
            });
            let what = format!("line {} = {x}", i + 1);
            if let Some(config) = parse(&text, &what) {
                // A non-finite number is never a valid setting.
                assert!(
                    !matches!(x, "nan" | "inf" | "-inf"),
                    "{what}: accepted {config:?}"
                );
            }
        }
    }
}

#[test]
fn every_cut_of_the_file_parses_or_names_the_problem() {
    for cut in (0..=PEPPER.len()).filter(|&c| PEPPER.is_char_boundary(c)) {
        parse(&PEPPER[..cut], &format!("cut at {cut}"));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn random_byte_edits_parse_or_name_the_problem(
        edits in prop::collection::vec((any::<usize>(), any::<u8>(), 0u8..3), 1..8)
    ) {
        let mut bytes = PEPPER.as_bytes().to_vec();
        for &(at, byte, kind) in &edits {
            let at = at % bytes.len();
            match kind {
                0 => bytes[at] ^= 1 << (byte % 8),
                1 => bytes.insert(at, byte),
                _ => { bytes.remove(at); }
            }
        }
        parse(&String::from_utf8_lossy(&bytes), &format!("{edits:?}"));
    }
}
