//! Condensed prediction of the jerk-controlled masses and of the CoP (docs/math.md §6.1).

use faer::Mat;
use omnimpc_model::CopCoefficients;

use crate::condensed::{Condensed, check_period, check_steps};
use crate::error::PredictionError;
use crate::jerk::JerkIntegrator;

/// Position, velocity and acceleration of one coordinate of one mass over
/// `N` samples of period `T`, as functions of the initial
/// `(position, velocity, acceleration)` and the `N` jerks:
/// `P = S_p x0 + U_p J`, `V = S_v x0 + U_v J`, `A = S_a x0 + U_a J`
/// (row `k` = sample `k + 1`, time `(k + 1) T`).
#[derive(Clone, Debug, PartialEq)]
pub struct JerkPrediction {
    /// Sampling period `T`, s.
    pub period_s: f64,
    /// Positions (`S_p`, `U_p`), m.
    pub position: Condensed,
    /// Velocities (`S_v`, `U_v`), m/s.
    pub velocity: Condensed,
    /// Accelerations (`S_a`, `U_a`), m/s².
    pub acceleration: Condensed,
}

impl JerkPrediction {
    /// The prediction over `steps` samples of period `period_s`.
    ///
    /// ```
    /// let p = omnimpc_predictive_model::JerkPrediction::new(0.1, 16)?;
    /// let mut pos = [0.0; 16];
    /// // from rest at 1 m with 0.5 m/s: position after 1.6 s without jerk
    /// p.position.apply_free(&[1.0, 0.5, 0.0], 0.0, &mut pos)?;
    /// assert!((pos[15] - 1.8).abs() < 1e-12);
    /// # Ok::<(), omnimpc_predictive_model::PredictionError>(())
    /// ```
    pub fn new(period_s: f64, steps: usize) -> Result<Self, PredictionError> {
        check_period("sampling period", period_s)?;
        check_steps(steps)?;
        let integrator = JerkIntegrator::new(period_s);
        let a = Mat::from_fn(3, 3, |i, j| integrator.a[i][j]);
        let b = Mat::from_fn(3, 1, |i, _| integrator.b[i]);
        let zero = [0.0; 3];
        Ok(Self {
            period_s,
            position: Condensed::new(&a, &b, &zero, &[1.0, 0.0, 0.0], steps)?,
            velocity: Condensed::new(&a, &b, &zero, &[0.0, 1.0, 0.0], steps)?,
            acceleration: Condensed::new(&a, &b, &zero, &[0.0, 0.0, 1.0], steps)?,
        })
    }

    /// Number of samples `N`.
    pub fn steps(&self) -> usize {
        self.position.steps()
    }
}

/// The CoP of every sample along one horizontal coordinate for the n-mass
/// model: `D = sum_j (free[j] x0_j + forced[j] J_j) + offset`, with
/// `free[j] = pos_j S_p + acc_j S_a`, `forced[j] = pos_j U_p + acc_j U_a`
/// (`pos_j`, `acc_j` from [`CopCoefficients`]; the slope offset is added per cycle).
#[derive(Clone, Debug, PartialEq)]
pub struct CopPrediction {
    /// `free[j]` (N x 3) per mass.
    pub free: Vec<Mat<f64>>,
    /// `forced[j]` (N x N) per mass, lower triangular Toeplitz.
    pub forced: Vec<Mat<f64>>,
}

impl CopPrediction {
    /// From the masses' prediction and the CoP map's coefficients.
    pub fn new(
        jerk: &JerkPrediction,
        coefficients: &CopCoefficients,
    ) -> Result<Self, PredictionError> {
        let masses = coefficients.position.len();
        if coefficients.acceleration.len() != masses || masses == 0 {
            return Err(PredictionError::Dimension {
                what: "CoP coefficients: accelerations per mass",
                expected: masses.max(1),
                got: coefficients.acceleration.len(),
            });
        }
        let n = jerk.steps();
        let mut free = Vec::with_capacity(masses);
        let mut forced = Vec::with_capacity(masses);
        for (j, (&p, &a)) in coefficients
            .position
            .iter()
            .zip(&coefficients.acceleration)
            .enumerate()
        {
            for v in [p, a] {
                if !v.is_finite() {
                    return Err(PredictionError::NotFinite {
                        what: format!("CoP coefficient of mass {j}"),
                        value: v,
                    });
                }
            }
            free.push(Mat::from_fn(n, 3, |k, i| {
                p * jerk.position.free[(k, i)] + a * jerk.acceleration.free[(k, i)]
            }));
            forced.push(Mat::from_fn(n, n, |k, t| {
                p * jerk.position.forced[0][(k, t)] + a * jerk.acceleration.forced[0][(k, t)]
            }));
        }
        Ok(Self { free, forced })
    }

    /// Number of masses.
    pub fn masses(&self) -> usize {
        self.free.len()
    }

    /// Free CoP response along one coordinate: `out = sum_j free[j] x0[j] + offset_m`
    /// (`x0[j]` = (position, velocity, acceleration) of mass `j` along that
    /// coordinate). Allocates nothing.
    pub fn apply_free(
        &self,
        x0: &[[f64; 3]],
        offset_m: f64,
        out: &mut [f64],
    ) -> Result<(), PredictionError> {
        if x0.len() != self.masses() {
            return Err(PredictionError::Dimension {
                what: "CoP: mass states",
                expected: self.masses(),
                got: x0.len(),
            });
        }
        let n = self.free.first().map_or(0, |f| f.nrows());
        if out.len() != n {
            return Err(PredictionError::Dimension {
                what: "CoP: output buffer",
                expected: n,
                got: out.len(),
            });
        }
        for (k, o) in out.iter_mut().enumerate() {
            let mut v = offset_m;
            for (f, x) in self.free.iter().zip(x0) {
                v += f[(k, 0)] * x[0] + f[(k, 1)] * x[1] + f[(k, 2)] * x[2];
            }
            *o = v;
        }
        Ok(())
    }
}
