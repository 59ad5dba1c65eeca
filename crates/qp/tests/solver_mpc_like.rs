//! A synthetic receding-horizon QP of the balanced mode's shape, used by the
//! solver tests and benchmarks (included with `#[path]`), and its own sanity
//! tests.
//!
//! Two point masses (base `b`, upper body `c`), each horizontal coordinate a
//! triple integrator driven by piecewise-constant jerk (docs/math.md §6.1), sampling
//! period `T = 0.1 s`, `N` steps, `n = 4N` jerks ordered
//! `(J_bx, J_by, J_cx, J_cy)`. Objective: base velocity tracking, CoP close
//! to the base, upper body above the base, small jerk. Rows: the CoP (ZMP of
//! the two masses) inside an equilateral triangle around the base (3 per
//! step, one-sided), two-sided base velocity and acceleration boxes and a
//! two-sided kinematic box on `c - b` (2 + 2 + 2 per step and axis...), i.e.
//! `9N` rows; simple bounds on the jerks. The state moves in closed loop: the
//! first jerk of each solution is applied for the control period `dt = 10 ms`.
#![allow(dead_code)]

use faer::Mat;
use omnimpc_qp::{ActiveSetSolver, DenseQp, QpError, QpSolver};

const T: f64 = 0.1;
const DT: f64 = 0.01;
const MASS_B: f64 = 17.0;
const MASS_C: f64 = 12.0;
const HEIGHT_B: f64 = 0.2;
const HEIGHT_C: f64 = 0.6;
const GRAVITY: f64 = 9.81;
const TRIANGLE_INRADIUS: f64 = 0.12;
const V_MAX: f64 = 0.5;
const A_MAX: f64 = 1.0;
const REACH: f64 = 0.08;
const JERK_MAX: f64 = 30.0;
const W_VEL: f64 = 1.0;
const W_COP: f64 = 5.0;
const W_POSTURE: f64 = 5.0;
const W_JERK: f64 = 1e-3;

/// One condensed chain: `value = S x0 + U J` for position, velocity, acceleration.
struct Chain {
    up: Mat<f64>,
    uv: Mat<f64>,
    ua: Mat<f64>,
    sp: Mat<f64>,
    sv: Mat<f64>,
    sa: Mat<f64>,
}

fn chain(n: usize) -> Chain {
    let lower = |f: &dyn Fn(f64) -> f64| {
        Mat::from_fn(n, n, |i, j| if i >= j { f((i - j) as f64) } else { 0.0 })
    };
    Chain {
        up: lower(&|k| T.powi(3) / 6.0 * (1.0 + 3.0 * k + 3.0 * k * k)),
        uv: lower(&|k| T * T / 2.0 * (1.0 + 2.0 * k)),
        ua: lower(&|_| T),
        sp: Mat::from_fn(n, 3, |i, j| {
            let t = (i + 1) as f64 * T;
            [1.0, t, t * t / 2.0][j]
        }),
        sv: Mat::from_fn(n, 3, |i, j| [0.0, 1.0, (i + 1) as f64 * T][j]),
        sa: Mat::from_fn(n, 3, |_, j| [0.0, 0.0, 1.0][j]),
    }
}

/// The synthetic MPC problem in closed loop.
pub struct MpcLike {
    /// Horizon length N.
    pub steps: usize,
    chain: Chain,
    /// Rows as `(coefficients over the 4 chains' jerk blocks)`, built once.
    /// The QP template: H and C fixed, g/l/u refreshed by `update`.
    pub qp: DenseQp,
    /// States of the chains bx, by, cx, cy: (position, velocity, acceleration).
    pub state: [[f64; 3]; 4],
    /// Time in seconds.
    pub time: f64,
}

/// Per-step CoP offset coefficients: `D - P_b = cb * (Up Jb) + ... ` written
/// as linear maps on (x0, J) of one axis.
fn cop_maps(c: &Chain) -> (Mat<f64>, Mat<f64>) {
    // D - P_b = (m_c (P_c - P_b) - (m_b h_b A_b + m_c h_c A_c) / g) / M
    let m = MASS_B + MASS_C;
    let n = c.up.nrows();
    let on_b = Mat::from_fn(n, n, |i, j| {
        (-MASS_C * c.up[(i, j)] - MASS_B * HEIGHT_B * c.ua[(i, j)] / GRAVITY) / m
    });
    let on_c = Mat::from_fn(n, n, |i, j| {
        (MASS_C * c.up[(i, j)] - MASS_C * HEIGHT_C * c.ua[(i, j)] / GRAVITY) / m
    });
    (on_b, on_c)
}

/// Constant part of `D - P_b` of one axis at step i for states xb, xc.
fn cop_const(c: &Chain, i: usize, xb: &[f64; 3], xc: &[f64; 3]) -> f64 {
    let m = MASS_B + MASS_C;
    let row = |s: &Mat<f64>, x: &[f64; 3]| (0..3).map(|j| s[(i, j)] * x[j]).sum::<f64>();
    (MASS_C * (row(&c.sp, xc) - row(&c.sp, xb))
        - (MASS_B * HEIGHT_B * row(&c.sa, xb) + MASS_C * HEIGHT_C * row(&c.sa, xc)) / GRAVITY)
        / m
}

fn edge_normal(e: usize) -> (f64, f64) {
    let angle = std::f64::consts::PI * (0.5 + 2.0 * e as f64 / 3.0);
    (angle.cos(), angle.sin())
}

impl MpcLike {
    /// Build the problem for a horizon of `steps` samples (n = 4 steps).
    pub fn new(steps: usize) -> Self {
        let ns = steps;
        let n = 4 * ns;
        let c = chain(ns);
        let (cop_b, cop_c) = cop_maps(&c);
        // Hessian: blocks per axis (b, c) coupled through CoP and posture.
        let mut h = Mat::<f64>::zeros(n, n);
        let add_quad = |h: &mut Mat<f64>, w: f64, blocks: &[(usize, &Mat<f64>)]| {
            // w * (sum_k M_k J_k)' (sum_k M_k J_k)
            for (bi, mi) in blocks {
                for (bj, mj) in blocks {
                    for r in 0..ns {
                        for cc in 0..ns {
                            let mut s = 0.0;
                            for t in 0..ns {
                                s += mi[(t, r)] * mj[(t, cc)];
                            }
                            h[(bi * ns + r, bj * ns + cc)] += w * s;
                        }
                    }
                }
            }
        };
        let neg_up = Mat::from_fn(ns, ns, |i, j| -c.up[(i, j)]);
        for axis in 0..2 {
            let (b, cb) = (axis, 2 + axis);
            add_quad(&mut h, W_VEL, &[(b, &c.uv)]);
            add_quad(&mut h, W_COP, &[(b, &cop_b), (cb, &cop_c)]);
            add_quad(&mut h, W_POSTURE, &[(b, &neg_up), (cb, &c.up)]);
        }
        for i in 0..n {
            h[(i, i)] += W_JERK;
        }
        // Rows: CoP triangle 3 per step, base velocity 2 per step, base
        // acceleration 2 per step, posture box 2 per step.
        let m = 9 * ns;
        let mut cm = Mat::<f64>::zeros(m, n);
        for i in 0..ns {
            for e in 0..3 {
                let (nx, ny) = edge_normal(e);
                let row = 3 * i + e;
                for j in 0..ns {
                    cm[(row, j)] = nx * cop_b[(i, j)];
                    cm[(row, ns + j)] = ny * cop_b[(i, j)];
                    cm[(row, 2 * ns + j)] = nx * cop_c[(i, j)];
                    cm[(row, 3 * ns + j)] = ny * cop_c[(i, j)];
                }
            }
            for axis in 0..2 {
                for j in 0..ns {
                    cm[(3 * ns + 2 * i + axis, axis * ns + j)] = c.uv[(i, j)];
                    cm[(5 * ns + 2 * i + axis, axis * ns + j)] = c.ua[(i, j)];
                    cm[(7 * ns + 2 * i + axis, axis * ns + j)] = -c.up[(i, j)];
                    cm[(7 * ns + 2 * i + axis, (2 + axis) * ns + j)] = c.up[(i, j)];
                }
            }
        }
        let mut qp = DenseQp::zeros(n, m);
        qp.hessian = h;
        qp.constraints = cm;
        qp.bounds_lower = vec![-JERK_MAX; n];
        qp.bounds_upper = vec![JERK_MAX; n];
        let mut this = Self {
            steps,
            chain: c,
            qp,
            state: [[0.0; 3]; 4],
            time: 0.0,
        };
        this.update();
        this
    }

    /// Reference base velocity at time `t`: a square wave in x (beyond the
    /// velocity limit half of the time) and a slow sine in y.
    pub fn reference(t: f64) -> (f64, f64) {
        let vx = if (t / 1.5).floor() as i64 % 2 == 0 {
            0.7
        } else {
            -0.4
        };
        (vx, 0.3 * (0.8 * t).sin())
    }

    /// Refresh `g`, `lower`, `upper` of `qp` for the current state and time.
    pub fn update(&mut self) {
        let ns = self.steps;
        let c = &self.chain;
        let (cop_b, cop_c) = cop_maps(c);
        let n = 4 * ns;
        let mut g = vec![0.0; n];
        let sdot =
            |s: &Mat<f64>, i: usize, x: &[f64; 3]| (0..3).map(|j| s[(i, j)] * x[j]).sum::<f64>();
        for axis in 0..2 {
            let xb = self.state[axis];
            let xc = self.state[2 + axis];
            for i in 0..ns {
                let tref = self.time + (i + 1) as f64 * T;
                let (rx, ry) = Self::reference(tref);
                let vref = if axis == 0 { rx } else { ry };
                let ev = sdot(&c.sv, i, &xb) - vref;
                let ed = cop_const(c, i, &xb, &xc);
                let ep = sdot(&c.sp, i, &xc) - sdot(&c.sp, i, &xb);
                for j in 0..ns {
                    g[axis * ns + j] += W_VEL * c.uv[(i, j)] * ev + W_COP * cop_b[(i, j)] * ed
                        - W_POSTURE * c.up[(i, j)] * ep;
                    g[(2 + axis) * ns + j] +=
                        W_COP * cop_c[(i, j)] * ed + W_POSTURE * c.up[(i, j)] * ep;
                }
            }
        }
        self.qp.gradient = g;
        for i in 0..ns {
            let dx = cop_const(c, i, &self.state[0], &self.state[2]);
            let dy = cop_const(c, i, &self.state[1], &self.state[3]);
            for e in 0..3 {
                let (nx, ny) = edge_normal(e);
                self.qp.lower[3 * i + e] = f64::NEG_INFINITY;
                self.qp.upper[3 * i + e] = TRIANGLE_INRADIUS - nx * dx - ny * dy;
            }
            for axis in 0..2 {
                let xb = self.state[axis];
                let xc = self.state[2 + axis];
                let v0 = sdot(&c.sv, i, &xb);
                let a0 = sdot(&c.sa, i, &xb);
                let p0 = sdot(&c.sp, i, &xc) - sdot(&c.sp, i, &xb);
                let rv = 3 * ns + 2 * i + axis;
                let ra = 5 * ns + 2 * i + axis;
                let rp = 7 * ns + 2 * i + axis;
                self.qp.lower[rv] = -V_MAX - v0;
                self.qp.upper[rv] = V_MAX - v0;
                self.qp.lower[ra] = -A_MAX - a0;
                self.qp.upper[ra] = A_MAX - a0;
                self.qp.lower[rp] = -REACH - p0;
                self.qp.upper[rp] = REACH - p0;
            }
        }
    }

    /// Apply the first jerk of each chain of `solution` for one control
    /// period and refresh the QP.
    pub fn advance(&mut self, solution: &[f64]) {
        let ns = self.steps;
        for (k, x) in self.state.iter_mut().enumerate() {
            let j = solution[k * ns];
            let [p, v, a] = *x;
            *x = [
                p + DT * v + DT * DT / 2.0 * a + DT.powi(3) / 6.0 * j,
                v + DT * a + DT * DT / 2.0 * j,
                a + DT * j,
            ];
        }
        self.time += DT;
        self.update();
    }
}

/// Per-cycle data `(g, lower, upper)` of a closed-loop run.
pub type CycleData = (Vec<f64>, Vec<f64>, Vec<f64>);

/// Run `cycles` closed-loop cycles with the active-set solver, returning the
/// QP template and each cycle's data (so benchmarks replay a fixed sequence).
pub fn closed_loop(steps: usize, cycles: usize) -> Result<(DenseQp, Vec<CycleData>), QpError> {
    let mut mpc = MpcLike::new(steps);
    let mut solver = ActiveSetSolver::default();
    solver.prepare(&mpc.qp)?;
    let mut data = Vec::with_capacity(cycles);
    for _ in 0..cycles {
        data.push((
            mpc.qp.gradient.clone(),
            mpc.qp.lower.clone(),
            mpc.qp.upper.clone(),
        ));
        solver.solve(&mpc.qp)?;
        let x = solver.solution().to_vec();
        mpc.advance(&x);
    }
    Ok((mpc.qp.clone(), data))
}

/// Copy one cycle's data into `qp`.
pub fn load(qp: &mut DenseQp, cycle: &CycleData) {
    qp.gradient.copy_from_slice(&cycle.0);
    qp.lower.copy_from_slice(&cycle.1);
    qp.upper.copy_from_slice(&cycle.2);
}

#[test]
fn hessian_is_symmetric_positive_definite_and_sizes_match() {
    for steps in [16, 20, 30] {
        let mpc = MpcLike::new(steps);
        let h = &mpc.qp.hessian;
        assert_eq!(h.nrows(), 4 * steps);
        assert_eq!(mpc.qp.m(), 9 * steps);
        for i in 0..h.nrows() {
            for j in 0..i {
                assert!((h[(i, j)] - h[(j, i)]).abs() <= 1e-12 * (1.0 + h[(i, j)].abs()));
            }
        }
        assert!(h.as_ref().llt(faer::Side::Lower).is_ok());
    }
}

#[test]
fn gradient_matches_finite_difference_of_the_tracking_cost() {
    // The gradient at J = 0 is d/dJ of the cost; check it against a central
    // difference of the cost written directly from the chains.
    let mut mpc = MpcLike::new(4);
    mpc.state = [
        [0.1, 0.3, -0.2],
        [0.0, -0.1, 0.4],
        [0.12, 0.2, 0.0],
        [0.03, 0.0, -0.1],
    ];
    mpc.time = 0.7;
    mpc.update();
    let ns = mpc.steps;
    let n = 4 * ns;
    let cost = |jerks: &[f64]| -> f64 {
        // predicted trajectories from the exact triple integrator at period T
        let mut total = 0.0;
        for axis in 0..2 {
            let mut xb = mpc.state[axis];
            let mut xc = mpc.state[2 + axis];
            for i in 0..ns {
                let step = |x: [f64; 3], j: f64| {
                    [
                        x[0] + T * x[1] + T * T / 2.0 * x[2] + T.powi(3) / 6.0 * j,
                        x[1] + T * x[2] + T * T / 2.0 * j,
                        x[2] + T * j,
                    ]
                };
                xb = step(xb, jerks[axis * ns + i]);
                xc = step(xc, jerks[(2 + axis) * ns + i]);
                let tref = mpc.time + (i + 1) as f64 * T;
                let (rx, ry) = MpcLike::reference(tref);
                let vref = if axis == 0 { rx } else { ry };
                let m = MASS_B + MASS_C;
                let d = (MASS_C * (xc[0] - xb[0])
                    - (MASS_B * HEIGHT_B * xb[2] + MASS_C * HEIGHT_C * xc[2]) / GRAVITY)
                    / m;
                total += 0.5 * W_VEL * (xb[1] - vref).powi(2)
                    + 0.5 * W_COP * d * d
                    + 0.5 * W_POSTURE * (xc[0] - xb[0]).powi(2);
            }
        }
        total + 0.5 * W_JERK * jerks.iter().map(|j| j * j).sum::<f64>()
    };
    let zero = vec![0.0; n];
    for k in 0..n {
        let mut plus = zero.clone();
        let mut minus = zero.clone();
        plus[k] = 1e-4;
        minus[k] = -1e-4;
        let fd = (cost(&plus) - cost(&minus)) / 2e-4;
        assert!(
            (fd - mpc.qp.gradient[k]).abs() < 1e-7 * (1.0 + fd.abs()),
            "k {k}: {fd} vs {}",
            mpc.qp.gradient[k]
        );
    }
    // and the Hessian: cost(e_k) - cost(0) - g_k = H_kk / 2
    for k in 0..n {
        let mut e = zero.clone();
        e[k] = 1.0;
        let second = 2.0 * (cost(&e) - cost(&zero) - mpc.qp.gradient[k]);
        assert!((second - mpc.qp.hessian[(k, k)]).abs() < 1e-8 * (1.0 + second.abs()));
    }
}

#[test]
fn closed_loop_stays_feasible_and_uses_constraints() {
    let (qp, data) = closed_loop(16, 300).expect("closed loop solves every cycle");
    assert_eq!(data.len(), 300);
    // The velocity limit binds: the reference asks 0.7 m/s, the limit is 0.5.
    let mut solver = ActiveSetSolver::default();
    let mut qp = qp;
    solver.prepare(&qp).unwrap();
    let mut max_active = 0;
    for cycle in &data {
        load(&mut qp, cycle);
        solver.solve(&qp).unwrap();
        max_active = max_active.max(solver.active_set_size());
    }
    assert!(max_active >= 3, "max active set {max_active}");
}
