//! The problem is built from the reduced model it is given: the base mass's
//! height `h_b` reaches the QP's Hessian (the CoP-centring rows) and its
//! CoP rows, and nothing else of the problem's layout changes with it; the
//! rows change by the closed form of docs/math.md §4.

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

/// The closed form of docs/math.md §4 for the CoP rows' change: the CoP
/// `d_k = sum_j m_j (p_jk - h_j p_jk'' / g) / M` depends on `h_b` only
/// through the base's acceleration, and a jerk `u_t` held over the sample
/// period `T` adds `T u_t` to every later acceleration (`p_k'' = p_0'' +
/// T sum_{t<k} u_t`). So changing `h_b` by `dh` changes a CoP row `n . d_k
/// <= ...` (n a unit edge normal) only in the base's jerk columns, by
/// `-(m_b dh / (M g)) T n` for `t < k` and 0 for `t >= k`: in every changed
/// row, each earlier sample's pair of entries has the norm `m_b |dh| T / (M g)`.
#[test]
fn the_cop_rows_change_by_the_closed_form() {
    let urdf = RobotModel::pepper().unwrap();
    let mut fitted = urdf.clone();
    let dh = 0.0707 - urdf.reduced.masses[0].height_m;
    fitted.reduced.masses[0].height_m += dh;
    let config = MpcSettings::default();
    let (t, n) = (config.horizon.sampling_period_s, config.horizon.steps);
    let problem =
        MpcProblem::new(&urdf, &config, ProblemKind::Balanced, urdf.flat_gravity()).unwrap();
    let (a, b) = (balanced_qp(&urdf), balanced_qp(&fitted));
    let m_b = urdf.reduced.masses[0].mass_kg;
    let expected = m_b * dh.abs() * t / (urdf.total_mass_kg * urdf.gravity_m_s2);
    let base_columns: Vec<usize> = (0..2)
        .flat_map(|axis| (0..n).map(move |k| (axis, k)))
        .map(|(axis, k)| problem.jerk_index(0, axis, k))
        .collect();
    let mut earlier_counts = Vec::new();
    for r in 0..a.m() {
        let delta = |c: usize| b.constraints[(r, c)] - a.constraints[(r, c)];
        for c in 0..a.n() {
            if !base_columns.contains(&c) {
                assert_eq!(delta(c), 0.0, "row {r}, column {c}: not a base jerk");
            }
        }
        let norms: Vec<f64> = (0..n)
            .map(|k| {
                let (x, y) = (problem.jerk_index(0, 0, k), problem.jerk_index(0, 1, k));
                delta(x).hypot(delta(y))
            })
            .collect();
        if norms.iter().all(|&v| v == 0.0) {
            continue;
        }
        // The changed entries: the first samples' jerks, each of the closed
        // form's size; then none (the row's own sample and after).
        let earlier = norms.iter().take_while(|&&v| v > 0.0).count();
        earlier_counts.push(earlier);
        for (k, v) in norms.iter().enumerate() {
            if k < earlier {
                assert!(
                    (v - expected).abs() < 1e-12,
                    "row {r}, jerk {k}: {v} against {expected}"
                );
            } else {
                assert_eq!(*v, 0.0, "row {r}, jerk {k} at or after the row's sample");
            }
        }
    }
    // Three edges at each sample k = 1..N, each row changed in k jerks.
    earlier_counts.sort_unstable();
    let expected_counts: Vec<usize> = (1..=n).flat_map(|k| [k; 3]).collect();
    assert_eq!(earlier_counts, expected_counts, "CoP rows changed");
}
