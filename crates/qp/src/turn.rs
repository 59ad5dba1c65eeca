//! Rows that turn with an angle per row: on its first `columns` columns,
//! `C[r, j] = cos[r] A[r, j] + sin[r] B[r, j]` with fixed bases `A`, `B`
//! (e.g. the MPC's rows rotated by the planned yaw of their sample). The
//! caller writes `C` with [`RowTurn::apply`]; a solver given the same
//! [`RowTurn`] ([`QpSolver::update_turned_rows`](crate::QpSolver::update_turned_rows))
//! may then compute its own copy of the rows from the bases with the same
//! arithmetic (bit for bit the entries of `C`) instead of reading `C` again.

use std::sync::atomic::{AtomicU64, Ordering};

use faer::Mat;

/// Identities of the [`RowTurn`]s made (a solver keeps the one its bases
/// were gathered from).
static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// The fixed bases of turning rows and this cycle's angle per row (see the
/// module documentation).
#[derive(Clone, Debug)]
pub struct RowTurn {
    id: u64,
    m: usize,
    columns: usize,
    /// `A`, `B` column-major (`m` rows, `columns` columns).
    a: Vec<f64>,
    b: Vec<f64>,
    /// Per column, the first row whose bases may be nonzero (the rows above
    /// it are zero in `A` and `B`, and `apply` leaves them as they are).
    first: Vec<usize>,
    cos: Vec<f64>,
    sin: Vec<f64>,
    avx2: bool,
}

impl RowTurn {
    /// Bases of `m` rows on `columns` columns: `base(r, j) = (A[r, j],
    /// B[r, j])`, zero for `r < first[j]` (`first` has `columns` entries);
    /// every angle 0 (`cos = 1`, `sin = 0`).
    pub fn new(
        m: usize,
        columns: usize,
        first: Vec<usize>,
        base: impl Fn(usize, usize) -> (f64, f64),
    ) -> Self {
        let mut a = vec![0.0; m * columns];
        let mut b = vec![0.0; m * columns];
        let first: Vec<usize> = (0..columns)
            .map(|j| first.get(j).copied().unwrap_or(0).min(m))
            .collect();
        for j in 0..columns {
            for r in first[j]..m {
                let (x, y) = base(r, j);
                a[j * m + r] = x;
                b[j * m + r] = y;
            }
        }
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        Self {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            m,
            columns,
            a,
            b,
            first,
            cos: vec![1.0; m],
            sin: vec![0.0; m],
            avx2,
        }
    }

    /// A number no other `RowTurn` of this process has (clones share it:
    /// same bases).
    pub fn id(&self) -> u64 {
        self.id
    }

    /// The number of rows.
    pub fn rows(&self) -> usize {
        self.m
    }

    /// The number of turned columns (the first ones of `C`).
    pub fn columns(&self) -> usize {
        self.columns
    }

    /// Set row `r`'s angle by its cosine and sine (`r < rows()`).
    pub fn set_angle(&mut self, r: usize, cos: f64, sin: f64) {
        self.cos[r] = cos;
        self.sin[r] = sin;
    }

    /// Every row's cosine and sine, to set them all in one pass.
    pub fn angles_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.cos, &mut self.sin)
    }

    /// Row `r`'s cosine and sine.
    pub fn angle(&self, r: usize) -> (f64, f64) {
        (self.cos[r], self.sin[r])
    }

    /// `A` and `B` whole (column-major, `rows()` rows).
    pub(crate) fn flat_bases(&self) -> (&[f64], &[f64]) {
        (&self.a, &self.b)
    }

    /// Whether no row is turned (every sine zero, as at construction).
    pub fn unturned(&self) -> bool {
        self.sin.iter().all(|&s| s == 0.0)
    }

    /// Column `j` of `A` and of `B`.
    pub fn bases(&self, j: usize) -> (&[f64], &[f64]) {
        let m = self.m;
        (&self.a[j * m..(j + 1) * m], &self.b[j * m..(j + 1) * m])
    }

    /// Whether the AVX2 kernels are used (bit-identical to the baseline's:
    /// the same multiplications and additions, element by element).
    pub(crate) fn avx2(&self) -> bool {
        self.avx2
    }

    /// Write the turned columns of `c` (at least `rows()` rows and
    /// `columns()` columns) for the current angles, from each column's first
    /// row on. Returns whether an entry turned zero or nonzero (a changed
    /// nonzero pattern). Allocates nothing.
    pub fn apply(&self, c: &mut Mat<f64>) -> bool {
        let m = self.m;
        let mut moved = 0u64;
        for j in 0..self.columns.min(c.ncols()) {
            let lo = self.first[j];
            let col = &mut c.col_as_slice_mut(j)[lo..m];
            let (a, b) = (
                &self.a[j * m + lo..(j + 1) * m],
                &self.b[j * m + lo..(j + 1) * m],
            );
            let (cos, sin) = (&self.cos[lo..], &self.sin[lo..]);
            moved |= turn_column(self.avx2, col, cos, sin, a, b);
        }
        moved != 0
    }
}

/// `dst[i] = cos[i] a[i] + sin[i] b[i]`; nonzero when an entry turned zero
/// or nonzero.
fn turn_column(avx2: bool, dst: &mut [f64], cos: &[f64], sin: &[f64], a: &[f64], b: &[f64]) -> u64 {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: `avx2` is only true after `is_x86_feature_detected!("avx2")`.
        return unsafe { turn_column_avx2(dst, cos, sin, a, b) };
    }
    let _ = avx2;
    turn_column_body(dst, cos, sin, a, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn turn_column_avx2(dst: &mut [f64], cos: &[f64], sin: &[f64], a: &[f64], b: &[f64]) -> u64 {
    turn_column_body(dst, cos, sin, a, b)
}

#[inline(always)]
fn turn_column_body(dst: &mut [f64], cos: &[f64], sin: &[f64], a: &[f64], b: &[f64]) -> u64 {
    let len = dst.len();
    let (cos, sin, a, b) = (&cos[..len], &sin[..len], &a[..len], &b[..len]);
    let mut moved = 0u64;
    for i in 0..len {
        let v = cos[i] * a[i] + sin[i] * b[i];
        // zero of either sign (a float compare: it vectorizes)
        moved |= u64::from((dst[i] == 0.0) != (v == 0.0));
        dst[i] = v;
    }
    moved
}

/// `dst[i] = c a[i] + s b[i]` (one row's packed entries).
#[inline(always)]
pub(crate) fn turn_span_body(dst: &mut [f64], c: f64, s: f64, a: &[f64], b: &[f64]) {
    let len = dst.len();
    let (a, b) = (&a[..len], &b[..len]);
    for i in 0..len {
        dst[i] = c * a[i] + s * b[i];
    }
}

/// `dst[i] = c[i % 4] a[i] + s[i % 4] b[i]` (a block's interleaved
/// entries, four rows a column; `dst.len()` a multiple of 4).
pub(crate) fn turn_lanes(
    avx2: bool,
    dst: &mut [f64],
    c: [f64; 4],
    s: [f64; 4],
    a: &[f64],
    b: &[f64],
) {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: as in `turn_column`.
        return unsafe { turn_lanes_avx2(dst, c, s, a, b) };
    }
    let _ = avx2;
    turn_lanes_body(dst, c, s, a, b);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn turn_lanes_avx2(dst: &mut [f64], c: [f64; 4], s: [f64; 4], a: &[f64], b: &[f64]) {
    turn_lanes_body(dst, c, s, a, b);
}

#[inline(always)]
fn turn_lanes_body(dst: &mut [f64], c: [f64; 4], s: [f64; 4], a: &[f64], b: &[f64]) {
    let len = dst.len();
    let (a, b) = (&a[..len], &b[..len]);
    for ((d, a), b) in dst
        .chunks_exact_mut(4)
        .zip(a.chunks_exact(4))
        .zip(b.chunks_exact(4))
    {
        for t in 0..4 {
            d[t] = c[t] * a[t] + s[t] * b[t];
        }
    }
}
