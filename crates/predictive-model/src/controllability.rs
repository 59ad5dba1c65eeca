//! Kalman rank tests (the tilt mode's controllability, the thesis's II.3.3):
//! the reachability matrix `[B, A B, .., A^(k-1) B]` of a linear system and
//! its numerical rank. Used by the rank tests of the tilt model
//! (`tests/tilt_controllability.rs`) and the testbench's experiment.

use faer::{Mat, MatRef};

/// `[B, A B, .., A^(k-1) B]` over the input columns `inputs` of `b`
/// (`dim x inputs.len() k`); `None` if `a` is not square, `b` has another
/// row count or an input index is out of range.
pub fn reachability_matrix(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    inputs: &[usize],
    k: usize,
) -> Option<Mat<f64>> {
    let dim = a.nrows();
    if a.ncols() != dim || b.nrows() != dim || inputs.iter().any(|&j| j >= b.ncols()) {
        return None;
    }
    let mut out = Mat::zeros(dim, inputs.len() * k);
    let mut block: Mat<f64> = Mat::from_fn(dim, inputs.len(), |i, j| b[(i, inputs[j])]);
    for p in 0..k {
        for j in 0..inputs.len() {
            for i in 0..dim {
                out[(i, p * inputs.len() + j)] = block[(i, j)];
            }
        }
        block = a * &block;
    }
    Some(out)
}

/// Numerical rank of `m`: its singular values above `1e-9` of the largest,
/// on `m` with each row scaled so that its largest entry is 1 (the state's
/// positions, rates and accelerations differ by powers of the period and of
/// the tilt's `omega`). `None` if the SVD does not converge.
pub fn numerical_rank(m: MatRef<'_, f64>) -> Option<usize> {
    let mut scaled = m.to_owned();
    for i in 0..m.nrows() {
        let largest = (0..m.ncols()).map(|j| m[(i, j)].abs()).fold(0.0, f64::max);
        if largest > 0.0 {
            for j in 0..m.ncols() {
                scaled[(i, j)] /= largest;
            }
        }
    }
    let s = scaled.singular_values().ok()?;
    let top = s.first().copied().unwrap_or(0.0);
    Some(s.iter().filter(|&&v| v > 1e-9 * top).count())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_double_integrator_is_reached_in_two_steps_and_bad_shapes_are_refused() {
        let a = Mat::from_fn(2, 2, |i, j| if j == i + 1 { 1.0 } else { 0.0 });
        let b = Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 });
        let rank =
            |k| numerical_rank(reachability_matrix(a.as_ref(), b.as_ref(), &[0], k)?.as_ref());
        assert_eq!(rank(1), Some(1));
        assert_eq!(rank(2), Some(2));
        assert_eq!(rank(3), Some(2));
        assert!(reachability_matrix(a.as_ref(), b.as_ref(), &[1], 2).is_none());
        assert!(reachability_matrix(b.as_ref(), b.as_ref(), &[0], 2).is_none());
    }
}
