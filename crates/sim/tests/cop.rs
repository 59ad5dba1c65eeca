//! Static centre of pressure from the contact forces against the centre of mass.

use omnimpc_hw_interface::CommandFrame;
use omnimpc_sim::{PepperSim, SimSettings};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

#[test]
fn static_cop_from_contact_forces_is_the_com_projection() {
    let mut sim = PepperSim::from_urdf_file(URDF, SimSettings::default()).unwrap();
    for _ in 0..100 {
        sim.step(&CommandFrame::default()).unwrap();
    }
    let truth = sim.ground_truth();
    let cop = truth.cop_m.expect("wheels on the ground");
    let dx = cop[0] - truth.com_m[0];
    let dy = cop[1] - truth.com_m[1];
    assert!(dx.hypot(dy) < 0.005, "cop {cop:?} com {:?}", truth.com_m);
    // The normal forces carry the whole weight.
    let total: f64 = truth.wheel_normal_forces_n.iter().sum();
    let weight = sim.total_mass_kg() * 9.81;
    assert!(
        (total - weight).abs() < 0.005 * weight,
        "{total} vs {weight}"
    );
}

#[test]
fn com_matches_the_published_figures() {
    // docs/pepper.md: whole robot 28.6812 kg, CoM (0.0095, 0, 0.4145) m in the zero posture.
    let sim = PepperSim::from_urdf_file(URDF, SimSettings::default()).unwrap();
    let truth = sim.ground_truth();
    assert!(
        (sim.total_mass_kg() - 28.6812).abs() < 2e-3,
        "{}",
        sim.total_mass_kg()
    );
    assert!((truth.com_m[0] - 0.0095).abs() < 1e-3, "{:?}", truth.com_m);
    assert!(truth.com_m[1].abs() < 1e-3, "{:?}", truth.com_m);
    assert!((truth.com_m[2] - 0.4145).abs() < 1e-3, "{:?}", truth.com_m);
}

#[test]
fn leaning_the_upper_body_moves_the_cop_with_the_com() {
    // Positive KneePitch leans the upper body backward (URDF sign): CoM and CoP go to -x.
    let mut sim = PepperSim::from_urdf_file(URDF, SimSettings::default()).unwrap();
    let before = sim.ground_truth().com_m[0];
    let lean = CommandFrame {
        leg_joint_targets_rad: [0.1, 0.0, 0.0],
        ..CommandFrame::default()
    };
    for _ in 0..200 {
        sim.step(&lean).unwrap();
    }
    let truth = sim.ground_truth();
    let cop = truth.cop_m.expect("wheels on the ground");
    assert!(
        truth.com_m[0] < before - 0.02,
        "com x {} vs {before}",
        truth.com_m[0]
    );
    assert!(
        (cop[0] - truth.com_m[0]).abs() < 0.005,
        "cop {cop:?} com {:?}",
        truth.com_m
    );
    assert!((truth.leg_joint_positions_rad[0] - 0.1).abs() < 0.005);
}
