//! Library part of `xtask`: the closed-loop course runner and the log replay,
//! shared by `cargo xtask demo` / `cargo xtask replay` and the tests under
//! `xtask/tests/`.

pub mod closed_loop;
pub mod plant_variant;
pub mod push;
pub mod qp_bench;
pub mod replay;
