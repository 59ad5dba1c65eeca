//! New values of the general rows over their kept runs, gathered block by
//! block (the blocks of `find_blocks`: up to four consecutive rows with the
//! same runs): for each column of a run, the column of `C` is looked up once
//! and each of the block's rows reads its entry there, written once into its
//! packed run and once into its lane of the block's interleaved entries. No
//! map: the runs, blocks and row sources say where each entry goes.

use super::ActiveSetSolver;
use super::kernels::dot;

/// No twin row (see [`reload_by_columns`](ActiveSetSolver::reload_by_columns)).
pub(super) const NO_TWIN: u32 = u32::MAX;

impl ActiveSetSolver {
    /// New values of the rows over their kept runs (the nonzero pattern is
    /// that of the last load), their norms and the blocks' entries: the row
    /// data a full [`load_constraints`](Self::load_constraints) would give,
    /// without finding the masks and runs again. Entry `C[i, j]` is
    /// `column(j)[row]` with `(row, twin) = source(i)`. Returns
    /// `(loaded, paired)`: `loaded` is `false` when an entry is not finite
    /// (the row data is then unusable), `paired` whether each twin's entry
    /// is the exact negative of its row's (over the runs).
    pub(super) fn reload_by_columns<'c>(
        &mut self,
        column: impl Fn(usize) -> &'c [f64],
        source: impl Fn(usize) -> (u32, u32),
    ) -> (bool, bool) {
        self.scan_valid = false;
        let mut paired = true;
        for b in 0..self.n_blocks {
            let block = self.blocks[b];
            let (first, count) = (block.first as usize, block.count as usize);
            let mut rows = [(0usize, NO_TWIN); 4];
            for (l, r) in rows.iter_mut().enumerate().take(count) {
                let (row, twin) = source(first + l);
                *r = (row as usize, twin);
            }
            let rows = &rows[..count];
            let twinned = rows.iter().any(|&(_, twin)| twin != NO_TWIN);
            let runs = self.segment_start[first] as usize..self.segment_start[first + 1] as usize;
            let mut inter = block.offset as usize;
            for (r, run) in runs.enumerate() {
                let (s, e) = (
                    self.segments[run].start as usize,
                    self.segments[run].end as usize,
                );
                let mut offsets = [0usize; 4];
                for (l, o) in offsets.iter_mut().enumerate().take(count) {
                    *o = self.segments[self.segment_start[first + l] as usize + r].offset as usize;
                }
                let lanes = BlockRun {
                    rows,
                    offsets: &offsets[..count],
                    inter: (count >= 2).then_some(inter),
                };
                paired &= lanes.gather(
                    s..e,
                    &column,
                    twinned,
                    &mut self.packed,
                    &mut self.interleaved,
                );
                if count >= 2 {
                    inter += 4 * (e - s);
                }
            }
        }
        for i in 0..self.m {
            if !self.row_norm(i) {
                return (false, paired);
            }
        }
        (true, paired)
    }

    /// Row `i`'s inverse norm from its packed entries (the sum
    /// [`pack_row`](Self::pack_row) forms); `false` when an entry is not
    /// finite.
    #[inline]
    fn row_norm(&mut self, i: usize) -> bool {
        let runs = self.segment_start[i] as usize..self.segment_start[i + 1] as usize;
        let mut sq = 0.0;
        for run in &self.segments[runs.clone()] {
            let o = run.offset as usize;
            let row = &self.packed[o..o + (run.end - run.start) as usize];
            sq += dot(row, row);
        }
        if !sq.is_finite() {
            let all_finite = self.segments[runs].iter().all(|run| {
                let o = run.offset as usize;
                self.packed[o..o + (run.end - run.start) as usize]
                    .iter()
                    .all(|v| v.is_finite())
            });
            if !all_finite {
                return false;
            }
        }
        let norm = sq.sqrt();
        self.inv_norm[self.n + i] = if norm > 0.0 { 1.0 / norm } else { 1.0 };
        true
    }
}

/// One run of a block: its rows' sources `(row, twin)`, their packed runs'
/// offsets, the block's interleaved entries of the run (`None` for a block
/// of one row).
struct BlockRun<'a> {
    rows: &'a [(usize, u32)],
    offsets: &'a [usize],
    inter: Option<usize>,
}

impl BlockRun<'_> {
    /// Copy columns `cols` of the rows into `packed` and their lanes of
    /// `interleaved`; `false` when a twin's entry is not the exact negative
    /// of its row's (checked only when `twinned`).
    #[inline(always)]
    fn gather<'c>(
        &self,
        cols: std::ops::Range<usize>,
        column: &impl Fn(usize) -> &'c [f64],
        twinned: bool,
        packed: &mut [f64],
        interleaved: &mut [f64],
    ) -> bool {
        let mut paired = true;
        for (t, j) in cols.enumerate() {
            let src = column(j);
            for (l, (&(row, twin), &o)) in self.rows.iter().zip(self.offsets).enumerate() {
                let v = src[row];
                if twinned && twin != NO_TWIN {
                    paired &= src[twin as usize] == -v;
                }
                packed[o + t] = v;
                if let Some(b) = self.inter {
                    interleaved[b + 4 * t + l] = v;
                }
            }
        }
        paired
    }
}
