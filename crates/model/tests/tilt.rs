//! Tilt dynamics about an edge (docs/math.md §5).

use omnimpc_model::{RobotModel, RobotSettings, SupportSettings, TiltInertia, TiltModel};

#[test]
fn omega_squared_matches_the_closed_form() {
    let settings = RobotSettings {
        tilt_inertia: TiltInertia::HeightsOnly,
        ..RobotSettings::default()
    };
    let model = RobotModel::new(&settings, &SupportSettings::default()).expect("model");
    let masses = &model.reduced.masses;
    let s: f64 = masses.iter().map(|m| m.mass_kg * m.height_m).sum();
    let smh2: f64 = masses
        .iter()
        .map(|m| m.mass_kg * m.height_m * m.height_m)
        .sum();
    // docs/math.md: S = 11.887 kg m, sum m h^2 = 8.096 kg m^2, omega = 3.80 rad/s.
    assert!(
        (s - 11.887).abs() < 0.01 && (smh2 - 8.096).abs() < 0.01,
        "S {s} smh2 {smh2}"
    );
    for lifted in 0..3 {
        let tilt = model
            .tilt_model(lifted, model.flat_gravity())
            .expect("edge");
        let expected = 9.81 * s / smh2;
        assert!((tilt.omega_sq - expected).abs() < 1e-12 * expected);
        assert!((tilt.omega_rad_s() - 3.80).abs() < 0.01);
    }
}

#[test]
fn edge_distance_inertia_adds_the_offsets() {
    let model = RobotModel::pepper().expect("model");
    let offsets = model.reference_offsets_m();
    let tilt = model
        .tilt_model(2, model.flat_gravity())
        .expect("front edge");
    let n = tilt.edge.normal;
    let delta = n[0] * tilt.edge.start_m[0] + n[1] * tilt.edge.start_m[1];
    let inertia: f64 = model
        .reduced
        .masses
        .iter()
        .zip(&offsets)
        .map(|(m, r)| {
            let u = n[0] * r[0] + n[1] * r[1] - delta;
            m.mass_kg * (m.height_m * m.height_m + u * u)
        })
        .sum();
    assert!((tilt.inertia_kg_m2 - inertia).abs() < 1e-12);
    // docs/math.md: omega = 3.75 rad/s with the u^2 terms.
    assert!(
        (tilt.omega_rad_s() - 3.75).abs() < 0.01,
        "{}",
        tilt.omega_rad_s()
    );
}

#[test]
fn tilt_acceleration_equals_the_virtual_cop_moment() {
    // psi'' = omega^2 psi + M (-gz) (d~ - p_edge).n / I_e, with d~ from the CoP formula.
    let model = RobotModel::pepper().expect("model");
    let g = model.flat_gravity();
    for lifted in 0..3 {
        let tilt = model.tilt_model(lifted, g).expect("edge");
        let offsets = [[0.0, 0.0], [0.03, -0.01]];
        let accelerations = [[0.4, -0.2], [-0.7, 0.3]];
        let psi = 0.02;
        let d = model.reduced.cop(&offsets, &accelerations, g).expect("cop");
        let n = tilt.edge.normal;
        let arm = n[0] * (d[0] - tilt.edge.start_m[0]) + n[1] * (d[1] - tilt.edge.start_m[1]);
        let expected =
            tilt.omega_sq * psi + model.reduced.total_mass_kg() * 9.81 * arm / tilt.inertia_kg_m2;
        let got = tilt.tilt_acceleration(psi, &offsets, &accelerations);
        assert!(
            (got - expected).abs() < 1e-12,
            "edge {lifted}: {got} vs {expected}"
        );
    }
}

#[test]
fn static_tip_angles_match_pepper() {
    // docs/pepper.md: 11.0 deg forward, 12.5 deg sideways/back.
    let model = RobotModel::pepper().expect("model");
    let offsets = model.reference_offsets_m();
    let t = model.support_triangle();
    let front =
        TiltModel::static_tip_angle_rad(&model.reduced, t.edge_lifting(2).expect("edge"), &offsets);
    let side =
        TiltModel::static_tip_angle_rad(&model.reduced, t.edge_lifting(0).expect("edge"), &offsets);
    assert!(
        (front.to_degrees() - 11.0).abs() < 0.1,
        "{}",
        front.to_degrees()
    );
    assert!(
        (side.to_degrees() - 12.5).abs() < 0.1,
        "{}",
        side.to_degrees()
    );
}
