//! The closed loop, written once: each cycle the driver's sensors go to the
//! pilot (the controller, or a posture hold), its commands go back to the
//! driver, and every meter sees what happened.
//!
//! ```text
//! read_sensors -> script reference -> pilot.step -> write_commands -> meters
//! ```
//!
//! The course runner ([`crate::closed_loop`]), the push runner
//! ([`crate::push`]) and the replay ([`crate::replay`]) are this loop with
//! different drivers, scripts and meters.

use omnimpc_controller::{Controller, ControllerError, Reference};
use omnimpc_hw_interface::log::{McapRecorder, McapReplay};
use omnimpc_hw_interface::{CommandFrame, HwError, RobotDriver, SensorFrame};
use omnimpc_sim::{GroundTruth, PepperSim};

use crate::TestbenchError;
use crate::script::{Script, SetReference};

/// What computes the commands from the sensors each cycle.
pub trait Pilot {
    /// Track the velocity reference `[vx, vy, wz]` (m/s, m/s, rad/s) from now on.
    fn set_velocity_reference(&mut self, reference: [f64; 3]) -> Result<(), ControllerError>;
    /// Track a previewed reference from now on
    /// ([`Controller::set_trajectory`]); a pilot without a preview tracks
    /// its first sample.
    fn set_trajectory(&mut self, samples: &[Reference]) -> Result<(), ControllerError> {
        let r = samples.first().copied().unwrap_or_default();
        self.set_velocity_reference([r.velocity_m_s[0], r.velocity_m_s[1], r.yaw_rate_rad_s])
    }
    /// Tell the pilot the arms' planned offsets from now on
    /// ([`Controller::set_arm_offsets`]); a pilot without a model of the
    /// upper body ignores them.
    fn set_arm_offsets(&mut self, _offsets_m: &[[f64; 2]]) -> Result<(), ControllerError> {
        Ok(())
    }
    /// The commands for `sensors`, read at `time_s` from the start of the run.
    fn step(&mut self, time_s: f64, sensors: &SensorFrame) -> CommandFrame;
    /// The controller behind the pilot, if any (for the meters).
    fn controller(&self) -> Option<&Controller>;
}

impl Pilot for Controller {
    fn set_velocity_reference(&mut self, r: [f64; 3]) -> Result<(), ControllerError> {
        Controller::set_velocity_reference(self, r[0], r[1], r[2])
    }

    fn set_trajectory(&mut self, samples: &[Reference]) -> Result<(), ControllerError> {
        Controller::set_trajectory(self, samples)
    }

    fn set_arm_offsets(&mut self, offsets_m: &[[f64; 2]]) -> Result<(), ControllerError> {
        Controller::set_arm_offsets(self, offsets_m)
    }

    fn step(&mut self, _time_s: f64, sensors: &SensorFrame) -> CommandFrame {
        Controller::step(self, sensors)
    }

    fn controller(&self) -> Option<&Controller> {
        Some(self)
    }
}

/// No controller: the wheels are commanded to zero speed (their servos hold
/// the base) and the leg joints to a fixed posture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoldPosture {
    /// The leg joint targets, rad, `[KneePitch, HipPitch, HipRoll]`.
    pub leg_joint_targets_rad: [f64; 3],
}

impl Pilot for HoldPosture {
    fn set_velocity_reference(&mut self, _reference: [f64; 3]) -> Result<(), ControllerError> {
        Ok(())
    }

    fn step(&mut self, _time_s: f64, sensors: &SensorFrame) -> CommandFrame {
        CommandFrame {
            timestamp_ns: sensors.timestamp_ns,
            wheel_speed_targets_rad_s: [0.0; 3],
            leg_joint_targets_rad: self.leg_joint_targets_rad,
        }
    }

    fn controller(&self) -> Option<&Controller> {
        None
    }
}

/// A pilot whose sensor frames are altered by `hook(time_s, frame)` before it
/// sees them (e.g. a slow rotation injected into the IMU).
pub struct WithSensorHook<P, F> {
    /// The pilot that gets the altered frames.
    pub pilot: P,
    /// The alteration.
    pub hook: F,
}

impl<P: Pilot, F: FnMut(f64, &mut SensorFrame)> Pilot for WithSensorHook<P, F> {
    fn set_velocity_reference(&mut self, reference: [f64; 3]) -> Result<(), ControllerError> {
        self.pilot.set_velocity_reference(reference)
    }

    fn set_trajectory(&mut self, samples: &[Reference]) -> Result<(), ControllerError> {
        self.pilot.set_trajectory(samples)
    }

    fn set_arm_offsets(&mut self, offsets_m: &[[f64; 2]]) -> Result<(), ControllerError> {
        self.pilot.set_arm_offsets(offsets_m)
    }

    fn step(&mut self, time_s: f64, sensors: &SensorFrame) -> CommandFrame {
        let mut frame = *sensors;
        (self.hook)(time_s, &mut frame);
        self.pilot.step(time_s, &frame)
    }

    fn controller(&self) -> Option<&Controller> {
        self.pilot.controller()
    }
}

/// A driver whose ground truth may be known (a simulator: yes; a log: no).
pub trait Plant: RobotDriver {
    /// The ground truth now, if the driver knows it.
    fn ground_truth(&self) -> Option<GroundTruth>;
}

impl Plant for PepperSim {
    fn ground_truth(&self) -> Option<GroundTruth> {
        Some(PepperSim::ground_truth(self))
    }
}

impl Plant for McapReplay {
    fn ground_truth(&self) -> Option<GroundTruth> {
        None
    }
}

impl<D: Plant, W: std::io::Write + std::io::Seek> Plant for McapRecorder<D, W> {
    fn ground_truth(&self) -> Option<GroundTruth> {
        self.driver().ground_truth()
    }
}

/// What the meters see of one cycle.
#[derive(Clone, Copy, Debug)]
pub struct Cycle<'a> {
    /// Cycle index, from 0.
    pub index: u64,
    /// Time at the start of the cycle, `index * dt_s`, s.
    pub time_s: f64,
    /// Time at its end, `time_s + dt_s`, s.
    pub end_s: f64,
    /// The cycle period, s.
    pub dt_s: f64,
    /// The velocity reference of the script in effect, `[vx, vy, wz]`
    /// (zero while the script has set none).
    pub target: [f64; 3],
    /// The sensor frame read.
    pub sensors: &'a SensorFrame,
    /// The commands written.
    pub commands: &'a CommandFrame,
    /// The controller, if the pilot has one.
    pub controller: Option<&'a Controller>,
    /// The ground truth after the cycle, if the driver knows it.
    pub truth: Option<&'a GroundTruth>,
}

/// The state before the first cycle or after the last.
#[derive(Clone, Copy, Debug)]
pub struct Boundary<'a> {
    /// The cycle period, s.
    pub dt_s: f64,
    /// Cycles run so far.
    pub cycles: u64,
    /// The ground truth, if the driver knows it.
    pub truth: Option<&'a GroundTruth>,
}

/// An observer of the loop.
pub trait Meter {
    /// Before the first cycle.
    fn start(&mut self, _start: &Boundary<'_>) -> Result<(), TestbenchError> {
        Ok(())
    }
    /// After every cycle.
    fn cycle(&mut self, cycle: &Cycle<'_>) -> Result<(), TestbenchError>;
    /// After the last cycle.
    fn finish(&mut self, _end: &Boundary<'_>) -> Result<(), TestbenchError> {
        Ok(())
    }
}

/// A closure as a meter: `f(cycle)` after every cycle.
pub struct Observer<F>(pub F);

impl<F: FnMut(&Cycle<'_>)> Meter for Observer<F> {
    fn cycle(&mut self, cycle: &Cycle<'_>) -> Result<(), TestbenchError> {
        (self.0)(cycle);
        Ok(())
    }
}

/// Run `pilot` on `driver` as `script` says, showing every cycle to `meters`
/// (in order); returns the number of cycles run. The run ends after the
/// script's duration, or when the driver reports [`HwError::EndOfData`].
pub fn run<P: Pilot + ?Sized, D: Plant + ?Sized>(
    pilot: &mut P,
    driver: &mut D,
    script: &Script,
    meters: &mut [&mut dyn Meter],
) -> Result<u64, TestbenchError> {
    let dt = driver.cycle_period_ns() as f64 * 1e-9;
    let cycles = script.cycles(dt);
    let truth = driver.ground_truth();
    let start = Boundary {
        dt_s: dt,
        cycles: 0,
        truth: truth.as_ref(),
    };
    for meter in meters.iter_mut() {
        meter.start(&start)?;
    }
    let (steps, period) = pilot.controller().map_or((1, 0.0), |c| {
        let h = &c.config().mpc.horizon;
        (h.steps, h.sampling_period_s)
    });
    let mut references = script.references.cursor(steps, period);
    let mut arm_offsets = script.arm_offsets.cursor(steps, period);
    let mut k = 0u64;
    while cycles.is_none_or(|c| k < c) {
        let t = k as f64 * dt;
        let sensors = match driver.read_sensors() {
            Ok(frame) => frame,
            Err(HwError::EndOfData(_)) => break,
            Err(e) => return Err(e.into()),
        };
        match references.advance(t, &sensors) {
            Some(SetReference::Constant(r)) => pilot.set_velocity_reference(r)?,
            Some(SetReference::Trajectory(samples)) => pilot.set_trajectory(samples)?,
            None => {}
        }
        if let Some(offsets) = arm_offsets.advance(t, &sensors) {
            pilot.set_arm_offsets(offsets)?;
        }
        let commands = pilot.step(t, &sensors);
        driver.write_commands(&commands)?;
        let truth = driver.ground_truth();
        let cycle = Cycle {
            index: k,
            time_s: t,
            end_s: t + dt,
            dt_s: dt,
            target: references.target(),
            sensors: &sensors,
            commands: &commands,
            controller: pilot.controller(),
            truth: truth.as_ref(),
        };
        for meter in meters.iter_mut() {
            meter.cycle(&cycle)?;
        }
        k += 1;
    }
    let truth = driver.ground_truth();
    let end = Boundary {
        dt_s: dt,
        cycles: k,
        truth: truth.as_ref(),
    };
    for meter in meters.iter_mut() {
        meter.finish(&end)?;
    }
    Ok(k)
}
