//! Centre of pressure (docs/math.md §4).

use omnimpc_model::{RobotModel, gravity_on_slope};
use proptest::prelude::*;

fn positions(model: &RobotModel) -> Vec<[f64; 2]> {
    model
        .reduced
        .masses
        .iter()
        .map(|m| m.reference_position_m)
        .collect()
}

#[test]
fn static_cop_is_the_com_projection() {
    let model = RobotModel::pepper().expect("built-in model");
    let p = positions(&model);
    let d = model
        .reduced
        .cop(&p, &[[0.0; 2]; 2], model.flat_gravity())
        .expect("cop");
    assert!((d[0] - model.com_m[0]).abs() < 1e-12 && (d[1] - model.com_m[1]).abs() < 1e-12);
}

#[test]
fn slope_moves_the_cop_downhill_by_the_closed_form() {
    let model = RobotModel::pepper().expect("built-in model");
    let p = positions(&model);
    let slope = 5f64.to_radians();
    for heading_deg in [0.0f64, 90.0, 180.0, 225.0] {
        let heading = heading_deg.to_radians();
        let g = gravity_on_slope(9.81, slope, heading);
        let d = model.reduced.cop(&p, &[[0.0; 2]; 2], g).expect("cop");
        let shift = model.reduced.sum_mass_height() * slope.tan() / model.reduced.total_mass_kg();
        let expected = [
            model.com_m[0] + shift * heading.cos(),
            model.com_m[1] + shift * heading.sin(),
        ];
        assert!(
            (d[0] - expected[0]).abs() < 1e-12 && (d[1] - expected[1]).abs() < 1e-12,
            "{heading_deg}"
        );
    }
}

#[test]
fn cop_rejects_inconsistent_inputs() {
    let model = RobotModel::pepper().expect("built-in model");
    assert!(
        model
            .reduced
            .cop(&[[0.0; 2]], &[[0.0; 2]; 2], model.flat_gravity())
            .is_none()
    );
    assert!(
        model
            .reduced
            .cop(&[[0.0; 2]; 2], &[[0.0; 2]; 2], [0.0, 0.0, 9.81])
            .is_none()
    );
}

proptest! {
    /// The coefficient form used by the MPC equals the direct formula.
    #[test]
    fn coefficients_agree_with_the_formula(
        bx in -1.0..1.0f64, by in -1.0..1.0f64, cx in -1.0..1.0f64, cy in -1.0..1.0f64,
        abx in -3.0..3.0f64, aby in -3.0..3.0f64, acx in -3.0..3.0f64, acy in -3.0..3.0f64,
        slope in 0.0..0.2f64, heading in -3.2..3.2f64,
    ) {
        let model = RobotModel::pepper().expect("built-in model");
        let g = gravity_on_slope(9.81, slope, heading);
        let p = [[bx, by], [cx, cy]];
        let a = [[abx, aby], [acx, acy]];
        let d = model.reduced.cop(&p, &a, g).expect("cop");
        let k = model.reduced.cop_coefficients(g);
        for axis in 0..2 {
            let linear = k.position[0] * p[0][axis] + k.position[1] * p[1][axis]
                + k.acceleration[0] * a[0][axis] + k.acceleration[1] * a[1][axis] + k.offset_m[axis];
            prop_assert!((linear - d[axis]).abs() < 1e-12);
        }
    }

    /// Moment balance about the CoP: with point masses, the CoP is where the
    /// net moment of gravity and inertia forces about a horizontal axis vanishes.
    #[test]
    fn cop_zeroes_the_moment_about_it(
        bx in -0.5..0.5f64, cx in -0.5..0.5f64, abx in -2.0..2.0f64, acx in -2.0..2.0f64,
    ) {
        let model = RobotModel::pepper().expect("built-in model");
        let g = 9.81;
        let p = [[bx, 0.0], [cx, 0.0]];
        let a = [[abx, 0.0], [acx, 0.0]];
        let d = model.reduced.cop(&p, &a, [0.0, 0.0, -g]).expect("cop");
        // Moment about the y axis through (d, 0, 0) of the forces m (g_vec - a) at each mass.
        let mut moment = 0.0;
        for (m, (pos, acc)) in model.reduced.masses.iter().zip(p.iter().zip(a.iter())) {
            let r = [pos[0] - d[0], m.height_m];
            let f = [-m.mass_kg * acc[0], -m.mass_kg * g];
            moment += r[1] * f[0] - r[0] * f[1];
        }
        prop_assert!(moment.abs() < 1e-9, "moment {}", moment);
    }
}
