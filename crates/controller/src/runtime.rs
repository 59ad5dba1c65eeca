//! Running the controller against a driver.

use omnimpc_hw_interface::{CommandFrame, HwError, RobotDriver, SensorFrame};

use crate::controller::Controller;
use crate::diagnostics::Diagnostics;
use crate::error::ControllerError;

/// What one cycle of [`run`] saw and did.
#[derive(Clone, Copy, Debug)]
pub struct CycleRecord<'a> {
    /// Cycle index from 0.
    pub index: u64,
    /// The sensor frame read.
    pub sensors: &'a SensorFrame,
    /// The commands written.
    pub commands: &'a CommandFrame,
    /// The controller's diagnostics for the cycle.
    pub diagnostics: &'a Diagnostics,
}

/// Run `controller` on `driver` for at most `cycles` cycles (or until the
/// driver reports [`HwError::EndOfData`]), calling `on_cycle` after each one
/// (return `false` from it to stop). Returns the number of cycles run.
pub fn run<D: RobotDriver>(
    controller: &mut Controller,
    driver: &mut D,
    cycles: u64,
    mut on_cycle: impl FnMut(&mut Controller, &mut D, &CycleRecord<'_>) -> bool,
) -> Result<u64, ControllerError> {
    let mut index = 0;
    while index < cycles {
        let sensors = match driver.read_sensors() {
            Ok(frame) => frame,
            Err(HwError::EndOfData(_)) => break,
            Err(e) => return Err(e.into()),
        };
        let commands = controller.step(&sensors);
        driver.write_commands(&commands)?;
        let diagnostics = *controller.diagnostics();
        let record = CycleRecord {
            index,
            sensors: &sensors,
            commands: &commands,
            diagnostics: &diagnostics,
        };
        index += 1;
        if !on_cycle(controller, driver, &record) {
            break;
        }
    }
    Ok(index)
}
