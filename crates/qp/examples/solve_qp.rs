//! Solve one small QP with both backends and print the solutions.
//!
//! Run: `cargo run -p omnimpc-qp --example solve_qp`
//!
//! ```text
//! minimise    1/2 x'Hx + g'x      H = [4 1 0; 1 2 0; 0 0 1],  g = (-8, -3, 2)
//! subject to  x0 + x1 + x2 = 1,   x0 - x1 <= 0.5,   -1 <= x <= 1
//! ```

use faer::Mat;
use omnimpc_qp::{ActiveSetSolver, ClarabelSolver, DenseQp, QpError, QpSolver};

fn example_qp() -> DenseQp {
    let h = [[4.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 1.0]];
    let c = [[1.0, 1.0, 1.0], [1.0, -1.0, 0.0]];
    let mut qp = DenseQp::zeros(3, 2);
    qp.hessian = Mat::from_fn(3, 3, |i, j| h[i][j]);
    qp.gradient = vec![-8.0, -3.0, 2.0];
    qp.bounds_lower = vec![-1.0; 3];
    qp.bounds_upper = vec![1.0; 3];
    qp.constraints = Mat::from_fn(2, 3, |i, j| c[i][j]);
    // row 0 is an equality, row 1 one-sided
    qp.lower = vec![1.0, f64::NEG_INFINITY];
    qp.upper = vec![1.0, 0.5];
    qp
}

fn main() -> Result<(), QpError> {
    let qp = example_qp();
    let mut solvers: [Box<dyn QpSolver>; 2] = [
        Box::new(ActiveSetSolver::default()),
        Box::new(ClarabelSolver::new(Default::default())?),
    ];
    for solver in &mut solvers {
        solver.prepare(&qp)?;
        let info = solver.solve(&qp)?;
        let x = solver.solution();
        println!(
            "{:<10} x = [{:.6}, {:.6}, {:.6}]  objective {:.9}  {} iterations",
            solver.name(),
            x[0],
            x[1],
            x[2],
            info.objective,
            info.iterations
        );
    }
    Ok(())
}
