//! Checks shared by the fuzz targets.

use std::fmt::Display;

/// Panics unless `error`'s text is non-empty and free of ANSI escapes: what a
/// person reads must be plain text, whatever the parser underneath produced.
pub fn assert_readable(error: &dyn Display, what: &str) {
    let text = error.to_string();
    assert!(!text.trim().is_empty(), "{what}: empty error text");
    assert!(!text.contains('\x1b'), "{what}: ANSI escape in the error text: {text:?}");
}
