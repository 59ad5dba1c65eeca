//! The controllability of the tilt mode (the thesis's II.3.3 "problème de
//! contrôlabilité dans le cas de basculement"), stated as Kalman rank tests
//! of the tilt model's linearisation about each edge, for one, two and three
//! masses, continuous and over each horizon length.
//!
//! The expected ranks are derived by hand from the structure of the model
//! (docs/math.md §6.2), not computed by the code under test. Per normal
//! component, with `n` masses, the state is `x = (p_0, p_0', p_0'', ..,
//! p_{n-1}'', psi, psi')` (dimension `3n + 2`), the inputs the `n` jerks, and
//!
//! ```text
//! p_j''' = u_j,
//! psi''  = w2 psi + sum_{j>0} g_j (p_j - p_0) + sum_j a_j p_j''  (+ constant)
//! ```
//!
//! with `w2 = omega^2 > 0`, `g_j = (-gz) m_j / I_e > 0` and `a_j = -m_j h_j /
//! I_e < 0`. `A` has the eigenvalues 0 (multiplicity `3n`) and `+-omega`.
//!
//! **Continuous Kalman matrix** `K_k = [B, A B, .., A^(k-1) B]`. Write `e_q`
//! for the unit vector of coordinate `q`. Then `B e_j = e_{p_j''}`,
//! `A e_{p_j''} = e_{p_j'} + a_j e_{psi'}`, `A e_{p_j'} = e_{p_j}`,
//! `A e_{psi'} = e_{psi}`, `A e_psi = w2 e_{psi'}` and `A e_{p_j} = s_j
//! e_{psi'}` with `s_0 = -sum_{j>0} g_j`, `s_j = g_j`. Hence
//! `A B e_j = e_{p_j'} + a_j e_{psi'}`, `A^2 B e_j = e_{p_j} + a_j e_psi`,
//! `A^3 B e_j = (s_j + a_j w2) e_{psi'}` and `A^4 B e_j = (s_j + a_j w2)
//! e_psi`. The first three blocks are `3n` independent vectors (each holds a
//! distinct `e_{p_j''}`, `e_{p_j'}`, `e_{p_j}`); the fourth adds the one
//! direction `e_{psi'}` and the fifth `e_psi`, as soon as some `s_j + a_j w2
//! != 0` (for the base `s_0 + a_0 w2 < 0` always). So
//! `rank K_k = n k` for `k <= 3`, `3n + 1` for `k = 4` and `3n + 2`
//! (controllable) from `k = 5` on.
//!
//! **One input alone.** With only the upper body's jerk (`n = 2`, `u_0 = 0`)
//! the base's chain `(p_0, p_0', p_0'')` is never reached from rest: the rank
//! is at most `8 - 3 = 5`, and it is 5 (the chain of `c`, then `e_{psi'}`,
//! `e_psi`, since `g_1 + a_1 w2 = (-gz) m_1 (1 - h_1 S / I_e) / I_e != 0`
//! unless `I_e = h_1 S`, which needs `h_0 = h_1` or `m_0 h_0 = 0`). The same
//! holds with the base's jerk alone. A single input can never control the
//! two-mass system: `A`'s eigenvalue 0 has two independent eigenvectors
//! (any `p_0`, `p_1` with `psi = -g_1 (p_1 - p_0) / w2`, all rates zero),
//! and `rank [A, b] <= rank A + 1 = 7`.
//!
//! **Over a horizon of `N` samples** (exact zero-order-hold discretization
//! `A_d = e^(A T)`, `B_d = int_0^T e^(A s) ds B`), the states reachable in
//! `N` samples span `R_N = [B_d, A_d B_d, .., A_d^(N-1) B_d]`. Every column
//! is `f(A) B e_j` for a power series `f` (the same `f_k` for every input
//! `j` at sample `k`); by the relations above `f(A) B e_j = f_0 e_{p_j''} +
//! f_1 e_{p_j'} + f_2 e_{p_j} + (a_j f_1 + c_j delta) e_{psi'} + (a_j f_2 +
//! c_j epsilon) e_psi`, with `c_j = s_j + a_j w2`, `delta = f_3 + w2 f_5 +
//! ..`, `epsilon = f_4 + w2 f_6 + ..`: the column is `M_j v` for
//! `v = (f_0, f_1, f_2, delta, epsilon)` in `R^5`. The `N` samples give `N`
//! such `v`, spanning `W` (`dim W = min(N, 5)`: the five coordinates are
//! those of the sampled single-input system of minimal polynomial
//! `l^3 (l^2 - w2)`, controllable). `R_N = sum_j M_j W`; a combination
//! `sum_j M_j v_j` vanishes only if every `v_j` has `f_0 = f_1 = f_2 = 0`
//! (the chains' coordinates are separate) and `sum_j c_j (delta_j,
//! epsilon_j) = 0`. The `v` of `W` with their first three coordinates zero
//! form `U`, `dim U = N - 3` for `3 <= N <= 5` (the sampled triple
//! integrator reaches its 3 coordinates in 3 samples), so the kernel has
//! dimension `(n - 1) dim U` and, with `m = min(N, 5)`, `rank R_N = n m -
//! (n - 1) max(m - 3, 0)`:
//! `n N` up to `N = 3`, **`3n + 1` at `N = 4`** (for two masses, 7 of 8:
//! four samples of two jerks do not reach every state), `3n + 2` from
//! `N = 5` on, as the continuous `K_N`.
//!
//! **The tilt alone** (the rows of `psi` and `psi'`, what the recovery
//! must steer to `psi = 0`): its rank is `min(nN, 2)`: with two masses one
//! sample already reaches any `(psi, psi')` (the 2x2 block has determinant
//! `(a_0 c_1 - a_1 c_0)(f_1 epsilon - f_2 delta)`, nonzero for Pepper),
//! with one mass two samples are needed. The recovery QP's 16 samples are
//! far past every rank condition, so a "horizon too short" is a matter of
//! the constraints (reach, `psi >= 0`), not of controllability.

use faer::Mat;
use omnimpc_model::{MassGroup, MassModel, RobotModel, RobotSettings, SupportSettings, TiltModel};
use omnimpc_predictive_model::TiltDiscretization;
use omnimpc_predictive_model::controllability::{numerical_rank, reachability_matrix};

fn rank(m: &Mat<f64>) -> usize {
    numerical_rank(m.as_ref()).expect("svd converges")
}

fn kalman(a: &Mat<f64>, b: &Mat<f64>, inputs: &[usize], k: usize) -> Mat<f64> {
    reachability_matrix(a.as_ref(), b.as_ref(), inputs, k).expect("matching shapes")
}

fn pepper(mass_model: MassModel) -> RobotModel {
    let settings = RobotSettings {
        mass_model,
        // the three-mass model: base, upper body, arms (docs/model.md)
        mass_groups: match mass_model {
            MassModel::Custom => vec![MassGroup {
                name: "arms".into(),
                links: vec!["LArm".into(), "RArm".into()],
            }],
            _ => Vec::new(),
        },
        ..RobotSettings::default()
    };
    RobotModel::new(&settings, &SupportSettings::default()).expect("Pepper's model")
}

/// The tilt model about each of the three edges (the wheel each lifts).
fn edges(model: &RobotModel) -> Vec<(usize, TiltModel)> {
    (0..3)
        .map(|w| {
            (
                w,
                model
                    .tilt_model(w, model.flat_gravity())
                    .expect("an edge per wheel"),
            )
        })
        .collect()
}

const MODELS: [MassModel; 3] = [MassModel::One, MassModel::Two, MassModel::Custom];

#[test]
fn the_continuous_kalman_ranks_are_those_of_the_structure() {
    for mass_model in MODELS {
        let model = pepper(mass_model);
        let n = model.reduced.len();
        for (wheel, tilt) in edges(&model) {
            let sys = TiltDiscretization::continuous(&tilt).unwrap();
            let all: Vec<usize> = (0..n).collect();
            for k in 1..=6 {
                let expected = match k {
                    1..=3 => n * k,
                    4 => 3 * n + 1,
                    _ => 3 * n + 2,
                };
                let got = rank(&kalman(&sys.a, &sys.b, &all, k));
                assert_eq!(got, expected, "{n} masses, wheel {wheel} lifted, k = {k}");
            }
        }
    }
}

#[test]
fn one_jerk_alone_reaches_its_own_chain_and_the_tilt_only() {
    let model = pepper(MassModel::Two);
    for (wheel, tilt) in edges(&model) {
        let sys = TiltDiscretization::continuous(&tilt).unwrap();
        for input in [0, 1] {
            let got = rank(&kalman(&sys.a, &sys.b, &[input], 8));
            assert_eq!(
                got, 5,
                "wheel {wheel} lifted, only the jerk of mass {input}"
            );
        }
    }
}

#[test]
fn the_horizon_reaches_the_ranks_of_the_structure() {
    for mass_model in MODELS {
        let model = pepper(mass_model);
        let n = model.reduced.len();
        for (wheel, tilt) in edges(&model) {
            let disc = TiltDiscretization::new(&tilt, 0.1).unwrap();
            let dim = disc.state_dimension();
            assert_eq!(dim, 3 * n + 2);
            let all: Vec<usize> = (0..n).collect();
            for steps in [1, 2, 3, 4, 5, 8, 16, 24] {
                let reach = kalman(&disc.a, &disc.b, &all, steps);
                let m = steps.min(5);
                let expected = n * m - (n - 1) * m.saturating_sub(3);
                assert_eq!(
                    rank(&reach),
                    expected,
                    "{n} masses, wheel {wheel} lifted, N = {steps}"
                );
                let tilt_rows =
                    Mat::from_fn(2, reach.ncols(), |i, j| reach[(disc.angle_index() + i, j)]);
                assert_eq!(
                    rank(&tilt_rows),
                    (n * steps).min(2),
                    "tilt rows, {n} masses, wheel {wheel} lifted, N = {steps}"
                );
            }
        }
    }
}
