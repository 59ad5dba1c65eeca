//! Library part of `xtask`: the closed-loop course runner shared by `cargo
//! xtask demo` and the closed-loop tests under `xtask/tests/`.

pub mod closed_loop;
