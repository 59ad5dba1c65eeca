//! The URDF loader on arbitrary text, then the robot model derived from it
//! with the default settings: a model or a readable `ModelError`; never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;
use omnimpc_fuzz::assert_readable;
use omnimpc_model::{RobotDescription, RobotModel, RobotSettings, SupportSettings};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let description = match RobotDescription::from_urdf_str(text, "fuzz.urdf") {
        Ok(d) => d,
        Err(e) => return assert_readable(&e, "RobotDescription::from_urdf_str"),
    };
    let settings = RobotSettings::default();
    let support = SupportSettings::default();
    if let Err(e) = RobotModel::from_description(description, &settings, &support) {
        assert_readable(&e, "RobotModel::from_description");
    }
});
