//! The problem is built from the reduced model it is given: the base mass's
//! height `h_b` reaches the QP's Hessian (the CoP-centring rows) and its
//! CoP rows, and nothing else of the problem's layout changes with it.

mod common;

use common::max_abs_diff;
use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::{MpcProblem, MpcSettings, MpcState, ProblemKind, Reference};

/// The balanced QP of `model` after one update from rest with a forward reference.
fn balanced_qp(model: &RobotModel) -> omnimpc_qp_formulation::DenseQp {
    let config = MpcSettings::default();
    let mut problem =
        MpcProblem::new(model, &config, ProblemKind::Balanced, model.flat_gravity()).unwrap();
    let state = MpcState::at_rest(model, model.base_mass_position_m(), 0.0);
    let reference = Reference {
        velocity_m_s: [0.3, 0.0],
        ..Reference::default()
    };
    problem.update(&state, &reference).unwrap();
    problem.qp().clone()
}

fn entries(m: &faer::Mat<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| m[(i, j)])
        .collect()
}

#[test]
fn the_base_height_reaches_the_hessian_and_the_cop_rows() {
    let urdf = RobotModel::pepper().unwrap();
    let mut fitted = urdf.clone();
    // annex B's fitted base height (docs/experiments.md), against 0.1256 m
    fitted.reduced.masses[0].height_m = 0.0707;
    let (a, b) = (balanced_qp(&urdf), balanced_qp(&fitted));
    assert_eq!((a.n(), a.m()), (b.n(), b.m()));
    // The CoP-centring rows carry -m_b h_b / (M g) on the base's
    // acceleration: H = A' W A changes by about w (m_b/M)^2 (h_b^2 - h_b'^2)/g^2
    // times the acceleration map's squares (measured 1.9e-5; the CoP rows
    // 3.2e-4); the bounds are 10x below, far above rounding.
    let hessian_change = max_abs_diff(&entries(&a.hessian), &entries(&b.hessian));
    assert!(hessian_change > 2e-6, "H moved {hessian_change}");
    let rows_change = max_abs_diff(&entries(&a.constraints), &entries(&b.constraints));
    assert!(rows_change > 3e-5, "C moved {rows_change}");
    // The unchanged model gives the same QP bit for bit.
    let again = balanced_qp(&urdf);
    assert_eq!(entries(&a.hessian), entries(&again.hessian));
    assert_eq!(a.gradient, again.gradient);
}
