//! The general rows as the solver stores them: nonzero masks, runs of
//! nonzero entries packed row after row, blocks of up to four rows with the
//! same runs (interleaved for `C x`), the row norms and their products.

use super::ActiveSetSolver;
use super::kernels::{dot, interleaved_dot4};
use crate::qp::DenseQp;

/// A run of (mostly) nonzero entries of a general row: columns
/// `start..end`, values at `packed[offset..offset + end - start]`.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Run {
    pub(super) start: u32,
    pub(super) end: u32,
    pub(super) offset: u32,
}

/// Up to four consecutive general rows with the same nonzero runs
/// (`first..first + count`), their entries interleaved four to a column at
/// `interleaved[offset..]` (run after run; unused lanes zero), so that `C x`
/// reads `x` once for the block with eight independent sums in flight.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Block {
    pub(super) first: u32,
    pub(super) count: u32,
    pub(super) offset: u32,
}

/// The first bit `>= from` set in a bit set of `words` words of 64 bits
/// (`word(w)` is word `w`, bit `i % 64` of word `i / 64` stands for `i`);
/// `usize::MAX` if none.
#[inline(always)]
pub(super) fn first_set_bit(words: usize, word: impl Fn(usize) -> u64, from: usize) -> usize {
    let mut w = from / 64;
    if w >= words {
        return usize::MAX;
    }
    let mut bits = word(w) & (!0u64 << (from % 64));
    loop {
        if bits != 0 {
            return w * 64 + bits.trailing_zeros() as usize;
        }
        w += 1;
        if w >= words {
            return usize::MAX;
        }
        bits = word(w);
    }
}

impl ActiveSetSolver {
    /// `a_k' v`.
    #[inline(always)]
    pub(super) fn row_dot(&self, k: usize, v: &[f64]) -> f64 {
        let n = self.n;
        if k < n {
            v[k]
        } else {
            self.general_dot(k - n, v)
        }
    }

    /// `c_i' v` for general row `i`, over its nonzero runs.
    #[inline(always)]
    pub(super) fn general_dot(&self, i: usize, v: &[f64]) -> f64 {
        let runs =
            &self.segments[self.segment_start[i] as usize..self.segment_start[i + 1] as usize];
        let mut sum = 0.0;
        for run in runs {
            let (s, e, o) = (run.start as usize, run.end as usize, run.offset as usize);
            sum += dot(&self.packed[o..o + e - s], &v[s..e]);
        }
        sum
    }

    /// `cx` of a block of two to four rows.
    #[inline(always)]
    pub(super) fn block_dot(&mut self, b: Block) {
        let first = b.first as usize;
        let runs = &self.segments
            [self.segment_start[first] as usize..self.segment_start[first + 1] as usize];
        let mut acc = [0.0; 4];
        let mut offset = b.offset as usize;
        for run in runs {
            let (s, e) = (run.start as usize, run.end as usize);
            let len = e - s;
            let r = interleaved_dot4(&self.interleaved[offset..offset + 4 * len], &self.x[s..e]);
            for t in 0..4 {
                acc[t] += r[t];
            }
            offset += 4 * len;
        }
        let count = b.count as usize;
        self.cx[first..first + count].copy_from_slice(&acc[..count]);
    }
}

impl ActiveSetSolver {
    /// At most this many nonzero runs are kept per row (more are merged), so
    /// the run buffer has a fixed size `m * MAX_RUNS` and
    /// `update_constraints` never allocates.
    pub(super) const MAX_RUNS: usize = 8;
    /// Runs separated by fewer zeros than this are merged (a short loop over
    /// zeros is cheaper than another run).
    pub(super) const RUN_GAP: usize = 4;

    /// Size the row buffers for `n`, `m` (allocates only when the sizes
    /// change, i.e. in `prepare`).
    pub(super) fn size_row_buffers(&mut self) {
        let (n, m) = (self.n, self.m);
        let words = n.div_ceil(64);
        fn size<T: Clone + Default>(v: &mut Vec<T>, len: usize) {
            if v.len() != len {
                v.clear();
                v.resize(len, T::default());
            }
        }
        size(&mut self.masks, m * words);
        size(&mut self.segments, m * Self::MAX_RUNS);
        size(&mut self.segment_start, m + 1);
        size(&mut self.packed, m * n);
        size(&mut self.blocks, m);
        // (one more: the gather's slot for the entries of rows in no block)
        size(&mut self.interleaved, 2 * m * n + 1);
        size(&mut self.row_path, m);
        size(&mut self.open_rows, m.div_ceil(64));
        size(&mut self.block_of_row, m);
        self.size_gather_buffers();
    }

    /// Find the rows' nonzero masks of `C` (column-major, as faer stores
    /// it): bit `j % 64` of `masks[(j / 64) m + i]` is set when
    /// `C[i, j] != 0` (NaN included). One pass over the rows per eight
    /// columns (a compare per entry, no branches, one mask update per row
    /// and group); `C` itself is not copied (the runs are packed from it).
    pub(super) fn mask_rows(&mut self, qp: &DenseQp) {
        let (n, m) = (self.n, self.m);
        if m == 0 {
            return;
        }
        let c = &qp.constraints;
        self.masks.fill(0);
        let mut j = 0;
        while j < n {
            // groups of eight start at multiples of 8: one mask word each
            let word = j / 64;
            let shift = j % 64;
            let mask = &mut self.masks[word * m..(word + 1) * m];
            let width = (n - j).min(8);
            if width == 8 {
                let col = |t: usize| &c.col_as_slice(j + t)[..m];
                let (c0, c1, c2, c3) = (col(0), col(1), col(2), col(3));
                let (c4, c5, c6, c7) = (col(4), col(5), col(6), col(7));
                for (i, mk) in mask.iter_mut().enumerate() {
                    let bits = (c0[i] != 0.0) as u64
                        | ((c1[i] != 0.0) as u64) << 1
                        | ((c2[i] != 0.0) as u64) << 2
                        | ((c3[i] != 0.0) as u64) << 3
                        | ((c4[i] != 0.0) as u64) << 4
                        | ((c5[i] != 0.0) as u64) << 5
                        | ((c6[i] != 0.0) as u64) << 6
                        | ((c7[i] != 0.0) as u64) << 7;
                    *mk |= bits << shift;
                }
            } else {
                for t in 0..width {
                    let column = &c.col_as_slice(j + t)[..m];
                    let bit = 1u64 << (shift + t);
                    for (mk, &v) in mask.iter_mut().zip(column) {
                        *mk |= if v != 0.0 { bit } else { 0 };
                    }
                }
            }
            j += width;
        }
    }

    /// First column `>= from` whose bit in row `i`'s mask is `one` (`n` if
    /// none).
    #[inline]
    pub(super) fn next_bit(&self, i: usize, from: usize, one: bool) -> usize {
        let (n, m) = (self.n, self.m);
        let word = |w: usize| {
            let bits = self.masks[w * m + i];
            if one { bits } else { !bits }
        };
        first_set_bit(n.div_ceil(64), word, from).min(n)
    }

    /// The nonzero runs of every row (from the masks) into `segments`, their
    /// entries packed into `packed`, the row norms; then the blocks. Works on
    /// runs, not entries, except for the gather of the nonzero entries.
    ///
    /// Returns `false` when an entry is not finite.
    pub(super) fn find_segments(&mut self, qp: &DenseQp) -> bool {
        let (n, m) = (self.n, self.m);
        let mut n_runs = 0usize;
        let mut n_packed = 0usize;
        self.segment_start[0] = 0;
        for i in 0..m {
            let first = n_runs;
            let first_packed = n_packed;
            let mut j = self.next_bit(i, 0, true);
            while j < n {
                let start = j;
                let end = self.next_bit(i, start, false);
                let count = n_runs - first;
                if count > 0
                    && (start - (self.segments[n_runs - 1].end as usize) < Self::RUN_GAP
                        || count == Self::MAX_RUNS)
                {
                    self.segments[n_runs - 1].end = end as u32;
                } else {
                    self.segments[n_runs] = Run {
                        start: start as u32,
                        end: end as u32,
                        offset: 0,
                    };
                    n_runs += 1;
                }
                j = self.next_bit(i, end, true);
            }
            self.segment_start[i + 1] = n_runs as u32;
            let c = &qp.constraints;
            match self.pack_row(i, first_packed, |col| c.col_as_slice(col)[i]) {
                Some(end) => n_packed = end,
                None => return false,
            }
        }
        self.find_blocks();
        true
    }

    /// Gather row `i`'s entries over its runs (`entry(col)` is `C[i, col]`)
    /// into `packed` from offset `first_packed` on, setting the runs'
    /// offsets, and its inverse norm. Returns the end of its entries in
    /// `packed`, `None` when an entry is not finite.
    #[inline]
    fn pack_row(
        &mut self,
        i: usize,
        first_packed: usize,
        mut entry: impl FnMut(usize) -> f64,
    ) -> Option<usize> {
        let runs = self.segment_start[i] as usize..self.segment_start[i + 1] as usize;
        let mut n_packed = first_packed;
        let mut sq = 0.0;
        for run in &mut self.segments[runs] {
            let (s, e) = (run.start as usize, run.end as usize);
            run.offset = n_packed as u32;
            let dst = &mut self.packed[n_packed..n_packed + e - s];
            for (d, col) in dst.iter_mut().zip(s..e) {
                *d = entry(col);
            }
            sq += dot(dst, dst);
            n_packed += e - s;
        }
        if !sq.is_finite() {
            // an infinite or NaN entry (zeros are finite: only the
            // packed entries can be), or an overflowing square
            let row = &self.packed[first_packed..n_packed];
            if !row.iter().all(|v| v.is_finite()) {
                return None;
            }
        }
        let norm = sq.sqrt();
        self.inv_norm[self.n + i] = if norm > 0.0 { 1.0 / norm } else { 1.0 };
        Some(n_packed)
    }

    /// Group consecutive rows with identical runs, four at most, and
    /// interleave the entries of the groups of two or more (at most
    /// `2 m n` values: a group of `c >= 2` rows stores `4 / c` times its
    /// entries).
    pub(super) fn find_blocks(&mut self) {
        let m = self.m;
        let mut n_blocks = 0usize;
        let mut n_inter = 0usize;
        fn runs_of(s: &ActiveSetSolver, i: usize) -> &[Run] {
            &s.segments[s.segment_start[i] as usize..s.segment_start[i + 1] as usize]
        }
        let mut i = 0;
        while i < m {
            let mut count = 1;
            while count < 4 && i + count < m {
                let (a, b) = (runs_of(self, i), runs_of(self, i + count));
                let same = a.len() == b.len()
                    && a.iter()
                        .zip(b)
                        .all(|(x, y)| x.start == y.start && x.end == y.end);
                if !same {
                    break;
                }
                count += 1;
            }
            let offset = n_inter as u32;
            if count > 1 {
                let first_runs = self.segment_start[i] as usize..self.segment_start[i + 1] as usize;
                for (r, run) in first_runs.enumerate() {
                    let len = (self.segments[run].end - self.segments[run].start) as usize;
                    let dst = &mut self.interleaved[n_inter..n_inter + 4 * len];
                    // lane t: row i + t's packed entries of this run
                    for t in 0..4 {
                        if t < count {
                            let seg = self.segments[self.segment_start[i + t] as usize + r];
                            let o = seg.offset as usize;
                            for (d, &v) in
                                dst[t..].iter_mut().step_by(4).zip(&self.packed[o..o + len])
                            {
                                *d = v;
                            }
                        } else {
                            for d in dst[t..].iter_mut().step_by(4) {
                                *d = 0.0;
                            }
                        }
                    }
                    n_inter += 4 * len;
                }
            }
            self.blocks[n_blocks] = Block {
                first: i as u32,
                count: count as u32,
                offset,
            };
            self.block_of_row[i..i + count].fill(n_blocks as u32);
            n_blocks += 1;
            i += count;
        }
        self.n_blocks = n_blocks;
    }

    /// Copy `C` and its row norms (needs `j0`, `n`, `m` set); no allocation
    /// when the buffers already have the right sizes.
    ///
    /// `dual_norms`: also recompute the rows' `|J' a|` used to rank violated
    /// constraints (`O(m n^2)`); `update_constraints` keeps the previous ones,
    /// which only steer the choice of the next constraint, never the answer.
    ///
    /// Returns `false` (the row data is then unusable) when `C` has a
    /// non-finite entry.
    pub(super) fn load_constraints(&mut self, qp: &DenseQp, dual_norms: bool) -> bool {
        let (n, m) = (self.n, self.m);
        // new rows: the next scan recomputes every product
        self.scan_valid = false;
        self.size_row_buffers();
        if self.inv_norm.len() != n + m {
            self.inv_norm.clear();
            self.inv_norm.resize(n + m, 1.0);
        }
        self.mask_rows(qp);
        if !self.find_segments(qp) {
            return false;
        }
        if !dual_norms && self.inv_dual_norm.len() == n + m {
            return true;
        }
        // |J' a_k| = sqrt(a_k' H^{-1} a_k): bounds from the rows of J, rows
        // from J' a (O(m n^2), once).
        self.inv_dual_norm.clear();
        self.inv_dual_norm.resize(n + m, 1.0);
        for k in 0..n {
            let mut sq = 0.0;
            for col in 0..n {
                let v = self.j0[col * n + k];
                sq += v * v;
            }
            if sq > 0.0 {
                self.inv_dual_norm[k] = 1.0 / sq.sqrt();
            }
        }
        for i in 0..m {
            let mut sq = 0.0;
            for col in 0..n {
                let v = self.general_dot(i, &self.j0[col * n..(col + 1) * n]);
                sq += v * v;
            }
            if sq > 0.0 {
                self.inv_dual_norm[n + i] = 1.0 / sq.sqrt();
            }
        }
        true
    }
}
