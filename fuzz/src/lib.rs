//! Checks shared by the fuzz targets.

use std::fmt::Display;

/// Panics unless `error`'s text is non-empty and free of ANSI escapes: what a
/// person reads must be plain text, whatever the parser underneath produced.
///
/// With `OMNIMPC_FUZZ_ALLOW_ANSI` set in the environment the escape check is
/// skipped, to look past a known escape finding for other ones.
pub fn assert_readable(error: &dyn Display, what: &str) {
    let text = error.to_string();
    assert!(!text.trim().is_empty(), "{what}: empty error text");
    if std::env::var_os("OMNIMPC_FUZZ_ALLOW_ANSI").is_none() {
        assert!(
            !text.contains('\x1b'),
            "{what}: ANSI escape in the error text: {text:?}"
        );
    }
}
