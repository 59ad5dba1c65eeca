//! `Controller::step` allocates nothing after construction (counting allocator),
//! over a course with acceleration, turning (the yaw plan changes, so the
//! constraint matrix is rebuilt) and a stop, on the simulator.

use omnimpc_alloc_counter::count_allocations;
use omnimpc_controller::{Config, Controller, Course};
use omnimpc_hw_interface::RobotDriver;
use omnimpc_model::{MassModel, RobotSettings};
use omnimpc_qp_formulation::Reference;
use omnimpc_sim::{PepperSim, SimSettings};

omnimpc_alloc_counter::install!();

/// The cycles of the standard course that allocated, (cycle, count), for `config`.
fn allocating_cycles(config: Config) -> Vec<(usize, usize)> {
    allocating_cycles_on(config, SimSettings::default())
}

/// [`allocating_cycles`] on the plant `sim`.
fn allocating_cycles_on(config: Config, sim: SimSettings) -> Vec<(usize, usize)> {
    let mut sim = PepperSim::from_urdf_str(omnimpc_model::PEPPER_URDF, "pepper", sim).expect("sim");
    let mut controller = Controller::new(config).expect("controller");
    let course = Course::standard();
    let mut per_cycle = Vec::with_capacity(1000);
    for k in 0..1000u32 {
        let t = f64::from(k) * 0.01;
        let r = course.reference_at(t);
        controller
            .set_velocity_reference(r[0], r[1], r[2])
            .expect("finite");
        let frame = sim.read_sensors().expect("sensors");
        let (commands, allocations) = count_allocations(|| controller.step(&frame));
        per_cycle.push(allocations);
        sim.write_commands(&commands).expect("step");
    }
    per_cycle
        .iter()
        .copied()
        .enumerate()
        .filter(|&(_, n)| n > 0)
        .collect()
}

#[test]
fn step_allocates_nothing_over_a_course() {
    let allocating = allocating_cycles(Config::default());
    assert!(
        allocating.is_empty(),
        "cycles that allocated (cycle, count): {allocating:?}"
    );
}

/// The same with the traction rows on, on a μ 0.3 floor and on 5° and 8°
/// slopes (on 8° the rows holding the robot are released every cycle).
#[test]
fn step_allocates_nothing_with_traction_rows() {
    for slope_pitch_deg in [5.0, 8.0] {
        let mut config = Config::default();
        config.mpc.limits.traction_mu = 0.3;
        let sim = SimSettings {
            wheel_friction_mu: 0.3,
            slope_pitch_deg,
            ..SimSettings::default()
        };
        let allocating = allocating_cycles_on(config, sim);
        assert!(
            allocating.is_empty(),
            "{slope_pitch_deg}°: cycles that allocated (cycle, count): {allocating:?}"
        );
    }
}

/// The same with the one- and three-mass models (the masses derived from
/// the observer's two bodies into preallocated storage).
#[test]
fn step_allocates_nothing_with_one_or_three_masses() {
    let one = RobotSettings {
        mass_model: MassModel::One,
        ..RobotSettings::default()
    };
    for robot in [one, RobotSettings::pepper_three_masses()] {
        let masses = format!("{:?}", robot.mass_model);
        let allocating = allocating_cycles(Config {
            robot,
            ..Config::default()
        });
        assert!(
            allocating.is_empty(),
            "{masses}: cycles that allocated (cycle, count): {allocating:?}"
        );
    }
}

/// The same with a previewed reference set every cycle (the course `(k + 1) T`
/// ahead per sample, the full horizon, then half of it): the copy into the
/// controller's storage and the previewed update allocate nothing.
#[test]
fn step_with_a_trajectory_allocates_nothing() {
    let mut sim =
        PepperSim::from_urdf_str(omnimpc_model::PEPPER_URDF, "pepper", SimSettings::default())
            .expect("sim");
    let config = Config::default();
    let (steps, period) = (
        config.mpc.horizon.steps,
        config.mpc.horizon.sampling_period_s,
    );
    let mut controller = Controller::new(config).expect("controller");
    let course = Course::standard();
    let mut preview = vec![Reference::default(); steps];
    let mut allocating = Vec::new();
    for k in 0..1000u32 {
        let t = f64::from(k) * 0.01;
        for (i, sample) in preview.iter_mut().enumerate() {
            let r = course.reference_at(t + (i + 1) as f64 * period);
            sample.velocity_m_s = [r[0], r[1]];
            sample.yaw_rate_rad_s = r[2];
        }
        let len = if k < 500 { steps } else { steps / 2 };
        let frame = sim.read_sensors().expect("sensors");
        let (commands, allocations) = count_allocations(|| {
            controller.set_trajectory(&preview[..len]).expect("valid");
            controller.step(&frame)
        });
        if allocations > 0 {
            allocating.push((k, allocations));
        }
        sim.write_commands(&commands).expect("step");
    }
    assert_eq!(controller.trajectory().len(), steps / 2);
    assert!(allocating.is_empty(), "(cycle, count): {allocating:?}");
}
