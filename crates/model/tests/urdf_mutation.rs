//! Mutated copies of the shipped Pepper URDF (numbers replaced by extremes,
//! lines dropped, cuts at every length, XML pieces spliced in): the loader and
//! the model derivation either succeed or return a readable `ModelError`;
//! nothing panics, and every non-finite number of the file (masses,
//! inertias, origins, axes, collision shapes, joint limits) is refused with
//! an error naming the file, the link or joint and the field.

use omnimpc_model::{
    ModelError, PEPPER_URDF, RobotDescription, RobotModel, RobotSettings, SupportSettings,
};
use proptest::prelude::*;

fn readable(e: &ModelError, what: &str) {
    let text = e.to_string();
    assert!(!text.trim().is_empty(), "{what}: empty error text");
    assert!(!text.contains('\x1b'), "{what}: ANSI escape in {text:?}");
}

/// Loads `urdf` and derives the model; `Ok` if both succeeded.
fn load(urdf: &str, what: &str) -> Result<RobotModel, ()> {
    let description = RobotDescription::from_urdf_str(urdf, "mutated.urdf").map_err(|e| {
        readable(&e, what);
        assert!(
            e.to_string().contains("mutated.urdf"),
            "{what}: {e} names no file"
        );
    })?;
    RobotModel::from_description(
        description,
        &RobotSettings::default(),
        &SupportSettings::default(),
    )
    .map_err(|e| readable(&e, what))
}

/// Byte ranges of every number inside an attribute value (`"..."`).
fn numbers() -> Vec<(usize, usize)> {
    let bytes = PEPPER_URDF.as_bytes();
    let mut out = Vec::new();
    let mut in_value = false;
    let mut start = None;
    for (i, &b) in bytes.iter().enumerate() {
        let numeric = b.is_ascii_digit() || matches!(b, b'.' | b'-' | b'+' | b'e');
        if b == b'"' {
            in_value = !in_value;
        }
        match (in_value && numeric, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                let token = &PEPPER_URDF[s..i];
                if token.parse::<f64>().is_ok() {
                    out.push((s, i));
                }
                start = None;
            }
            _ => {}
        }
    }
    out
}

/// Whether the number at byte `at` is one the loader checks for finiteness:
/// every number of data/pepper.urdf's elements (masses, inertias, inertial,
/// joint and collision origins, axes, collision shapes, joint limits).
fn guarded(at: usize) -> bool {
    let before = &PEPPER_URDF[..at];
    let tag = before[before.rfind('<').unwrap_or(0)..]
        .split_whitespace()
        .next()
        .unwrap_or("");
    matches!(
        tag,
        "<mass" | "<inertia" | "<origin" | "<axis" | "<limit" | "<box" | "<cylinder" | "<sphere"
    )
}

/// The element (`link 'X'` or `joint 'X'`) the byte `at` is inside.
fn element_at(at: usize) -> String {
    let before = &PEPPER_URDF[..at];
    let open = before.rfind("<link ").max(before.rfind("<joint "));
    let start = open.expect("inside an element");
    let kind = if before[start..].starts_with("<link") {
        "link"
    } else {
        "joint"
    };
    let name_at = before[start..].find("name=\"").expect("a name") + start + 6;
    let end = PEPPER_URDF[name_at..].find('"').unwrap() + name_at;
    format!("{kind} '{}'", &PEPPER_URDF[name_at..end])
}

/// Every non-finite number the loader checks is refused, and the error names
/// the link or joint.
#[test]
fn non_finite_numbers_are_refused_naming_the_link_or_joint() {
    let mut accepted = Vec::new();
    let mut unnamed = Vec::new();
    let mut checked = 0;
    for (s, e) in numbers() {
        if !guarded(s) {
            continue;
        }
        for x in ["nan", "inf", "-inf"] {
            let urdf = format!("{}{x}{}", &PEPPER_URDF[..s], &PEPPER_URDF[e..]);
            let what = format!("{} at byte {s} -> {x:?}", &PEPPER_URDF[s..e]);
            checked += 1;
            match RobotDescription::from_urdf_str(&urdf, "nan.urdf") {
                Ok(_) => accepted.push(what),
                Err(error) => {
                    let text = error.to_string();
                    if !text.contains("nan.urdf") || !text.contains(&element_at(s)) {
                        unnamed.push(format!("{what}: {text}"));
                    }
                }
            }
        }
    }
    assert!(checked > 300, "{checked} cases");
    assert!(
        accepted.is_empty(),
        "accepted non-finite values: {accepted:?}"
    );
    assert!(
        unnamed.is_empty(),
        "errors not naming the file and element: {unnamed:?}"
    );
}

#[test]
fn the_number_scan_finds_the_masses_and_inertias() {
    let n = numbers();
    assert!(n.len() > 100, "{}", n.len());
    assert!(n.iter().any(|&(s, e)| &PEPPER_URDF[s..e] == "3.99533"));
}

#[test]
fn extreme_numbers_never_reach_an_accepted_model_as_non_finite() {
    let mut accepted_non_finite = Vec::new();
    for (s, e) in numbers() {
        for x in [
            "nan", "inf", "-inf", "-1", "0", "1e308", "-1e308", "5e-324", "",
        ] {
            let urdf = format!("{}{x}{}", &PEPPER_URDF[..s], &PEPPER_URDF[e..]);
            let what = format!("{} at byte {s} -> {x:?}", &PEPPER_URDF[s..e]);
            if let Ok(model) = load(&urdf, &what)
                && matches!(x, "nan" | "inf" | "-inf")
                && guarded(s)
            {
                let reduced = format!("{model:?}");
                if reduced.contains("NaN") || reduced.contains("inf") {
                    accepted_non_finite.push(what);
                }
            }
        }
    }
    assert!(
        accepted_non_finite.is_empty(),
        "non-finite values in accepted models: {accepted_non_finite:?}"
    );
}

#[test]
fn dropping_any_line_loads_or_names_the_problem() {
    let lines: Vec<&str> = PEPPER_URDF.lines().collect();
    for i in 0..lines.len() {
        let mut urdf = lines[..i].join("\n");
        urdf.push('\n');
        urdf.push_str(&lines[i + 1..].join("\n"));
        let _ = load(&urdf, &format!("without line {}", i + 1));
    }
}

#[test]
fn every_cut_loads_or_names_the_problem() {
    for cut in (0..=PEPPER_URDF.len()).filter(|&c| PEPPER_URDF.is_char_boundary(c)) {
        let _ = load(&PEPPER_URDF[..cut], &format!("cut at {cut}"));
    }
}

/// Pieces of XML and URDF that break structure when spliced in anywhere.
const SPLICES: [&str; 10] = [
    "<",
    "/>",
    "\"",
    "&amp;",
    "&bogus;",
    "<![CDATA[",
    "<link name=\"torso\"/>",
    "</joint>",
    "<!--",
    "\u{1F916}",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn random_splices_load_or_name_the_problem(
        splices in prop::collection::vec((any::<usize>(), 0usize..40, 0..SPLICES.len()), 1..6)
    ) {
        let mut urdf = PEPPER_URDF.to_owned();
        for &(at, removed, piece) in &splices {
            // Replace `removed` bytes at a character boundary by the piece.
            let floor = |mut i: usize| { while !urdf.is_char_boundary(i) { i -= 1; } i };
            let start = floor(at % urdf.len());
            let end = floor((start + removed).min(urdf.len()));
            urdf.replace_range(start..end, SPLICES[piece]);
        }
        let _ = load(&urdf, &format!("{splices:?}"));
    }
}
