//! A slow forward push lifts the back wheel at the force statics predicts.

use omnimpc_hw_interface::CommandFrame;
use omnimpc_sim::{PepperSim, Push, SimSettings};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

/// Whole-robot mass, CoM x and front-edge x (ground frame, zero posture),
/// computed straight from the URDF: link origins summed along the chain (all
/// leg joints at zero), wheel contacts one radius below the wheel centres.
fn statics_from_urdf() -> (f64, f64, f64) {
    let robot = urdf_rs::read_file(URDF).unwrap();
    // Position of every link frame in the torso frame (no rotations on the leg chain).
    let mut origin = std::collections::HashMap::new();
    origin.insert("torso".to_string(), [0.0f64; 3]);
    let mut changed = true;
    while changed {
        changed = false;
        for j in &robot.joints {
            if origin.contains_key(&j.child.link) {
                continue;
            }
            if let Some(p) = origin.get(&j.parent.link).copied() {
                let o = j.origin.xyz;
                origin.insert(
                    j.child.link.clone(),
                    [p[0] + o[0], p[1] + o[1], p[2] + o[2]],
                );
                changed = true;
            }
        }
    }
    let footprint = origin["base_footprint"];
    let mut mass = 0.0;
    let mut moment_x = 0.0;
    for link in &robot.links {
        let m = link.inertial.mass.value;
        let p = origin[&link.name];
        let c = link.inertial.origin.xyz;
        mass += m;
        moment_x += m * (p[0] + c[0] - footprint[0]);
    }
    let wheel_x = |name: &str| origin[name][0] - footprint[0];
    let front_edge_x = 0.5 * (wheel_x("WheelFL_link") + wheel_x("WheelFR_link"));
    (mass, moment_x / mass, front_edge_x)
}

#[test]
fn slow_forward_push_lifts_the_back_wheel_at_the_static_tipping_force() {
    let (mass, com_x, edge_x) = statics_from_urdf();
    let height = 0.9;
    let f_tip = mass * 9.81 * (edge_x - com_x) / height;
    assert!(f_tip > 20.0 && f_tip < 30.0, "statics gave {f_tip} N");

    // Ramp 0 -> 2 F_tip over 4 s (0.5 F_tip per s): quasi-static.
    let push = Push {
        force_n: 2.0 * f_tip,
        duration_s: 4.0,
        height_m: height,
        direction_deg: 0.0,
        start_s: 0.5,
        ramp_s: 4.0,
    };
    let settings = SimSettings {
        pushes: vec![push.clone()],
        ..SimSettings::default()
    };
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    let mut lift_force = None;
    while sim.time_s() < 4.5 {
        sim.step(&CommandFrame::default()).unwrap();
        let truth = sim.ground_truth();
        if !truth.wheels_touching[2] && truth.time_s > push.start_s {
            lift_force = Some(push.force_at_n(truth.time_s));
            break;
        }
        assert!(truth.wheels_touching[0] && truth.wheels_touching[1]);
    }
    let lift_force = lift_force.expect("the back wheel never lifted");
    let error = (lift_force - f_tip).abs() / f_tip;
    eprintln!("lifted at {lift_force} N, statics {f_tip} N");
    assert!(error < 0.10, "lifted at {lift_force} N, statics {f_tip} N");
}

#[test]
fn a_push_below_the_tipping_force_keeps_three_wheels_down() {
    let settings = SimSettings {
        pushes: vec![Push {
            force_n: 15.0,
            duration_s: 1.0,
            height_m: 0.9,
            direction_deg: 0.0,
            start_s: 0.2,
            ramp_s: 0.3,
        }],
        ..SimSettings::default()
    };
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    while sim.time_s() < 1.5 {
        sim.step(&CommandFrame::default()).unwrap();
        let truth = sim.ground_truth();
        assert!(
            truth.wheels_touching.iter().all(|t| *t),
            "lifted at {}",
            truth.time_s
        );
    }
}

#[test]
fn a_sideways_push_to_the_left_tips_onto_the_left_edge() {
    let settings = SimSettings {
        pushes: vec![Push {
            force_n: 80.0,
            duration_s: 0.15,
            height_m: 0.9,
            direction_deg: 90.0,
            start_s: 0.2,
            ramp_s: 0.0,
        }],
        ..SimSettings::default()
    };
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    let mut edge_seen = None;
    while sim.time_s() < 1.0 {
        sim.step(&CommandFrame::default()).unwrap();
        let truth = sim.ground_truth();
        if let Some(edge) = truth.tilt_edge {
            edge_seen = Some(edge);
            assert!(
                !truth.wheels_touching[1],
                "WheelFR should be the one lifted"
            );
            break;
        }
    }
    assert_eq!(edge_seen, Some(omnimpc_sim::SupportEdge::Left));
}
