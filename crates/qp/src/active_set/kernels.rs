//! Small dense kernels of the active-set solver: dot products, axpy and Givens
//! rotations on contiguous slices. Written as plain loops (four independent
//! accumulators so the compiler can vectorise); they never allocate. They
//! are `#[inline(always)]`: the solver's hot methods are compiled twice, for
//! the baseline and for AVX2 ([`Isa`]), and the kernels must be compiled
//! into each.

/// The vector instructions the solver's hot methods run with. Both builds
/// compute the same IEEE operations in the same order (Rust never contracts
/// `a * b + c` into a fused multiply-add and never reassociates
/// floating-point sums), so their results are bit-identical: only the width
/// of the vector registers differs (test `solver_vector_extensions.rs`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum Isa {
    /// The target's baseline (SSE2 on x86_64).
    #[default]
    Baseline,
    /// AVX2 (x86_64 only, detected at run time).
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Isa {
    /// AVX2 when `enabled` and the CPU has it, the baseline otherwise.
    pub(crate) fn detect(enabled: bool) -> Self {
        #[cfg(target_arch = "x86_64")]
        if enabled && std::arch::is_x86_feature_detected!("avx2") {
            return Isa::Avx2;
        }
        let _ = enabled;
        Isa::Baseline
    }
}

/// `a . b` over the common length.
#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut tail = 0.0;
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += x * y;
    }
    (acc[0] + acc[2]) + (acc[1] + acc[3]) + tail
}

/// `[c0 . a, c1 . a, c2 . a, c3 . a]` over `a.len()` (every `c` at least
/// that long): one pass over `a` for four columns, each summed in four
/// lanes (entry `i` in lane `i mod 4`, as [`dot`] does), the lanes added in
/// a fixed order at the end: every build (baseline or AVX2) gives the same
/// bits.
///
/// The lanes pass through [`std::hint::black_box`] before they are added:
/// an identity, but it keeps LLVM's SLP vectorizer from pairing lanes for
/// that final sum, which otherwise makes it split the loop into two-wide
/// vectors (seen with `objdump` on the AVX2 build: `xmm` instead of one
/// `ymm` register per column). Only speed depends on it, never the result.
#[inline(always)]
pub(crate) fn dot4(a: &[f64], c: [&[f64]; 4]) -> [f64; 4] {
    let len = a.len();
    let body = len - len % 4;
    let cols = [&c[0][..len], &c[1][..len], &c[2][..len], &c[3][..len]];
    let mut acc = [[0.0f64; 4]; 4];
    let chunks = a[..body]
        .chunks_exact(4)
        .zip(cols[0][..body].chunks_exact(4))
        .zip(cols[1][..body].chunks_exact(4))
        .zip(cols[2][..body].chunks_exact(4))
        .zip(cols[3][..body].chunks_exact(4));
    for ((((x, y0), y1), y2), y3) in chunks {
        for l in 0..4 {
            acc[0][l] += y0[l] * x[l];
            acc[1][l] += y1[l] * x[l];
            acc[2][l] += y2[l] * x[l];
            acc[3][l] += y3[l] * x[l];
        }
    }
    let acc = std::hint::black_box(acc);
    let mut out = [0.0f64; 4];
    for ((o, lanes), col) in out.iter_mut().zip(&acc).zip(&cols) {
        let mut tail = 0.0;
        for (x, y) in a[body..].iter().zip(&col[body..]) {
            tail += y * x;
        }
        *o = (lanes[0] + lanes[2]) + (lanes[1] + lanes[3]) + tail;
    }
    out
}

/// Four rows at once, stored interleaved: `values[4 j + t]` is entry `j` of
/// row `t`; returns `[row_t . x]` over `x.len()` columns (`values` at least
/// `4 x.len()` long). Four accumulators per row (columns `j = c mod 4` in
/// accumulator `c`), each a vector register over the four rows.
#[inline(always)]
pub(crate) fn interleaved_dot4(values: &[f64], x: &[f64]) -> [f64; 4] {
    let len = x.len();
    let values = &values[..4 * len];
    let mut acc = [[0.0f64; 4]; 4];
    let mut cols = values.chunks_exact(16);
    let mut xs = x.chunks_exact(4);
    for (v, xx) in (&mut cols).zip(&mut xs) {
        for (c, a) in acc.iter_mut().enumerate() {
            let xc = xx[c];
            for t in 0..4 {
                a[t] += v[4 * c + t] * xc;
            }
        }
    }
    for (v, &xc) in cols.remainder().chunks_exact(4).zip(xs.remainder()) {
        for t in 0..4 {
            acc[0][t] += v[t] * xc;
        }
    }
    [
        (acc[0][0] + acc[1][0]) + (acc[2][0] + acc[3][0]),
        (acc[0][1] + acc[1][1]) + (acc[2][1] + acc[3][1]),
        (acc[0][2] + acc[1][2]) + (acc[2][2] + acc[3][2]),
        (acc[0][3] + acc[1][3]) + (acc[2][3] + acc[3][3]),
    ]
}

/// `y += alpha x` over the common length.
#[inline(always)]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// `y += a[0] x0 + a[1] x1 + a[2] x2 + a[3] x3` over the common length (one
/// pass over `y` for four columns).
#[inline(always)]
pub(crate) fn axpy4(a: [f64; 4], x: [&[f64]; 4], y: &mut [f64]) {
    let len = y.len().min(x.iter().map(|c| c.len()).min().unwrap_or(0));
    let (x0, x1, x2, x3) = (&x[0][..len], &x[1][..len], &x[2][..len], &x[3][..len]);
    for (i, yi) in y[..len].iter_mut().enumerate() {
        *yi += (a[0] * x0[i] + a[1] * x1[i]) + (a[2] * x2[i] + a[3] * x3[i]);
    }
}

/// `y = sum_j coef(j) * column j` of a column-major matrix with `rows` rows
/// and `coef.len()` columns (overwrites `y`, length `rows`); rows
/// `lens[j]..rows` of column `j` are zero and not read (adding their zero
/// products would not change `y`).
#[inline(always)]
pub(crate) fn gemv_columns(data: &[f64], rows: usize, lens: &[usize], coef: &[f64], y: &mut [f64]) {
    y[..rows].fill(0.0);
    let cols = coef.len();
    let mut j = 0;
    while j + 4 <= cols {
        let len = lens[j..j + 4]
            .iter()
            .copied()
            .max()
            .unwrap_or(rows)
            .min(rows);
        let c = |k: usize| &data[(j + k) * rows..(j + k) * rows + len];
        axpy4(
            [coef[j], coef[j + 1], coef[j + 2], coef[j + 3]],
            [c(0), c(1), c(2), c(3)],
            &mut y[..len],
        );
        j += 4;
    }
    while j < cols {
        let len = lens[j].min(rows);
        axpy(coef[j], &data[j * rows..j * rows + len], &mut y[..len]);
        j += 1;
    }
}

/// A plane rotation `[c s; -s c]` mapping `(a, b)` to `(r, 0)`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Givens {
    pub(crate) c: f64,
    pub(crate) s: f64,
}

impl Givens {
    /// The rotation zeroing `b` against `a`, and `r = hypot(a, b) >= 0`.
    ///
    /// `sqrt(a^2 + b^2)` where the squares can neither overflow nor lose
    /// precision to underflow (the common case; a libm `hypot` call costs
    /// several times more), `f64::hypot` otherwise.
    #[inline(always)]
    pub(crate) fn new(a: f64, b: f64) -> (Self, f64) {
        let big = a.abs().max(b.abs());
        let r = if big > 1e-150 && big < 1e150 {
            (a * a + b * b).sqrt()
        } else {
            a.hypot(b)
        };
        if r == 0.0 {
            (Self { c: 1.0, s: 0.0 }, 0.0)
        } else {
            (Self { c: a / r, s: b / r }, r)
        }
    }

    /// Apply to a pair of values.
    #[inline(always)]
    pub(crate) fn apply(self, a: f64, b: f64) -> (f64, f64) {
        (self.c * a + self.s * b, -self.s * a + self.c * b)
    }

    /// Apply to two vectors element-wise: `x <- c x + s y`, `y <- -s x + c y`.
    #[inline(always)]
    pub(crate) fn apply_slices(self, x: &mut [f64], y: &mut [f64]) {
        let (c, s) = (self.c, self.s);
        for (xi, yi) in x.iter_mut().zip(y.iter_mut()) {
            let (a, b) = (*xi, *yi);
            *xi = c * a + s * b;
            *yi = -s * a + c * b;
        }
    }
}

/// Rotate columns `a < b` of a column-major matrix with `rows` rows, over
/// their first `len` rows only (the caller knows the rest are zero in both).
#[inline(always)]
pub(crate) fn rotate_columns(
    data: &mut [f64],
    rows: usize,
    a: usize,
    b: usize,
    len: usize,
    g: Givens,
) {
    debug_assert!(a < b && len <= rows);
    let (left, right) = data.split_at_mut(b * rows);
    g.apply_slices(&mut left[a * rows..a * rows + len], &mut right[..len]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_matches_naive_sum_for_all_tail_lengths() {
        for len in 0..11 {
            let a: Vec<f64> = (0..len).map(|i| 1.0 + i as f64).collect();
            let b: Vec<f64> = (0..len).map(|i| 2.0 - 0.5 * i as f64).collect();
            let naive: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((dot(&a, &b) - naive).abs() < 1e-12, "len {len}");
        }
    }

    #[test]
    fn four_column_and_interleaved_dots_match_naive_sums() {
        // every remainder of the four-entry and four-column chunks
        for len in 0..19 {
            let a: Vec<f64> = (0..len).map(|i| 1.0 + i as f64).collect();
            let cols: Vec<Vec<f64>> = (0..4)
                .map(|t| {
                    (0..len + 2)
                        .map(|i| 0.5 * t as f64 - 0.25 * i as f64)
                        .collect()
                })
                .collect();
            let naive = |t: usize| -> f64 { (0..len).map(|i| a[i] * cols[t][i]).sum() };
            let d = dot4(&a, [&cols[0], &cols[1], &cols[2], &cols[3]]);
            let mut inter = vec![0.0; 4 * len];
            for j in 0..len {
                for t in 0..4 {
                    inter[4 * j + t] = cols[t][j];
                }
            }
            let e = interleaved_dot4(&inter, &a);
            for t in 0..4 {
                assert!((d[t] - naive(t)).abs() < 1e-12, "dot4 len {len} col {t}");
                assert!(
                    (e[t] - naive(t)).abs() < 1e-12,
                    "interleaved len {len} row {t}"
                );
            }
        }
    }

    #[test]
    fn gemv_columns_matches_naive_product() {
        for cols in 0..10 {
            let rows = 3;
            let data: Vec<f64> = (0..rows * cols).map(|i| 0.5 + i as f64).collect();
            let coef: Vec<f64> = (0..cols).map(|j| 1.0 - 0.25 * j as f64).collect();
            let mut y = vec![7.0; rows];
            gemv_columns(&data, rows, &vec![rows; cols], &coef, &mut y);
            for (i, yi) in y.iter().enumerate() {
                let naive: f64 = (0..cols).map(|j| data[j * rows + i] * coef[j]).sum();
                assert!((yi - naive).abs() < 1e-12, "cols {cols} row {i}");
            }
            // row extents: column j is zero beyond lens[j]; the result is the
            // same bit for bit
            let lens: Vec<usize> = (0..cols).map(|j| (j % 4).min(rows)).collect();
            let mut tri = data.clone();
            for j in 0..cols {
                tri[j * rows + lens[j]..(j + 1) * rows].fill(0.0);
            }
            let (mut full, mut short) = (vec![0.0; rows], vec![7.0; rows]);
            gemv_columns(&tri, rows, &vec![rows; cols], &coef, &mut full);
            gemv_columns(&tri, rows, &lens, &coef, &mut short);
            assert_eq!(full, short, "cols {cols}");
        }
    }

    #[test]
    fn givens_zeroes_second_entry_and_keeps_norm() {
        let (g, r) = Givens::new(3.0, -4.0);
        assert!((r - 5.0).abs() < 1e-15);
        let (a, b) = g.apply(3.0, -4.0);
        assert!((a - 5.0).abs() < 1e-15 && b.abs() < 1e-15);
        let (g, r) = Givens::new(0.0, 0.0);
        assert_eq!((g.c, g.s, r), (1.0, 0.0, 0.0));
    }

    #[test]
    fn rotate_columns_is_orthogonal() {
        // 2x3 column-major; rotate columns 1 and 2.
        let mut m = vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let (g, _) = Givens::new(0.6, 0.8);
        rotate_columns(&mut m, 2, 1, 2, 2, g);
        assert_eq!(&m[..2], &[1.0, 2.0]);
        // column norms squared sum per row preserved: 3^2+5^2 = 34
        assert!((m[2] * m[2] + m[4] * m[4] - 34.0).abs() < 1e-12);
        assert!((m[2] - (0.6 * 3.0 + 0.8 * 5.0)).abs() < 1e-12);
        assert!((m[4] - (-0.8 * 3.0 + 0.6 * 5.0)).abs() < 1e-12);
        // leading rows only, non-adjacent columns
        let mut m = vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        rotate_columns(&mut m, 2, 0, 2, 1, g);
        assert_eq!((m[1], m[3], m[5]), (2.0, 4.0, 6.0));
        assert!((m[0] - (0.6 * 1.0 + 0.8 * 5.0)).abs() < 1e-12);
        assert!((m[4] - (-0.8 * 1.0 + 0.6 * 5.0)).abs() < 1e-12);
        let mut v = vec![1.0, 2.0];
        axpy(2.0, &[1.0, -1.0], &mut v);
        assert_eq!(v, vec![3.0, 0.0]);
    }
}
