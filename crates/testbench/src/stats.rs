//! Statistics of the runs' figures, defined once.
//!
//! **Percentile.** Every percentile in the testbench (and in what it reports:
//! the push runner, the replay, the QP bench) is the *nearest rank*: the
//! `p`-th percentile of `n` sorted values is the value of rank
//! `ceil(p / 100 * n)` (1-based), clamped to `[1, n]`; that is, the smallest
//! value such that at least `p` % of the values are at or below it. The
//! median is the 50th percentile, the lower middle value for an even count.
//! An empty slice has every percentile 0.

/// The `p`-th percentile (`p` in percent) of `sorted` (ascending), by the
/// nearest rank (see the module documentation); 0 for an empty slice.
///
/// ```
/// use omnimpc_testbench::stats::percentile;
/// let v = [1.0, 2.0, 3.0, 4.0];
/// assert_eq!(percentile(&v, 50.0), 2.0);
/// assert_eq!(percentile(&v, 99.0), 4.0);
/// assert_eq!(percentile(&[], 50.0), 0.0);
/// ```
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    // `p * n` is an exact integer for integer `p`, so the rank is exact.
    let rank = (p * sorted.len() as f64 / 100.0).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// `values` sorted ascending (total order: NaN last).
pub fn sorted(mut values: Vec<f64>) -> Vec<f64> {
    values.sort_by(f64::total_cmp);
    values
}

/// The median of `sorted` (ascending): [`percentile`] 50.
pub fn median(sorted: &[f64]) -> f64 {
    percentile(sorted, 50.0)
}

/// A root mean square accumulated value by value.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rms {
    sum_of_squares: f64,
    count: u64,
}

impl Rms {
    /// Adds `value`.
    pub fn add(&mut self, value: f64) {
        self.sum_of_squares += value * value;
        self.count += 1;
    }

    /// The root mean square so far (0 before the first value).
    pub fn value(&self) -> f64 {
        (self.sum_of_squares / self.count.max(1) as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank() {
        let v: Vec<f64> = (1..=200).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), 100.0);
        assert_eq!(percentile(&v, 99.0), 198.0);
        assert_eq!(percentile(&v, 100.0), 200.0);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&[5.0], 99.0), 5.0);
        let odd = [1.0, 2.0, 3.0];
        assert_eq!(median(&odd), 2.0);
    }

    #[test]
    fn rms_of_values() {
        let mut r = Rms::default();
        assert_eq!(r.value(), 0.0);
        r.add(3.0);
        r.add(4.0);
        assert!((r.value() - 12.5f64.sqrt()).abs() < 1e-15);
    }
}
