//! The object behind the opaque `OmnimpcController *`: the controller plus
//! what the ABI adds (sensor screening, error text, panic poisoning). Safe
//! Rust; the `extern "C"` wrappers are in `ffi.rs`.

use std::panic::{self, AssertUnwindSafe};

use omnimpc_controller::{Controller, CycleFault, Reference, StdClock};
use omnimpc_hw_interface::{SensorFrame, SensorLimits};
use omnimpc_observer::ObserverReset;

use crate::error::{CapiError, LastTimestamp, PanicPayload, SensorGroups};
use crate::text::ErrorText;
use crate::types::{OmnimpcCommands, OmnimpcDiagnostics, OmnimpcSensors};

/// Run `f`, turning a panic into [`CapiError::Panic`] naming `function`.
///
/// This is the guard every exported function runs its body in.
pub fn catch_panic<T>(
    function: &'static str,
    f: impl FnOnce() -> Result<T, CapiError>,
) -> Result<T, CapiError> {
    match panic::catch_unwind(AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(payload) => Err(CapiError::Panic {
            function,
            payload: PanicPayload(payload),
        }),
    }
}

/// An omnimpc controller as seen through the C ABI (opaque to C).
///
/// Create it with `omnimpc_controller_new`, release it with
/// `omnimpc_controller_free`. Not thread-safe: use one handle from one thread
/// at a time.
pub struct OmnimpcController {
    controller: Controller,
    limits: SensorLimits,
    pub(crate) error: ErrorText,
    poisoned: bool,
    last_commands: Option<OmnimpcCommands>,
    last_accepted_ns: Option<u64>,
    /// The samples of `set_trajectory`, room for the horizon.
    trajectory: Vec<Reference>,
    /// The samples of `set_arm_offsets`, room for the horizon.
    arm_offsets: Vec<[f64; 2]>,
}

impl std::fmt::Debug for OmnimpcController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OmnimpcController")
            .field("controller", &self.controller)
            .field("poisoned", &self.poisoned)
            .field("error", &self.error)
            .finish_non_exhaustive()
    }
}

/// Which groups of `frame` fail `limits` (each group checked on its own).
fn rejected_groups(frame: &SensorFrame, limits: &SensorLimits) -> SensorGroups {
    // An all-zero frame passes any limits (they are non-negative bounds
    // on magnitudes), so a probe with one group copied in fails exactly when
    // that group does.
    let fails = |set: &dyn Fn(&mut SensorFrame)| {
        let mut probe = SensorFrame::default();
        set(&mut probe);
        probe.validate(limits).is_err()
    };
    SensorGroups {
        wheel_speeds: fails(&|p| p.wheel_speeds_rad_s = frame.wheel_speeds_rad_s),
        leg_joints: fails(&|p| p.leg_joint_positions_rad = frame.leg_joint_positions_rad),
        accelerometer: fails(&|p| p.imu_accelerometer_m_s2 = frame.imu_accelerometer_m_s2),
        gyroscope: fails(&|p| p.imu_gyroscope_rad_s = frame.imu_gyroscope_rad_s),
    }
}

impl OmnimpcController {
    /// Build from configuration text (`None` = defaults) and URDF text (`None`
    /// = the built-in Pepper). Allocates; not for the real-time path.
    pub fn from_text(config_toml: Option<&str>, urdf: Option<&str>) -> Result<Self, CapiError> {
        let mut controller =
            Controller::from_text(config_toml, urdf).map_err(CapiError::from_construction)?;
        controller.set_clock(std::sync::Arc::new(StdClock::new()));
        let trajectory = Vec::with_capacity(controller.config().mpc.horizon.steps);
        let arm_offsets = Vec::with_capacity(controller.config().mpc.horizon.steps);
        Ok(Self {
            trajectory,
            arm_offsets,
            controller,
            limits: SensorLimits::default(),
            error: ErrorText::new(),
            poisoned: false,
            last_commands: None,
            last_accepted_ns: None,
        })
    }

    /// The wrapped controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The wrapped controller, mutably (for Rust callers of the rlib, e.g. to
    /// inject their own clock with `Controller::set_clock`).
    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.controller
    }

    /// Whether a panic was caught in an earlier call.
    pub fn is_poisoned(&self) -> bool {
        self.poisoned
    }

    /// The text of the last error on this handle (empty after a success).
    pub fn last_error(&self) -> &str {
        self.error.as_str()
    }

    /// Set the velocity reference; a non-finite component is refused and the
    /// reference kept. Does not allocate.
    pub fn set_velocity(
        &mut self,
        vx_m_s: f64,
        vy_m_s: f64,
        wz_rad_s: f64,
    ) -> Result<(), CapiError> {
        if self.poisoned {
            return Err(CapiError::Poisoned);
        }
        for (component, value) in [
            ("vx_m_s", vx_m_s),
            ("vy_m_s", vy_m_s),
            ("wz_rad_s", wz_rad_s),
        ] {
            if !value.is_finite() {
                return Err(CapiError::NonFiniteVelocity { component, value });
            }
        }
        self.controller
            .set_velocity_reference(vx_m_s, vy_m_s, wz_rad_s)
            .map_err(CapiError::Controller)
    }

    /// Set a previewed reference from per-sample arrays of one length
    /// (`x_m`, `y_m`: position targets, both or neither); a length outside
    /// `1..=horizon.steps` or a non-finite value is refused and the reference
    /// kept. Copies into storage allocated with the handle: does not allocate.
    pub fn set_trajectory(
        &mut self,
        vx_m_s: &[f64],
        vy_m_s: &[f64],
        wz_rad_s: &[f64],
        position_m: Option<(&[f64], &[f64])>,
    ) -> Result<(), CapiError> {
        if self.poisoned {
            return Err(CapiError::Poisoned);
        }
        let (len, steps) = (vx_m_s.len(), self.trajectory.capacity());
        if len == 0 || len > steps {
            return Err(CapiError::TrajectoryLength { len, steps });
        }
        let finite = |sample: usize, component: &'static str, value: f64| {
            if value.is_finite() {
                Ok(value)
            } else {
                Err(CapiError::NonFiniteTrajectory {
                    sample,
                    component,
                    value,
                })
            }
        };
        self.trajectory.clear();
        for k in 0..len {
            let position = match position_m {
                Some((x, y)) => Some([finite(k, "x_m", x[k])?, finite(k, "y_m", y[k])?]),
                None => None,
            };
            self.trajectory.push(Reference {
                velocity_m_s: [
                    finite(k, "vx_m_s", vx_m_s[k])?,
                    finite(k, "vy_m_s", vy_m_s[k])?,
                ],
                yaw_rate_rad_s: finite(k, "wz_rad_s", wz_rad_s[k])?,
                position_m: position,
            });
        }
        self.controller
            .set_trajectory(&self.trajectory)
            .map_err(CapiError::Controller)
    }

    /// Set the planned arm offsets from per-sample arrays of one length (0:
    /// none); a length over `horizon.steps` or a non-finite value is refused
    /// and the offsets kept. Copies into storage allocated with the handle:
    /// does not allocate.
    pub fn set_arm_offsets(&mut self, x_m: &[f64], y_m: &[f64]) -> Result<(), CapiError> {
        if self.poisoned {
            return Err(CapiError::Poisoned);
        }
        let (len, steps) = (x_m.len().max(y_m.len()), self.arm_offsets.capacity());
        if len > steps || x_m.len() != y_m.len() {
            return Err(CapiError::ArmOffsetLength { len, steps });
        }
        for (sample, (&x, &y)) in x_m.iter().zip(y_m).enumerate() {
            for (component, value) in [("x_m", x), ("y_m", y)] {
                if !value.is_finite() {
                    return Err(CapiError::NonFiniteArmOffset {
                        sample,
                        component,
                        value,
                    });
                }
            }
        }
        self.arm_offsets.clear();
        self.arm_offsets
            .extend(x_m.iter().zip(y_m).map(|(&x, &y)| [x, y]));
        self.controller
            .set_arm_offsets(&self.arm_offsets)
            .map_err(CapiError::Controller)
    }

    /// What is written after a panic or on a poisoned handle: zero wheel
    /// speeds, the last leg joint targets held (the measured joints if there
    /// were no targets yet and they are plausible, else the zero posture).
    pub fn emergency_commands(&self, sensors: &OmnimpcSensors) -> OmnimpcCommands {
        let frame = SensorFrame::from(sensors);
        let legs = match self.last_commands {
            Some(c) => c.leg_joint_targets_rad,
            None if !rejected_groups(&frame, &self.limits).leg_joints => {
                frame.leg_joint_positions_rad
            }
            None => [0.0; 3],
        };
        OmnimpcCommands {
            timestamp_ns: sensors.timestamp_ns,
            wheel_speed_targets_rad_s: [0.0; 3],
            leg_joint_targets_rad: legs,
        }
    }

    /// One control cycle. Always returns commands to send (finite), and the
    /// error of the cycle if any. Does not allocate, unless a panic is caught.
    pub fn step(&mut self, sensors: &OmnimpcSensors) -> (OmnimpcCommands, Result<(), CapiError>) {
        if self.poisoned {
            return (self.emergency_commands(sensors), Err(CapiError::Poisoned));
        }
        let mut frame = SensorFrame::from(sensors);
        let screened = frame.validate(&self.limits);
        let groups = if screened.is_err() {
            rejected_groups(&frame, &self.limits)
        } else {
            SensorGroups::default()
        };
        // A rejected group goes in as NaN, which the observer always rejects
        // and holds at its prediction, whatever its own configured limits.
        if groups.wheel_speeds {
            frame.wheel_speeds_rad_s = [f64::NAN; 3];
        }
        if groups.leg_joints {
            frame.leg_joint_positions_rad = [f64::NAN; 3];
        }
        if groups.accelerometer {
            frame.imu_accelerometer_m_s2 = [f64::NAN; 3];
        }
        if groups.gyroscope {
            frame.imu_gyroscope_rad_s = [f64::NAN; 3];
        }
        let controller = &mut self.controller;
        let stepped = catch_panic("omnimpc_controller_step", || Ok(controller.step(&frame)));
        let commands = match stepped {
            Ok(c) => OmnimpcCommands::from(&c),
            Err(e) => {
                self.poisoned = true;
                return (self.emergency_commands(sensors), Err(e));
            }
        };
        if !commands.is_finite() {
            return (
                self.emergency_commands(sensors),
                Err(CapiError::NonFiniteCommand),
            );
        }
        self.last_commands = Some(commands);
        let diagnostics = self.controller.diagnostics();
        let result = if diagnostics.fault == CycleFault::ObserverRejected {
            Err(CapiError::FrameRejected {
                timestamp_ns: sensors.timestamp_ns,
                previous: LastTimestamp(self.last_accepted_ns),
            })
        } else if let Err(first) = screened {
            Err(CapiError::SensorRejected { first, groups })
        } else if diagnostics.sensor_rejected {
            let flags = self.controller.estimate().flags;
            Err(CapiError::ObserverRejectedSensors {
                groups: SensorGroups {
                    wheel_speeds: flags.wheel_speeds_rejected,
                    leg_joints: flags.leg_joints_rejected,
                    accelerometer: flags.accelerometer_rejected,
                    gyroscope: flags.gyroscope_rejected,
                },
            })
        } else {
            Ok(())
        };
        if diagnostics.fault != CycleFault::ObserverRejected {
            self.last_accepted_ns = Some(sensors.timestamp_ns);
        }
        (commands, result)
    }

    /// Re-initialise the estimation, the mode machine, the plan and the
    /// fallback; the configuration and the velocity reference are kept, and
    /// the next frame starts afresh (any timestamp, leg targets from its
    /// measured joints). Refused on a poisoned handle. Does not allocate.
    pub fn reset(&mut self) -> Result<(), CapiError> {
        if self.poisoned {
            return Err(CapiError::Poisoned);
        }
        self.controller.reset(&ObserverReset::default());
        self.last_accepted_ns = None;
        Ok(())
    }

    /// The diagnostics of the last cycle.
    pub fn diagnostics(&self) -> OmnimpcDiagnostics {
        OmnimpcDiagnostics::from(self.controller.diagnostics())
    }

    /// Mark the handle as unusable (after a panic caught outside `step`).
    pub(crate) fn poison(&mut self) {
        self.poisoned = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_rest(t_ns: u64) -> OmnimpcSensors {
        OmnimpcSensors {
            timestamp_ns: t_ns,
            imu_accelerometer_m_s2: [0.0, 0.0, 9.81],
            ..OmnimpcSensors::default()
        }
    }

    #[test]
    fn guard_turns_a_panic_into_an_error() {
        let r: Result<(), CapiError> = catch_panic("test_fn", || panic!("deliberate {}", 42));
        let e = r.unwrap_err();
        assert_eq!(e.status(), crate::OmnimpcStatus::Panic);
        assert_eq!(
            e.to_string(),
            "panic caught in test_fn: deliberate 42; the handle is poisoned"
        );
        let ok = catch_panic("test_fn", || Ok(5));
        assert_eq!(ok.unwrap(), 5);
    }

    #[test]
    fn groups_are_found_one_by_one() {
        let limits = SensorLimits::default();
        let mut f = SensorFrame::from(&at_rest(1));
        assert_eq!(rejected_groups(&f, &limits), SensorGroups::default());
        f.leg_joint_positions_rad[2] = 0.6; // HipRoll limit 0.514872 + 0.05
        f.imu_gyroscope_rad_s[0] = f64::INFINITY;
        let g = rejected_groups(&f, &limits);
        assert_eq!(
            g,
            SensorGroups {
                leg_joints: true,
                gyroscope: true,
                ..SensorGroups::default()
            }
        );
        f.leg_joint_positions_rad[2] = 0.56; // within the tolerance
        assert!(!rejected_groups(&f, &limits).leg_joints);
    }

    #[test]
    fn a_poisoned_handle_writes_the_emergency_commands() {
        let mut h = OmnimpcController::from_text(None, None).unwrap();
        let mut last = None;
        for k in 1..=20 {
            let (c, r) = h.step(&at_rest(k * 10_000_000));
            r.unwrap();
            last = Some(c);
        }
        h.poison();
        let (c, r) = h.step(&at_rest(21 * 10_000_000));
        assert_eq!(r.unwrap_err().status(), crate::OmnimpcStatus::Poisoned);
        assert_eq!(c.wheel_speed_targets_rad_s, [0.0; 3]);
        assert_eq!(c.leg_joint_targets_rad, last.unwrap().leg_joint_targets_rad);
        assert_eq!(c.timestamp_ns, 21 * 10_000_000);
        assert_eq!(
            h.set_velocity(0.1, 0.0, 0.0).unwrap_err().status(),
            crate::OmnimpcStatus::Poisoned
        );
    }

    #[test]
    fn emergency_legs_before_any_step_are_the_measured_ones_if_plausible() {
        let h = OmnimpcController::from_text(None, None).unwrap();
        let mut s = at_rest(1);
        s.leg_joint_positions_rad = [0.1, -0.2, 0.05];
        assert_eq!(
            h.emergency_commands(&s).leg_joint_targets_rad,
            [0.1, -0.2, 0.05]
        );
        s.leg_joint_positions_rad[1] = f64::NAN;
        assert_eq!(h.emergency_commands(&s).leg_joint_targets_rad, [0.0; 3]);
    }
}
