//! The closed-loop controller pipeline of MATH.md section 12, configured from TOML, run against any hw-interface implementation.
