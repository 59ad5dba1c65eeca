//! Recording a scenario through the hw-interface MCAP recorder round-trips every frame.

use std::io::Cursor;

use omnimpc_hw_interface::log::{McapRecorder, read_log_bytes};
use omnimpc_hw_interface::{CommandFrame, RobotDriver, SensorFrame};
use omnimpc_sim::PepperSim;
use omnimpc_sim::scenario::{self, Scenario};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

#[test]
fn a_recorded_scenario_reads_back_bit_for_bit() {
    let scenario = Scenario::Drive;
    // Direct run, keeping every frame.
    let mut sim = PepperSim::from_urdf_file(URDF, scenario.settings()).unwrap();
    let mut sensors: Vec<SensorFrame> = Vec::new();
    let mut commands: Vec<CommandFrame> = Vec::new();
    let cycles = (scenario.duration_s() / 0.01).round() as usize;
    for _ in 0..cycles {
        let s = sim.read_sensors().unwrap();
        let c = scenario.command(sim.time_s(), s.timestamp_ns);
        sim.write_commands(&c).unwrap();
        sensors.push(s);
        commands.push(c);
    }
    // The same scenario through the recorder.
    let sim = PepperSim::from_urdf_file(URDF, scenario.settings()).unwrap();
    let mut recorder = McapRecorder::new(sim, Cursor::new(Vec::new()), "memory").unwrap();
    let summary = scenario::run_driver(scenario, &mut recorder, |r| r.driver()).unwrap();
    assert_eq!(summary.cycles as usize, cycles);
    let bytes = recorder.finish().unwrap().into_inner();
    let read = read_log_bytes(&bytes, "memory");
    assert!(read.error.is_none(), "{:?}", read.error);
    assert_eq!(read.log.sensor_frames, sensors);
    assert_eq!(read.log.command_frames, commands);
}

#[test]
fn frames_of_every_scenario_pass_the_driver_boundary_checks() {
    use omnimpc_hw_interface::SensorLimits;
    let limits = SensorLimits::default();
    for scenario in Scenario::ALL {
        let mut sim = PepperSim::from_urdf_file(URDF, scenario.settings()).unwrap();
        for _ in 0..200 {
            let s = sim.read_sensors().unwrap();
            if let Err(e) = s.validate(&limits) {
                panic!("{} at {} ns: {e}", scenario.name(), s.timestamp_ns);
            }
            let c = scenario.command(sim.time_s(), s.timestamp_ns);
            sim.write_commands(&c).unwrap();
        }
    }
}
