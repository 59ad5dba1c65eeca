//! The leg IK (Newton with the exact Jacobian) against the method it replaced:
//! Newton with a central-difference Jacobian on the public forward kinematics,
//! same tolerance (residual norm < 1e-13), same backtracking and projection.
//! Both must land on the same angles to 1e-10 rad.

use omnimpc_model::{LegAngles, LegKinematics, RobotModel};

/// The previous `LegKinematics::inverse`, on the public API.
fn reference_inverse(
    leg: &LegKinematics,
    target: [f64; 2],
    pitch: f64,
    initial: LegAngles,
) -> Option<LegAngles> {
    let (lower, upper) = leg.limits_rad();
    let lean_target = pitch.sin();
    let clamp = |q: &mut LegAngles| {
        for k in 0..3 {
            q[k] = q[k].clamp(lower[k], upper[k]);
        }
    };
    let residual = |q: &LegAngles| {
        let (offset, _) = leg.body_offset(q);
        let lean = leg.torso_lean(q);
        [
            offset[0] - target[0],
            offset[1] - target[1],
            lean[0] - lean_target,
        ]
    };
    let norm = |r: &[f64; 3]| (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    let mut q = initial;
    clamp(&mut q);
    let mut r = residual(&q);
    for _ in 0..60 {
        if norm(&r) < 1e-13 {
            return Some(q);
        }
        let mut jac = [[0.0; 3]; 3];
        const H: f64 = 1e-6;
        for k in 0..3 {
            let (mut qp, mut qm) = (q, q);
            qp[k] += H;
            qm[k] -= H;
            let (rp, rm) = (residual(&qp), residual(&qm));
            for i in 0..3 {
                jac[i][k] = (rp[i] - rm[i]) / (2.0 * H);
            }
        }
        let step = solve3(jac, [-r[0], -r[1], -r[2]])?;
        let mut alpha = 1.0;
        let current = norm(&r);
        let mut accepted = false;
        for _ in 0..20 {
            let mut trial = [
                q[0] + alpha * step[0],
                q[1] + alpha * step[1],
                q[2] + alpha * step[2],
            ];
            clamp(&mut trial);
            let rt = residual(&trial);
            if norm(&rt) < current {
                q = trial;
                r = rt;
                accepted = true;
                break;
            }
            alpha *= 0.5;
        }
        if !accepted {
            return None;
        }
    }
    None
}

fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    for col in 0..3 {
        let pivot = (col..3).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-14 {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..3 {
            let f = a[row][col] / a[col][col];
            for k in col..3 {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 3];
    for row in (0..3).rev() {
        let mut s = b[row];
        for k in row + 1..3 {
            s -= a[row][k] * x[k];
        }
        x[row] = s / a[row][row];
    }
    Some(x)
}

#[test]
fn exact_jacobian_newton_matches_the_finite_difference_method() {
    let model = RobotModel::pepper().expect("built-in model");
    let leg = &model.leg;
    let (lower, upper) = leg.limits_rad();
    let steps = 5;
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for i in 0..steps {
        for j in 0..steps {
            for k in 0..steps {
                let f = |idx: usize, n: usize| {
                    0.8 * (lower[idx] + (upper[idx] - lower[idx]) * n as f64 / (steps - 1) as f64)
                };
                let angles = [f(0, i), f(1, j), f(2, k)];
                let (offset, _) = leg.body_offset(&angles);
                let pitch = leg.torso_lean(&angles)[0].asin();
                // a cold start, and a warm start near the answer (the control loop)
                let near = [angles[0] + 0.01, angles[1] - 0.01, angles[2] + 0.005];
                for initial in [[0.0; 3], near] {
                    let new = leg
                        .inverse(offset, pitch, initial)
                        .unwrap_or_else(|e| panic!("IK failed at {angles:?}: {e}"));
                    let old = reference_inverse(leg, offset, pitch, initial)
                        .unwrap_or_else(|| panic!("reference IK failed at {angles:?}"));
                    for m in 0..3 {
                        worst = worst.max((new.angles_rad[m] - old[m]).abs());
                    }
                    // the height reported is the forward kinematics' at the solution
                    let (_, height) = leg.body_offset(&new.angles_rad);
                    assert!((new.upper_body_height_m - height).abs() < 1e-12);
                    compared += 1;
                }
            }
        }
    }
    assert_eq!(compared, 2 * steps * steps * steps);
    assert!(worst < 1e-10, "largest angle difference {worst:e} rad");
}

#[test]
fn warm_started_control_loop_targets_match_the_finite_difference_method() {
    // A slowly moving offset target, each solve started from the last answer,
    // as `Actuation::leg_targets` does.
    let model = RobotModel::pepper().expect("built-in model");
    let leg = &model.leg;
    let pitch = model.torso_pitch_rad;
    let mut q_new = [0.0; 3];
    let mut q_old = [0.0; 3];
    let mut worst: f64 = 0.0;
    let mut total_iterations = 0;
    for cycle in 0..400 {
        let t = cycle as f64 * 0.01;
        let target = [0.03 * (1.3 * t).sin(), 0.02 * (0.7 * t).cos() - 0.01];
        let new = leg.inverse(target, pitch, q_new).expect("reachable");
        let old = reference_inverse(leg, target, pitch, q_old).expect("reachable");
        for m in 0..3 {
            worst = worst.max((new.angles_rad[m] - old[m]).abs());
        }
        total_iterations += new.iterations;
        q_new = new.angles_rad;
        q_old = old;
    }
    assert!(worst < 1e-10, "largest angle difference {worst:e} rad");
    // warm started, Newton needs about one iteration per cycle
    assert!(total_iterations <= 3 * 400, "{total_iterations} iterations");
}
