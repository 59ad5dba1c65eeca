use omnimpc_model::ControllerConfig;
use omnimpc_qp_formulation::scenario::Scenario;
use omnimpc_qp_formulation::{ClarabelSolver, QpSolver};
use xtask::qp_bench::{QpSequence, bench_active_set};

#[test]
fn diag() {
    for n in [20usize, 30] {
        let seq = QpSequence::generate(Scenario::Tilt, &ControllerConfig::default(), n).unwrap();
        let all: Vec<usize> = (0..seq.len()).collect();
        let mut a = bench_active_set().unwrap();
        let ar = seq.solve_with(&mut a, &all, 1).unwrap();
        let mut c = ClarabelSolver::new(Default::default()).unwrap();
        let cr = seq.solve_with(&mut c, &all, 1).unwrap();
        let mut worst = (0.0, 0, 0.0, 0.0, 0.0, 0usize);
        let mut j = 0;
        for (p, fa, xa) in &ar.solutions {
            while j < cr.solutions.len() && cr.solutions[j].0 < *p {
                j += 1;
            }
            let Some((pb, fb, xb)) = cr.solutions.get(j) else {
                break;
            };
            if pb != p {
                continue;
            }
            let qp = seq.qp(*p).unwrap();
            let dx: Vec<f64> = xb.iter().zip(xa).map(|(u, v)| u - v).collect();
            let mut dhd = 0.0;
            for i in 0..dx.len() {
                for k in 0..dx.len() {
                    dhd += dx[i] * qp.hessian[(i, k)] * dx[k];
                }
            }
            let m = dx.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            let var = dx.iter().position(|v| v.abs() == m).unwrap();
            if m > worst.0 {
                worst = (m, *p, *fa, *fb, 0.5 * dhd, var);
            }
        }
        println!(
            "N={n}: max dx {:e} at pos {} var {}: f_as {:e} f_cl {:e} excess {:e} half dHd {:e} mode {:?}",
            worst.0,
            worst.1,
            worst.5,
            worst.2,
            worst.3,
            worst.3 - worst.2,
            worst.4,
            seq.mode(worst.1)
        );
    }
}
