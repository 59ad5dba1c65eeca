//! A fixed-capacity, always NUL-terminated UTF-8 text buffer for error
//! messages: writing into it never allocates, so an error on the real-time
//! path (`omnimpc_controller_step`) costs no heap traffic.

use std::ffi::c_char;
use std::fmt;

/// Capacity of an error text buffer in bytes, including the terminating NUL.
/// Longer messages are cut at a UTF-8 character boundary.
pub const OMNIMPC_ERROR_TEXT_CAPACITY: usize = 1024;

/// An error message owned by a handle (or by a thread, for errors without a handle).
#[derive(Clone)]
pub(crate) struct ErrorText {
    bytes: [u8; OMNIMPC_ERROR_TEXT_CAPACITY],
    len: usize,
}

impl ErrorText {
    /// The empty text.
    pub(crate) const fn new() -> Self {
        Self {
            bytes: [0; OMNIMPC_ERROR_TEXT_CAPACITY],
            len: 0,
        }
    }

    /// Forget the text (the buffer then reads as the empty C string).
    pub(crate) fn clear(&mut self) {
        self.len = 0;
        self.bytes[0] = 0;
    }

    /// Replace the text by `message`'s `Display` form (truncated to the capacity).
    pub(crate) fn set(&mut self, message: &dyn fmt::Display) {
        self.clear();
        // `write_str` below never fails: truncation is silent by design.
        let _ = fmt::write(self, format_args!("{message}"));
    }

    /// The text (without the NUL).
    pub(crate) fn as_str(&self) -> &str {
        // Only whole characters are ever copied in, so this cannot fail; fall
        // back to the empty text rather than panic.
        std::str::from_utf8(&self.bytes[..self.len]).unwrap_or("")
    }

    /// The text as a NUL-terminated C string, valid while `self` is neither
    /// moved nor modified.
    pub(crate) fn as_ptr(&self) -> *const c_char {
        self.bytes.as_ptr().cast()
    }
}

impl fmt::Write for ErrorText {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let room = OMNIMPC_ERROR_TEXT_CAPACITY - 1 - self.len;
        let mut take = s.len().min(room);
        while !s.is_char_boundary(take) {
            take -= 1;
        }
        self.bytes[self.len..self.len + take].copy_from_slice(&s.as_bytes()[..take]);
        self.len += take;
        self.bytes[self.len] = 0;
        Ok(())
    }
}

impl fmt::Debug for ErrorText {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::CStr;

    fn c_text(t: &ErrorText) -> &str {
        // SAFETY: the buffer is NUL-terminated within its capacity.
        unsafe { CStr::from_ptr(t.as_ptr()) }.to_str().unwrap()
    }

    #[test]
    fn empty_text_is_the_empty_c_string() {
        let t = ErrorText::new();
        assert_eq!(c_text(&t), "");
        assert_eq!(t.as_str(), "");
    }

    #[test]
    fn set_replaces_and_clear_empties() {
        let mut t = ErrorText::new();
        t.set(&"first message");
        t.set(&format_args!("x = {}", 1.5));
        assert_eq!(c_text(&t), "x = 1.5");
        t.clear();
        assert_eq!(c_text(&t), "");
    }

    #[test]
    fn long_text_is_cut_at_a_character_boundary_and_stays_terminated() {
        let mut t = ErrorText::new();
        // 3-byte characters: 1023 bytes of room hold 341 of them exactly,
        // so put one ASCII byte first to force a cut inside a character.
        let long = format!("a{}", "€".repeat(400));
        t.set(&long);
        let s = c_text(&t);
        assert_eq!(s.len(), 1 + 340 * 3);
        assert!(long.starts_with(s));
        assert_eq!(t.bytes[s.len()], 0);
    }
}
