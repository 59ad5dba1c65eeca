//! The tilt-mode augmented system about one edge (docs/math.md §6.2), discretized
//! exactly with a zero-order hold on the jerks, and its condensed prediction.
//!
//! State (normal components along the edge's outward normal `n`, base first):
//! `x = (p_0, p_0', p_0'', p_1, p_1', p_1'', .., psi, psi')`, dimension `3 n + 2`;
//! inputs: the normal jerks of the `n` masses. Continuous dynamics: every mass
//! a triple integrator, and
//!
//! ```text
//! psi'' = omega_sq psi + sum_j position_gain[j] (p_j - p_0)
//!       + sum_j acceleration_gain[j] p_j'' + constant
//! ```
//!
//! (the edge moves with the base, so only offsets from the base enter). The
//! tangential components are plain triple integrators ([`crate::JerkPrediction`]).

use faer::Mat;
use omnimpc_model::TiltModel;

use crate::condensed::{Condensed, check_period, check_steps};
use crate::error::PredictionError;
use crate::expm::expm;

/// The continuous tilt-mode system `x' = A x + B u + constant * k`.
#[derive(Clone, Debug, PartialEq)]
pub struct ContinuousTiltSystem {
    /// `A_c` ((3n+2) x (3n+2)).
    pub a: Mat<f64>,
    /// `B_c` ((3n+2) x n): each jerk into its mass's acceleration row.
    pub b: Mat<f64>,
    /// `k_c` (3n+2): a unit constant term in the `psi''` row.
    pub k: Vec<f64>,
}

/// Exact discretization `x_{k+1} = A x_k + B u_k + constant * k_unit` over one period.
#[derive(Clone, Debug, PartialEq)]
pub struct TiltDiscretization {
    /// Period, s.
    pub period_s: f64,
    /// Number of masses `n`.
    pub masses: usize,
    /// `A` ((3n+2) x (3n+2)).
    pub a: Mat<f64>,
    /// `B` ((3n+2) x n).
    pub b: Mat<f64>,
    /// Response over one period to a unit constant term in `psi''` (3n+2).
    pub k_unit: Vec<f64>,
}

impl TiltDiscretization {
    /// Index of `psi` in the state.
    pub fn angle_index(&self) -> usize {
        3 * self.masses
    }

    /// Index of `psi'` in the state.
    pub fn rate_index(&self) -> usize {
        3 * self.masses + 1
    }

    /// State dimension `3 n + 2`.
    pub fn state_dimension(&self) -> usize {
        3 * self.masses + 2
    }

    /// The continuous system `(A_c, B_c, k_c)` of `model` (for a unit constant).
    pub fn continuous(model: &TiltModel) -> Result<ContinuousTiltSystem, PredictionError> {
        let n = model.position_gain.len();
        if n == 0 || model.acceleration_gain.len() != n {
            return Err(PredictionError::TiltModel(format!(
                "{} position gains and {} acceleration gains: need the same number, at least one",
                n,
                model.acceleration_gain.len()
            )));
        }
        for (what, v) in std::iter::once(("omega_sq", model.omega_sq))
            .chain(model.position_gain.iter().map(|&v| ("position gain", v)))
            .chain(
                model
                    .acceleration_gain
                    .iter()
                    .map(|&v| ("acceleration gain", v)),
            )
        {
            if !v.is_finite() {
                return Err(PredictionError::NotFinite {
                    what: format!("tilt model {what}"),
                    value: v,
                });
            }
        }
        let s = 3 * n + 2;
        let (angle, rate) = (3 * n, 3 * n + 1);
        let mut a = Mat::<f64>::zeros(s, s);
        let mut b = Mat::<f64>::zeros(s, n);
        for j in 0..n {
            a[(3 * j, 3 * j + 1)] = 1.0;
            a[(3 * j + 1, 3 * j + 2)] = 1.0;
            b[(3 * j + 2, j)] = 1.0;
            if j > 0 {
                a[(rate, 3 * j)] += model.position_gain[j];
                a[(rate, 0)] -= model.position_gain[j];
            }
            a[(rate, 3 * j + 2)] += model.acceleration_gain[j];
        }
        a[(angle, rate)] = 1.0;
        a[(rate, angle)] = model.omega_sq;
        let mut k = vec![0.0; s];
        k[rate] = 1.0;
        Ok(ContinuousTiltSystem { a, b, k })
    }

    /// Discretize `model` over `period_s` with `expm([[A_c, B_c, k_c], [0, 0, 0]] T)`.
    pub fn new(model: &TiltModel, period_s: f64) -> Result<Self, PredictionError> {
        check_period("tilt discretization period", period_s)?;
        let ContinuousTiltSystem {
            a: ac,
            b: bc,
            k: kc,
        } = Self::continuous(model)?;
        let n = bc.ncols();
        let s = ac.nrows();
        let big = s + n + 1;
        let m = Mat::from_fn(big, big, |i, j| {
            if i >= s {
                0.0
            } else if j < s {
                ac[(i, j)] * period_s
            } else if j < s + n {
                bc[(i, j - s)] * period_s
            } else {
                kc[i] * period_s
            }
        });
        let e = expm(&m)?;
        Ok(Self {
            period_s,
            masses: n,
            a: Mat::from_fn(s, s, |i, j| e[(i, j)]),
            b: Mat::from_fn(s, n, |i, j| e[(i, s + j)]),
            k_unit: (0..s).map(|i| e[(i, s + n)]).collect(),
        })
    }

    /// One step: `next = A x + B jerks + constant * k_unit`. Allocates nothing.
    pub fn step(
        &self,
        x: &[f64],
        jerks: &[f64],
        constant: f64,
        next: &mut [f64],
    ) -> Result<(), PredictionError> {
        let s = self.state_dimension();
        for (what, got, expected) in [
            ("tilt step: state", x.len(), s),
            ("tilt step: jerks", jerks.len(), self.masses),
            ("tilt step: output", next.len(), s),
        ] {
            if got != expected {
                return Err(PredictionError::Dimension {
                    what,
                    expected,
                    got,
                });
            }
        }
        for (i, o) in next.iter_mut().enumerate() {
            let mut v = constant * self.k_unit[i];
            for (j, xj) in x.iter().enumerate() {
                v += self.a[(i, j)] * xj;
            }
            for (j, u) in jerks.iter().enumerate() {
                v += self.b[(i, j)] * u;
            }
            *o = v;
        }
        Ok(())
    }
}

/// Condensed tilt prediction: `Psi = S_psi x0 + sum_j U_psi[j] J_j + constant * k_psi`
/// and the same for `Psi'` (`J_j` = the normal jerks of mass `j` over the horizon).
#[derive(Clone, Debug, PartialEq)]
pub struct TiltPrediction {
    /// The one-period discretization.
    pub discretization: TiltDiscretization,
    /// Tilt angle at the samples, rad (`constant` = response to a unit constant term).
    pub angle: Condensed,
    /// Tilt rate at the samples, rad/s.
    pub rate: Condensed,
}

impl TiltPrediction {
    /// The prediction of `model` over `steps` samples of `period_s`.
    pub fn new(model: &TiltModel, period_s: f64, steps: usize) -> Result<Self, PredictionError> {
        check_steps(steps)?;
        let d = TiltDiscretization::new(model, period_s)?;
        let s = d.state_dimension();
        let mut c = vec![0.0; s];
        c[d.angle_index()] = 1.0;
        let angle = Condensed::new(&d.a, &d.b, &d.k_unit, &c, steps)?;
        c[d.angle_index()] = 0.0;
        c[d.rate_index()] = 1.0;
        let rate = Condensed::new(&d.a, &d.b, &d.k_unit, &c, steps)?;
        Ok(Self {
            discretization: d,
            angle,
            rate,
        })
    }

    /// Number of samples `N`.
    pub fn steps(&self) -> usize {
        self.angle.steps()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jerk::JerkIntegrator;

    fn pepper_tilt() -> TiltModel {
        let robot = omnimpc_model::RobotModel::pepper().unwrap();
        robot.tilt_model(2, robot.flat_gravity()).unwrap()
    }

    #[test]
    fn mass_blocks_are_the_exact_triple_integrator() {
        let t = 0.1;
        let d = TiltDiscretization::new(&pepper_tilt(), t).unwrap();
        let j = JerkIntegrator::new(t);
        for m in 0..d.masses {
            for r in 0..3 {
                for c in 0..3 {
                    assert!((d.a[(3 * m + r, 3 * m + c)] - j.a[r][c]).abs() < 1e-14);
                }
                assert!((d.b[(3 * m + r, m)] - j.b[r]).abs() < 1e-14);
            }
        }
        // masses do not feel the tilt
        for r in 0..3 * d.masses {
            assert_eq!(d.a[(r, d.angle_index())], 0.0);
            assert_eq!(d.k_unit[r], 0.0);
        }
    }

    #[test]
    fn free_tilt_is_hyperbolic() {
        let model = pepper_tilt();
        let d = TiltDiscretization::new(&model, 0.1).unwrap();
        let w = model.omega_rad_s();
        let x = w * 0.1;
        let (i, r) = (d.angle_index(), d.rate_index());
        assert!((d.a[(i, i)] - x.cosh()).abs() < 1e-13);
        assert!((d.a[(i, r)] - x.sinh() / w).abs() < 1e-13);
        assert!((d.a[(r, i)] - w * x.sinh()).abs() < 1e-12);
        // a unit constant: psi = (cosh(wt) - 1) / w²
        assert!((d.k_unit[i] - (x.cosh() - 1.0) / (w * w)).abs() < 1e-14);
    }
}
