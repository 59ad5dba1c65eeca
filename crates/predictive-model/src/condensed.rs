//! Condensed prediction of one scalar output of a discrete affine system over
//! the horizon: `y = S x0 + sum_i U_i u_i + k` (docs/math.md §6.1).

use faer::Mat;

use crate::error::PredictionError;

/// Largest horizon supported, steps.
pub const MAX_STEPS: usize = 1000;

/// One scalar output `y_k = c' x_k` at the samples `k = 1..=N` of the affine
/// system `x_{k+1} = A x_k + B u_k + k_d`, stacked:
///
/// ```text
/// Y = free * x0 + sum_i forced[i] * u_i + constant
/// ```
///
/// with `u_i = (u_i(0), .., u_i(N-1))` the `N` values of input `i`.
/// `forced[i]` is lower triangular Toeplitz (`forced[i][(k, t)] = c' A^(k-t) B_i`,
/// row `k` is sample `k + 1`).
#[derive(Clone, Debug, PartialEq)]
pub struct Condensed {
    /// `S` (N x state dimension).
    pub free: Mat<f64>,
    /// `U_i` (N x N), one per input.
    pub forced: Vec<Mat<f64>>,
    /// The constant's response `k` (N); zero for a linear system.
    pub constant: Vec<f64>,
}

impl Condensed {
    /// Condense output row `c` of `(a, b, k_d)` over `steps` samples.
    pub fn new(
        a: &Mat<f64>,
        b: &Mat<f64>,
        k_d: &[f64],
        c: &[f64],
        steps: usize,
    ) -> Result<Self, PredictionError> {
        let s = a.nrows();
        check_steps(steps)?;
        for (what, got) in [
            ("condense: A columns", a.ncols()),
            ("condense: B rows", b.nrows()),
            ("condense: constant", k_d.len()),
            ("condense: output row", c.len()),
        ] {
            if got != s {
                return Err(PredictionError::Dimension {
                    what,
                    expected: s,
                    got,
                });
            }
        }
        let q = b.ncols();
        // r[m] = c' A^m, m = 0..=N
        let mut r = Mat::<f64>::zeros(steps + 1, s);
        for j in 0..s {
            r[(0, j)] = c[j];
        }
        for m in 1..=steps {
            for j in 0..s {
                let mut v = 0.0;
                for i in 0..s {
                    v += r[(m - 1, i)] * a[(i, j)];
                }
                r[(m, j)] = v;
            }
        }
        let free = Mat::from_fn(steps, s, |k, j| r[(k + 1, j)]);
        // markov[i][m] = c' A^m B_i
        let mut forced = Vec::with_capacity(q);
        for input in 0..q {
            let markov: Vec<f64> = (0..steps)
                .map(|m| (0..s).map(|i| r[(m, i)] * b[(i, input)]).sum())
                .collect();
            forced.push(Mat::from_fn(steps, steps, |k, t| {
                if t <= k { markov[k - t] } else { 0.0 }
            }));
        }
        let mut constant = vec![0.0; steps];
        let mut acc = 0.0;
        for k in 0..steps {
            acc += (0..s).map(|i| r[(k, i)] * k_d[i]).sum::<f64>();
            constant[k] = acc;
        }
        Ok(Self {
            free,
            forced,
            constant,
        })
    }

    /// Number of samples `N`.
    pub fn steps(&self) -> usize {
        self.free.nrows()
    }

    /// Dimension of the initial state.
    pub fn state_dimension(&self) -> usize {
        self.free.ncols()
    }

    /// The free response `out = free * x0 + constant_scale * constant` (the part
    /// that changes every cycle). Allocates nothing.
    pub fn apply_free(
        &self,
        x0: &[f64],
        constant_scale: f64,
        out: &mut [f64],
    ) -> Result<(), PredictionError> {
        self.check_lengths(x0, out)?;
        for (k, o) in out.iter_mut().enumerate() {
            let mut v = constant_scale * self.constant[k];
            for (j, x) in x0.iter().enumerate() {
                v += self.free[(k, j)] * x;
            }
            *o = v;
        }
        Ok(())
    }

    /// The whole prediction `out = free x0 + sum_i forced[i] u_i + constant_scale * constant`
    /// for inputs stacked input by input (`inputs[i * N + t]` = input `i` at step `t`).
    /// Allocates nothing.
    pub fn predict(
        &self,
        x0: &[f64],
        inputs: &[f64],
        constant_scale: f64,
        out: &mut [f64],
    ) -> Result<(), PredictionError> {
        let n = self.steps();
        if inputs.len() != n * self.forced.len() {
            return Err(PredictionError::Dimension {
                what: "predict: inputs",
                expected: n * self.forced.len(),
                got: inputs.len(),
            });
        }
        self.apply_free(x0, constant_scale, out)?;
        for (i, u) in self.forced.iter().enumerate() {
            for (k, o) in out.iter_mut().enumerate() {
                for t in 0..=k {
                    *o += u[(k, t)] * inputs[i * n + t];
                }
            }
        }
        Ok(())
    }

    fn check_lengths(&self, x0: &[f64], out: &[f64]) -> Result<(), PredictionError> {
        if x0.len() != self.state_dimension() {
            return Err(PredictionError::Dimension {
                what: "initial state",
                expected: self.state_dimension(),
                got: x0.len(),
            });
        }
        if out.len() != self.steps() {
            return Err(PredictionError::Dimension {
                what: "output buffer",
                expected: self.steps(),
                got: out.len(),
            });
        }
        Ok(())
    }
}

pub(crate) fn check_steps(steps: usize) -> Result<(), PredictionError> {
    if steps == 0 || steps > MAX_STEPS {
        Err(PredictionError::InvalidSteps {
            steps,
            max: MAX_STEPS,
        })
    } else {
        Ok(())
    }
}

pub(crate) fn check_period(what: &'static str, value: f64) -> Result<(), PredictionError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PredictionError::InvalidPeriod { what, value })
    }
}
