//! `Controller::step` allocates nothing after construction (counting allocator),
//! over a course with acceleration, turning (the yaw plan changes, so the
//! constraint matrix is rebuilt) and a stop, on the simulator.

use omnimpc_alloc_counter::count_allocations;
use omnimpc_controller::{Config, Controller, Course};
use omnimpc_hw_interface::RobotDriver;
use omnimpc_sim::{PepperSim, SimSettings};

omnimpc_alloc_counter::install!();

#[test]
fn step_allocates_nothing_over_a_course() {
    let mut sim =
        PepperSim::from_urdf_str(omnimpc_model::PEPPER_URDF, "pepper", SimSettings::default())
            .expect("sim");
    let mut controller = Controller::new(Config::default()).expect("controller");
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
    let allocating: Vec<(usize, usize)> = per_cycle
        .iter()
        .copied()
        .enumerate()
        .filter(|&(_, n)| n > 0)
        .collect();
    assert!(
        allocating.is_empty(),
        "cycles that allocated (cycle, count): {allocating:?}"
    );
}
