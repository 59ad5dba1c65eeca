//! Run the controller on the simulated Pepper for a few seconds and print
//! how well it tracked its reference and how close the true centre of
//! pressure came to the edge of the support triangle.
//!
//! `cargo run --release -p omnimpc-testbench --example simulate`

use omnimpc_controller::{Controller, Course};
use omnimpc_sim::{PepperSim, SimSettings};
use omnimpc_testbench::meters::CourseMeter;
use omnimpc_testbench::{Script, TestbenchError, run};

fn main() -> Result<(), TestbenchError> {
    let mut controller = Controller::new(omnimpc_controller::Config::default())?;
    let mut robot = PepperSim::from_urdf_str(
        omnimpc_model::PEPPER_URDF,
        omnimpc_model::BUILTIN_SOURCE,
        SimSettings::default(),
    )?;
    // 0.4 m/s forward from 0.5 s on, for 3 s in all.
    let course = Course::step(0.4, 0.0, 0.5, 3.0);
    let mut meter = CourseMeter::for_controller(&controller);
    let cycles = run(
        &mut controller,
        &mut robot,
        &Script::course(&course),
        &mut [&mut meter],
    )?;
    let s = meter.summary();
    println!("{cycles} cycles, {:.1} s simulated", s.duration_s);
    println!(
        "tracking error: RMS {:.4} m/s, max {:.4} m/s",
        s.tracking_rms_m_s, s.tracking_max_m_s
    );
    println!("smallest true CoP margin: {:.4} m", s.min_cop_margin_m);
    println!(
        "travel {:.3} m, max tilt {:.3} deg, fallen: {}",
        s.travel_m, s.max_tilt_deg, s.fallen
    );
    Ok(())
}
