//! The JSON export format drives the solvers: an MPC-like QP with simple
//! bounds, exported (bounds become unit rows) and read back, solves to the
//! same point with both backends.

#[path = "solver_mpc_like.rs"]
#[allow(clippy::duplicate_mod)]
mod mpc_like;

use omnimpc_qp::{ActiveSetSolver, ClarabelSolver, DenseQp, QpSolver};

#[test]
fn exported_qp_solves_like_the_original() {
    let (mut qp, data) = mpc_like::closed_loop(8, 40).expect("closed loop");
    mpc_like::load(&mut qp, &data[39]);
    let text = qp.to_json_string().unwrap();
    let back = DenseQp::from_json_str(&text).unwrap();
    assert_eq!(back.m(), qp.m() + qp.n());
    let mut a = ActiveSetSolver::default();
    let mut b = ActiveSetSolver::default();
    a.prepare(&qp).unwrap();
    b.prepare(&back).unwrap();
    let fa = a.solve(&qp).unwrap().objective;
    let fb = b.solve(&back).unwrap().objective;
    assert!((fa - fb).abs() <= 1e-9 * fa.abs().max(1.0), "{fa} vs {fb}");
    for i in 0..qp.n() {
        assert!((a.solution()[i] - b.solution()[i]).abs() < 1e-8);
    }
    let mut c = ClarabelSolver::default();
    c.prepare(&back).unwrap();
    let fc = c.solve(&back).unwrap().objective;
    assert!(
        (fa - fc).abs() <= 1e-7 * fa.abs().max(1.0),
        "{fa} vs clarabel {fc}"
    );
}
