//! The committed C header `include/omnimpc.h` is exactly what cbindgen
//! generates from this crate with `cbindgen.toml`.
//!
//! Regenerate it with `OMNIMPC_BLESS=1 cargo test -p omnimpc-capi --test header`.

use std::path::{Path, PathBuf};

fn crate_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn header_path() -> PathBuf {
    crate_dir().join("../../include/omnimpc.h")
}

fn generate() -> String {
    let config = cbindgen::Config::from_file(crate_dir().join("cbindgen.toml"))
        .expect("crates/capi/cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_crate(crate_dir())
        .with_config(config)
        .generate()
        .expect("cbindgen could not generate the header");
    let mut out = Vec::new();
    bindings.write(&mut out);
    String::from_utf8(out).expect("the generated header is UTF-8")
}

#[test]
fn committed_header_matches_the_generated_one() {
    let generated = generate();
    let path = header_path();
    if std::env::var_os("OMNIMPC_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &generated).expect("write include/omnimpc.h");
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed != generated {
        let first_difference = committed
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .map_or_else(
                || {
                    format!(
                        "the files differ in length ({} vs {} lines)",
                        committed.lines().count(),
                        generated.lines().count()
                    )
                },
                |i| {
                    format!(
                        "first difference at line {}:\n  committed: {:?}\n  generated: {:?}",
                        i + 1,
                        committed.lines().nth(i).unwrap_or(""),
                        generated.lines().nth(i).unwrap_or("")
                    )
                },
            );
        panic!(
            "include/omnimpc.h is out of date with crates/capi ({first_difference}).\n\
             Regenerate it with: OMNIMPC_BLESS=1 cargo test -p omnimpc-capi --test header"
        );
    }
}

#[test]
fn generated_header_has_the_c_and_cpp_scaffolding_and_every_export() {
    let h = generate();
    for needle in [
        "#ifndef OMNIMPC_H",
        "#define OMNIMPC_H",
        "#include <stdint.h>",
        "#ifdef __cplusplus",
        "extern \"C\" {",
        "typedef struct OmnimpcController OmnimpcController;",
        "OMNIMPC_STATUS_OK = 0,",
        "OMNIMPC_STATUS_SENSOR_REJECTED = 5,",
        "typedef int32_t OmnimpcStatus;",
        "double wheel_speeds_rad_s[3];",
        "struct OmnimpcController *omnimpc_controller_new(const char *config_toml, const char *urdf);",
        "void omnimpc_controller_free(struct OmnimpcController *ctl);",
        "const char *omnimpc_last_error(const struct OmnimpcController *ctl);",
    ] {
        assert!(h.contains(needle), "the generated header lacks {needle:?}");
    }
    for function in [
        "omnimpc_controller_create",
        "omnimpc_controller_set_velocity",
        "omnimpc_controller_set_trajectory",
        "omnimpc_controller_set_arm_offsets",
        "omnimpc_controller_step",
        "omnimpc_controller_diagnostics",
        "omnimpc_last_global_error",
        "omnimpc_status_name",
        "omnimpc_abi_version",
        "omnimpc_abi_compatible",
        "omnimpc_version",
        "omnimpc_sizeof_sensors",
        "omnimpc_sizeof_commands",
        "omnimpc_sizeof_diagnostics",
        "omnimpc_controller_reset",
    ] {
        assert!(
            h.contains(&format!("{function}(")),
            "the generated header lacks {function}"
        );
    }
}
