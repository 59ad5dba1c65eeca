//! Matrix exponential of small dense matrices (scaling and squaring with a
//! truncated Taylor series), used for the exact zero-order-hold discretization.

use faer::Mat;

use crate::error::PredictionError;

/// `exp(a)` for a small dense square matrix.
///
/// The matrix is scaled by `2^-s` so that its 1-norm is at most 1/2, the
/// Taylor series is summed until the next term is below `1e-17` relative to
/// the sum (at most 30 terms: the truncation error is below `0.5^31 / 31!`),
/// and the result is squared `s` times.
///
/// ```
/// use faer::Mat;
/// let a = Mat::from_fn(2, 2, |i, j| [[0.0, 1.0], [-1.0, 0.0]][i][j]);
/// let e = omnimpc_predictive_model::expm(&a)?;
/// assert!((e[(0, 0)] - 1f64.cos()).abs() < 1e-14);
/// assert!((e[(0, 1)] - 1f64.sin()).abs() < 1e-14);
/// # Ok::<(), omnimpc_predictive_model::PredictionError>(())
/// ```
pub fn expm(a: &Mat<f64>) -> Result<Mat<f64>, PredictionError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(PredictionError::Dimension {
            what: "expm: matrix columns",
            expected: n,
            got: a.ncols(),
        });
    }
    let mut norm = 0.0f64;
    for j in 0..n {
        let mut col = 0.0;
        for i in 0..n {
            let v = a[(i, j)];
            if !v.is_finite() {
                return Err(PredictionError::NotFinite {
                    what: format!("expm: entry ({i}, {j})"),
                    value: v,
                });
            }
            col += v.abs();
        }
        norm = norm.max(col);
    }
    let mut squarings = 0u32;
    let mut scale = 1.0;
    while norm * scale > 0.5 && squarings < 200 {
        scale *= 0.5;
        squarings += 1;
    }
    let scaled = Mat::from_fn(n, n, |i, j| a[(i, j)] * scale);
    let mut sum = Mat::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.0 });
    let mut term = sum.clone();
    for k in 1..=30 {
        term = multiply(&term, &scaled);
        let inv = 1.0 / k as f64;
        let mut largest = 0.0f64;
        for j in 0..n {
            for i in 0..n {
                term[(i, j)] *= inv;
                sum[(i, j)] += term[(i, j)];
                largest = largest.max(term[(i, j)].abs());
            }
        }
        if largest <= 1e-17 {
            break;
        }
    }
    for _ in 0..squarings {
        sum = multiply(&sum, &sum);
    }
    Ok(sum)
}

/// Dense product `a b` (small matrices; plain loops).
pub(crate) fn multiply(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let (n, m, p) = (a.nrows(), a.ncols(), b.ncols());
    let mut out = Mat::zeros(n, p);
    for j in 0..p {
        for k in 0..m {
            let bkj = b[(k, j)];
            if bkj != 0.0 {
                for i in 0..n {
                    out[(i, j)] += a[(i, k)] * bkj;
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nilpotent_triple_integrator_is_exact() {
        let t = 0.37;
        let a = Mat::from_fn(3, 3, |i, j| if j == i + 1 { t } else { 0.0 });
        let e = expm(&a).unwrap();
        let want = [[1.0, t, t * t / 2.0], [0.0, 1.0, t], [0.0, 0.0, 1.0]];
        for i in 0..3 {
            for j in 0..3 {
                assert!((e[(i, j)] - want[i][j]).abs() < 1e-15, "({i},{j})");
            }
        }
    }

    #[test]
    fn hyperbolic_block_needs_scaling() {
        // exp([[0, 1], [w², 0]] t) = [[cosh, sinh/w], [w sinh, cosh]] (w t)
        let (w, t) = (3.8, 1.7);
        let a = Mat::from_fn(2, 2, |i, j| [[0.0, t], [w * w * t, 0.0]][i][j]);
        let e = expm(&a).unwrap();
        let x = w * t;
        let want = [[x.cosh(), x.sinh() / w], [w * x.sinh(), x.cosh()]];
        for i in 0..2 {
            for j in 0..2 {
                let rel = (e[(i, j)] - want[i][j]).abs() / want[i][j].abs();
                assert!(rel < 1e-13, "({i},{j}) rel {rel}");
            }
        }
    }

    #[test]
    fn rejects_non_finite_and_non_square() {
        let mut a = Mat::<f64>::zeros(2, 2);
        a[(1, 0)] = f64::NAN;
        assert!(matches!(expm(&a), Err(PredictionError::NotFinite { .. })));
        assert!(matches!(
            expm(&Mat::zeros(2, 3)),
            Err(PredictionError::Dimension { .. })
        ));
    }
}
