//! The controller configuration on arbitrary text: parses and validates, or
//! returns a readable `ControllerError`; never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;
use omnimpc_controller::Config;
use omnimpc_fuzz::assert_readable;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Config::from_toml_str(text, "fuzz.toml") {
        // An accepted configuration validates again (no hidden state).
        Ok(config) => {
            if let Err(e) = config.validate() {
                panic!("accepted configuration fails validate(): {e}");
            }
        }
        Err(e) => assert_readable(&e, "Config::from_toml_str"),
    }
});
