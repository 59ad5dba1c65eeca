//! The robot model given to [`Controller::with_model`] is the one the MPC
//! plans with (annex B's question: does a fitted model reach the MPC?).
//! Changing the base mass's height `h_b` (what the fit changes, 0.126 m ->
//! 0.071 m) changes the planned CoP, the leg targets and the wheel commands;
//! giving the nominal model back reproduces the nominal controller bit for
//! bit.
//!
//! The effect is small by construction: `h_b` enters only the CoP map
//! `d = sum_i m_i (x_i - h_i x_i''/g) / M` (the CoP-centring objective,
//! weight 0.1, and the CoP rows, inactive on a gentle course), so lowering it
//! by 55 mm moves the planned CoP by `(m_b / M) 0.055 b''/g`, a millimetre or
//! two at the start's accelerations. When the start is set by the
//! acceleration limit (a 0.3 m/s step) the base's plan is the limit's and
//! only the upper body's plan changes; the test drives at 0.05 m/s, where the
//! acceleration rows are inactive and the wheels see the change too.

use omnimpc_controller::{Config, Controller};
use omnimpc_hw_interface::{CommandFrame, SensorFrame};
use omnimpc_model::RobotModel;

/// The forward reference, m/s: small enough that no acceleration row is active.
const SPEED_M_S: f64 = 0.05;
/// Cycles run.
const CYCLES: u64 = 20;
/// The fitted base height of docs/experiments.md's annex B table, m.
const FITTED_H_B_M: f64 = 0.0707;

/// Run [`CYCLES`] cycles from rest with a forward velocity reference; the
/// frames are those of a robot at rest (the same for every controller), so
/// only the model differs between runs. Returns the commands and the first
/// planned sample's CoP of every cycle.
fn drive(mut controller: Controller) -> (Vec<CommandFrame>, Vec<[f64; 2]>) {
    controller
        .set_velocity_reference(SPEED_M_S, 0.0, 0.0)
        .unwrap();
    let mut commands = Vec::new();
    let mut cops = Vec::new();
    for k in 1..=CYCLES {
        let frame = SensorFrame {
            timestamp_ns: k * 10_000_000,
            imu_accelerometer_m_s2: [0.0, 0.0, 9.81],
            ..SensorFrame::default()
        };
        commands.push(controller.step(&frame));
        let plan = controller.last_plan().expect("a nominal plan every cycle");
        cops.push(plan.samples[0].cop_m);
    }
    (commands, cops)
}

fn model_with_base_height(height_m: Option<f64>) -> RobotModel {
    let config = Config::default();
    let mut model = RobotModel::new(&config.robot, &config.support).unwrap();
    if let Some(h) = height_m {
        model.reduced.masses[0].height_m = h;
    }
    model
}

/// Largest absolute difference between two runs of the same length.
fn max_diff<'a>(pairs: impl Iterator<Item = (&'a f64, &'a f64)>) -> f64 {
    pairs.map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
}

#[test]
fn the_same_model_given_back_reproduces_the_nominal_controller() {
    let nominal = drive(Controller::new(Config::default()).unwrap());
    let given =
        drive(Controller::with_model(Config::default(), model_with_base_height(None)).unwrap());
    assert_eq!(nominal.0, given.0);
    assert_eq!(nominal.1, given.1);
}

#[test]
fn a_lower_base_mass_changes_the_plan_and_the_commands() {
    let h_urdf = model_with_base_height(None).reduced.masses[0].height_m;
    assert!((h_urdf - 0.1256).abs() < 1e-3, "URDF h_b {h_urdf}");
    let (urdf_commands, urdf_cops) = drive(Controller::new(Config::default()).unwrap());
    let fitted = Controller::with_model(
        Config::default(),
        model_with_base_height(Some(FITTED_H_B_M)),
    );
    let (fitted_commands, fitted_cops) = drive(fitted.unwrap());
    let cop_change = max_diff(urdf_cops.iter().flatten().zip(fitted_cops.iter().flatten()));
    let wheels = |c: &[CommandFrame]| -> Vec<f64> {
        c.iter().flat_map(|f| f.wheel_speed_targets_rad_s).collect()
    };
    let joints = |c: &[CommandFrame]| -> Vec<f64> {
        c.iter().flat_map(|f| f.leg_joint_targets_rad).collect()
    };
    let wheel_change = max_diff(wheels(&urdf_commands).iter().zip(&wheels(&fitted_commands)));
    let joint_change = max_diff(joints(&urdf_commands).iter().zip(&joints(&fitted_commands)));
    // Measured: 1.5 mm, 3.9e-5 rad/s, 2.4e-5 rad; the bounds are 10x below,
    // far above rounding (1e-15).
    assert!(cop_change > 1e-4, "planned CoP moved {cop_change} m");
    assert!(
        wheel_change > 4e-6,
        "wheel commands moved {wheel_change} rad/s"
    );
    assert!(joint_change > 2e-6, "leg targets moved {joint_change} rad");
}
