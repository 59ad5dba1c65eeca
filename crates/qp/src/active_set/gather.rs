//! New values of the general rows over their kept runs, gathered column by
//! column: for each (source) column, the packed positions of its entries in
//! the runs and the source rows they come from. A column-major `C` is read
//! one column at a time (contiguous), each entry written once into the
//! packed rows and once into its block's interleaved lane (the layout of
//! `find_blocks`); the map is built on the first reload after the runs were
//! found, into buffers sized with the rows (no allocation on a reload).

use super::ActiveSetSolver;
use super::kernels::dot;

/// No twin row (see [`GatherMap`]).
pub(super) const NO_TWIN: u32 = u32::MAX;

/// The column-ordered map of the packed entries (see the module
/// documentation).
#[derive(Clone, Debug, Default)]
pub(super) struct GatherMap {
    /// Whether the map belongs to the current runs (and row sources).
    pub(super) valid: bool,
    /// Per column `j`, its entries at `start[j]..twin_start[j]` (rows
    /// without a twin) and `twin_start[j]..start[j + 1]` (with one).
    pub(super) start: Vec<u32>,
    pub(super) twin_start: Vec<u32>,
    /// Per entry: its position in `packed`, its source row.
    pub(super) entries: Vec<(u32, u32)>,
    /// Per entry: its position in `interleaved` (its row's block's lane), or
    /// the last slot of `interleaved` (never read) for a row in no block.
    lanes: Vec<u32>,
    /// Per entry with a twin (from `twin_start[j]` on, in entry order): the
    /// twin's source row, whose entry must be the exact negative.
    pub(super) twins: Vec<u32>,
    /// Scratch of the build: per column, the next free entry of each part.
    cursor: Vec<u32>,
    twin_cursor: Vec<u32>,
}

impl ActiveSetSolver {
    /// Size the map's buffers for `n`, `m` (allocates only when the sizes
    /// change, i.e. in `prepare`).
    pub(super) fn size_gather_buffers(&mut self) {
        let (n, m) = (self.n, self.m);
        self.return_wide_bases();
        self.turned.invalidate();
        let g = &mut self.gather;
        g.valid = false;
        if g.start.len() != n + 1 {
            g.start = vec![0; n + 1];
            g.twin_start = vec![0; n + 1];
            g.cursor = vec![0; n];
            g.twin_cursor = vec![0; n];
        }
        if g.entries.len() != m * n {
            g.entries = vec![(0, 0); m * n];
            g.lanes = vec![0; m * n];
            g.twins = vec![0; m * n];
        }
    }

    /// Build the map for the current runs: `source(i)` is row `i`'s source
    /// row and its twin's ([`NO_TWIN`] for none).
    fn build_gather(&mut self, source: &impl Fn(usize) -> (u32, u32)) {
        let (n, m) = (self.n, self.m);
        let g = &mut self.gather;
        // count per column, without and with a twin
        g.cursor.fill(0);
        g.twin_cursor.fill(0);
        for i in 0..m {
            let counts = if source(i).1 == NO_TWIN {
                &mut g.cursor
            } else {
                &mut g.twin_cursor
            };
            let runs = self.segment_start[i] as usize..self.segment_start[i + 1] as usize;
            for run in &self.segments[runs] {
                for c in &mut counts[run.start as usize..run.end as usize] {
                    *c += 1;
                }
            }
        }
        // each column's plain part, then its twinned part
        let mut at = 0u32;
        for j in 0..n {
            let (plain, twinned) = (g.cursor[j], g.twin_cursor[j]);
            g.start[j] = at;
            g.twin_start[j] = at + plain;
            g.cursor[j] = at;
            g.twin_cursor[j] = at + plain;
            at += plain + twinned;
        }
        g.start[n] = at;
        let unused = (self.interleaved.len() - 1) as u32;
        for i in 0..m {
            let (row, twin) = source(i);
            let cursors = if twin == NO_TWIN {
                &mut g.cursor
            } else {
                &mut g.twin_cursor
            };
            // the row's lane in its block's interleaved entries (the
            // layout of `find_blocks`)
            let block = self.blocks[self.block_of_row[i] as usize];
            let lane = i - block.first as usize;
            let mut inter = (block.count >= 2).then_some(block.offset as usize);
            let runs = self.segment_start[i] as usize..self.segment_start[i + 1] as usize;
            for run in &self.segments[runs] {
                let o = run.offset as usize;
                for (t, j) in (run.start as usize..run.end as usize).enumerate() {
                    let e = cursors[j] as usize;
                    g.entries[e] = ((o + t) as u32, row);
                    g.lanes[e] = inter.map_or(unused, |b| (b + 4 * t + lane) as u32);
                    g.twins[e] = twin;
                    cursors[j] += 1;
                }
                inter = inter.map(|b| b + 4 * (run.end - run.start) as usize);
            }
        }
        g.valid = true;
    }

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
        if !self.gather.valid {
            self.build_gather(&source);
        }
        let g = &self.gather;
        let (packed, interleaved) = (&mut self.packed, &mut self.interleaved);
        let mut paired = true;
        for j in 0..self.n {
            let src = column(j);
            let (s, mid, e) = (
                g.start[j] as usize,
                g.twin_start[j] as usize,
                g.start[j + 1] as usize,
            );
            for (&(dst, row), &lane) in g.entries[s..mid].iter().zip(&g.lanes[s..mid]) {
                let v = src[row as usize];
                packed[dst as usize] = v;
                interleaved[lane as usize] = v;
            }
            let twinned = g.entries[mid..e].iter().zip(&g.lanes[mid..e]);
            for ((&(dst, row), &lane), &twin) in twinned.zip(&g.twins[mid..e]) {
                let v = src[row as usize];
                paired &= src[twin as usize] == -v;
                packed[dst as usize] = v;
                interleaved[lane as usize] = v;
            }
        }
        // the slot of the rows in no block back to its zero
        if let Some(last) = self.interleaved.last_mut() {
            *last = 0.0;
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
    pub(super) fn row_norm(&mut self, i: usize) -> bool {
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
