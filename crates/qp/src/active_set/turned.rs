//! Rows turned from fixed bases ([`RowTurn`]): the bases `A`, `B` gathered
//! once over the packed entries (row by row over the runs) and the blocks'
//! interleaved lanes, with each row's Gram terms; a turn then
//! writes each packed and interleaved entry as `cos A + sin B` (the same
//! operations as [`RowTurn::apply`] on `C`, so the same bits as a reload from
//! `C`) and each row's norm from its Gram terms, `cos^2 |a|^2 + 2 cos sin
//! a.b + sin^2 |b|^2` (the norm of the entries to rounding: it only scales
//! the ranking of violated rows).

use super::ActiveSetSolver;
use super::gather::NO_TWIN;
use super::kernels::{Isa, dot};
use crate::turn::{RowTurn, turn_lanes, turn_span_body};

/// The gathered bases (see the module documentation).
#[derive(Clone, Debug, Default)]
pub(super) struct TurnedBases {
    /// Whether they belong to the current runs, blocks and map, for the
    /// [`RowTurn`] of identity `id`.
    valid: bool,
    id: u64,
    /// `A` and `B` at the positions of `packed` and of `interleaved`.
    packed_a: Vec<f64>,
    packed_b: Vec<f64>,
    lanes_a: Vec<f64>,
    lanes_b: Vec<f64>,
    /// Per row, its entries' span in `packed`.
    spans: Vec<(u32, u32)>,
    /// Per row, `[|a|^2, a.b, |b|^2]` over its packed entries.
    gram: Vec<[f64; 3]>,
    /// Per row, this turn's cosine and sine.
    row_cos: Vec<f64>,
    row_sin: Vec<f64>,
}

impl TurnedBases {
    /// The runs or the map changed: gather again before the next turn.
    pub(super) fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Whether they are gathered, from `turn`.
    pub(super) fn is_valid_for(&self, turn: &RowTurn) -> bool {
        self.valid && self.id == turn.id()
    }

    /// The number of rows they are sized for.
    pub(super) fn span_count(&self) -> usize {
        self.spans.len()
    }

    /// Each row's angle from `turn` (row `i` is its row `source(i).0`, its
    /// twin `source(i).1`) when the bases are gathered from `turn`;
    /// `false` when they are not, or an angle is not finite or a twin's is
    /// not its row's.
    pub(super) fn set_angles(
        &mut self,
        turn: &RowTurn,
        source: &impl Fn(usize) -> (u32, u32),
    ) -> bool {
        let m = self.spans.len();
        self.is_valid_for(turn)
            && self.row_cos.len() == m
            && (0..m).all(|i| {
                let (row, twin) = source(i);
                let (c, s) = turn.angle(row as usize);
                (self.row_cos[i], self.row_sin[i]) = (c, s);
                c.is_finite()
                    && s.is_finite()
                    && (twin == NO_TWIN || turn.angle(twin as usize) == (c, s))
            })
    }
}

/// Resize `v` to `len` zeros (allocates only when the length changes).
fn zeroed(v: &mut Vec<f64>, len: usize) {
    if v.len() != len {
        v.clear();
        v.resize(len, 0.0);
    } else {
        v.fill(0.0);
    }
}

impl ActiveSetSolver {
    /// Size the bases' buffers for the current rows (at construction of a
    /// solver that will turn rows, so that the first gather does not
    /// allocate).
    pub(super) fn size_turned_buffers(&mut self) {
        self.return_wide_bases();
        let t = &mut self.turned;
        zeroed(&mut t.packed_a, self.packed.len());
        zeroed(&mut t.packed_b, self.packed.len());
        zeroed(&mut t.lanes_a, self.interleaved.len());
        zeroed(&mut t.lanes_b, self.interleaved.len());
        t.spans.resize(self.m, (0, 0));
        t.gram.resize(self.m, [0.0; 3]);
        t.row_cos.resize(self.m, 1.0);
        t.row_sin.resize(self.m, 0.0);
        t.valid = false;
    }

    /// Gather `turn`'s bases over the packed entries and lanes (the runs
    /// and blocks are those of the current rows): column `j` of the solver is `turn`'s column `col_index(j)`,
    /// row `i` its row `source(i).0`. Leaves the bases invalid when they do
    /// not cover the solver's columns, are not finite, or a twin's bases are
    /// not the exact negatives of its row's.
    pub(super) fn gather_bases(
        &mut self,
        turn: &RowTurn,
        col_index: &impl Fn(usize) -> usize,
        source: &impl Fn(usize) -> (u32, u32),
    ) {
        let (n, m) = (self.n, self.m);
        // (the tabulated layout's bases are not overwritten)
        self.return_wide_bases();
        self.turned.valid = false;
        let covered = (0..n).all(|j| col_index(j) < turn.columns())
            && (0..m).all(|i| {
                let (row, twin) = source(i);
                (row as usize) < turn.rows() && (twin == NO_TWIN || (twin as usize) < turn.rows())
            });
        if !covered {
            return;
        }
        if self.turned.packed_a.len() != self.packed.len()
            || self.turned.lanes_a.len() != self.interleaved.len()
            || self.turned.spans.len() != m
        {
            self.size_turned_buffers();
        }
        let t = &mut self.turned;
        // row by row over its runs; a twin's bases must be the exact
        // negatives of its row's there (outside the runs both entries stay
        // zero: the pattern is kept)
        let mut negated = true;
        let rows = turn.rows();
        let (fa, fb) = turn.flat_bases();
        for i in 0..m {
            let (row, twin) = source(i);
            let (row, twin) = (row as usize, twin as usize);
            let runs =
                &self.segments[self.segment_start[i] as usize..self.segment_start[i + 1] as usize];
            for run in runs {
                let (s, e, o) = (run.start as usize, run.end as usize, run.offset as usize);
                let dst = t.packed_a[o..o + e - s].iter_mut();
                let dst = dst.zip(&mut t.packed_b[o..o + e - s]).zip(s..e);
                if twin == NO_TWIN as usize {
                    for ((da, db), j) in dst {
                        let at = col_index(j) * rows + row;
                        (*da, *db) = (fa[at], fb[at]);
                    }
                } else {
                    for ((da, db), j) in dst {
                        let at = col_index(j) * rows;
                        let (x, y) = (fa[at + row], fb[at + row]);
                        (*da, *db) = (x, y);
                        // (branch-free)
                        negated &= (fa[at + twin] == -x) & (fb[at + twin] == -y);
                    }
                }
            }
        }
        // the blocks' lanes from the packed bases (the layout of
        // `find_blocks`: unused lanes zero)
        for blk in &self.blocks[..self.n_blocks] {
            let (first, count) = (blk.first as usize, blk.count as usize);
            if count < 2 {
                continue;
            }
            let runs = |i: usize| {
                &self.segments[self.segment_start[i] as usize..self.segment_start[i + 1] as usize]
            };
            let len: usize = runs(first).iter().map(|r| (r.end - r.start) as usize).sum();
            let lo = blk.offset as usize;
            // each lane's entries (a row's runs are contiguous in `packed`)
            let lane = |l: usize| {
                let o = runs(first + l.min(count - 1))
                    .first()
                    .map_or(0, |r| r.offset) as usize;
                (&t.packed_a[o..o + len], &t.packed_b[o..o + len])
            };
            let (l0, l1, l2, l3) = (lane(0), lane(1), lane(2), lane(3));
            let (u2, u3) = (count > 2, count > 3);
            let pick = |used: bool, v: f64| if used { v } else { 0.0 };
            let dst = t.lanes_a[lo..lo + 4 * len].chunks_exact_mut(4);
            let dst = dst.zip(t.lanes_b[lo..lo + 4 * len].chunks_exact_mut(4));
            let src = l0.0.iter().zip(l1.0).zip(l2.0.iter().zip(l3.0));
            let src = src.zip(l0.1.iter().zip(l1.1).zip(l2.1.iter().zip(l3.1)));
            for ((da, db), (((a0, a1), (a2, a3)), ((b0, b1), (b2, b3)))) in dst.zip(src) {
                da.copy_from_slice(&[*a0, *a1, pick(u2, *a2), pick(u3, *a3)]);
                db.copy_from_slice(&[*b0, *b1, pick(u2, *b2), pick(u3, *b3)]);
            }
        }
        if let (Some(x), Some(y)) = (t.lanes_a.last_mut(), t.lanes_b.last_mut()) {
            (*x, *y) = (0.0, 0.0);
        }
        for i in 0..m {
            let runs =
                &self.segments[self.segment_start[i] as usize..self.segment_start[i + 1] as usize];
            let span = match (runs.first(), runs.last()) {
                (Some(f), Some(l)) => (f.offset, l.offset + (l.end - l.start)),
                _ => (0, 0),
            };
            let (lo, hi) = (span.0 as usize, span.1 as usize);
            let (a, b) = (&t.packed_a[lo..hi], &t.packed_b[lo..hi]);
            t.spans[i] = span;
            t.gram[i] = [dot(a, a), dot(a, b), dot(b, b)];
        }
        // (the lanes hold the packed entries' values)
        let finite = t.gram.iter().all(|g| g.iter().all(|x| x.is_finite()));
        t.valid = negated && finite;
        t.id = turn.id();
    }

    /// New values of the rows over their kept runs, turned by `turn` (see
    /// [`reload_by_columns`](Self::reload_by_columns), whose result this is
    /// up to the row norms' rounding; it falls back to it, reading
    /// `column(j)`, on the first turn after the runs changed or when an
    /// angle is not finite or a twin's angle is not its row's). Column `j`
    /// of the solver is `turn`'s column `col_index(j)`.
    pub(super) fn turn_rows<'c>(
        &mut self,
        turn: &RowTurn,
        column: impl Fn(usize) -> &'c [f64],
        col_index: impl Fn(usize) -> usize,
        source: impl Fn(usize) -> (u32, u32),
    ) -> (bool, bool) {
        // (the bases are invalidated with the runs; the gather map is only
        // for a reload from `C`)
        let angles_ok = self.turned.spans.len() == self.m && self.turned.set_angles(turn, &source);
        if !angles_ok {
            let result = self.reload_by_columns(column, &source);
            if result.0 && !(self.turned.valid && self.turned.id == turn.id()) {
                self.gather_bases(turn, &col_index, &source);
            }
            return result;
        }
        self.scan_valid = false;
        self.turn_entries();
        self.turn_block_lanes(turn.avx2());
        (true, true)
    }

    /// The blocks' interleaved entries from the lanes' bases for the rows'
    /// angles in `row_cos`, `row_sin` (the lanes beyond a block's rows,
    /// never read, are zero of either sign).
    pub(super) fn turn_block_lanes(&mut self, avx2: bool) {
        let t = &self.turned;
        for b in &self.blocks[..self.n_blocks] {
            let (first, count) = (b.first as usize, b.count as usize);
            if count < 2 {
                continue;
            }
            let (mut c4, mut s4) = ([0.0; 4], [0.0; 4]);
            c4[..count].copy_from_slice(&t.row_cos[first..first + count]);
            s4[..count].copy_from_slice(&t.row_sin[first..first + count]);
            let len = 4 * (t.spans[first].1 - t.spans[first].0) as usize;
            let lo = b.offset as usize;
            let dst = &mut self.interleaved[lo..lo + len];
            let (a, b) = (&t.lanes_a[lo..lo + len], &t.lanes_b[lo..lo + len]);
            turn_lanes(avx2, dst, c4, s4, a, b);
        }
    }

    isa_dispatch!(
        /// See [`turn_entries_body`](Self::turn_entries_body).
        fn turn_entries => turn_entries_body, turn_entries_avx2(&mut self)
    );

    /// The packed entries and the row norms from the bases for the rows'
    /// angles in `row_cos`, `row_sin` (one pass, no call per row).
    #[inline(always)]
    fn turn_entries_body(&mut self) {
        let n = self.n;
        let t = &self.turned;
        let angles = t.row_cos.iter().zip(&t.row_sin);
        for (i, ((&c, &s), &(lo, hi))) in angles.zip(&t.spans).enumerate() {
            let (lo, hi) = (lo as usize, hi as usize);
            let dst = &mut self.packed[lo..hi];
            turn_span_body(dst, c, s, &t.packed_a[lo..hi], &t.packed_b[lo..hi]);
            let [aa, ab, bb] = t.gram[i];
            let sq = c * c * aa + 2.0 * c * s * ab + s * s * bb;
            self.inv_norm[n + i] = if sq > 0.0 { 1.0 / sq.sqrt() } else { 1.0 };
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use crate::active_set::ActiveSetSolver;
    use crate::qp::{DenseQp, QpSolver};
    use crate::turn::RowTurn;
    use faer::Mat;

    /// Rows `r` zero before column `r / 2` (runs and blocks of several
    /// lengths), generic bases.
    fn turn_and_qp(n: usize, m: usize) -> (RowTurn, DenseQp) {
        let first = vec![0; n];
        let turn = RowTurn::new(m, n, first, |r, j| {
            if j < r / 2 {
                (0.0, 0.0)
            } else {
                let x = (r * 7 + j * 3) as f64;
                (1.0 + (0.37 * x).sin(), 0.5 - (0.23 * x).cos())
            }
        });
        (turn, test_qp(n, m))
    }

    /// A QP of `n` variables and `m` rows (zero until turned) with a
    /// tridiagonal `H` and upper limits that some rows reach.
    pub(in crate::active_set) fn test_qp(n: usize, m: usize) -> DenseQp {
        let mut qp = DenseQp::zeros(n, m);
        qp.hessian = Mat::from_fn(n, n, |i, j| match i.abs_diff(j) {
            0 => 4.0,
            1 => 1.0,
            _ => 0.0,
        });
        qp.gradient = (0..n).map(|i| (i as f64 * 0.7).sin() - 2.0).collect();
        qp.upper = (0..m).map(|r| 0.1 + 0.01 * r as f64).collect();
        qp
    }

    fn set_angles(turn: &mut RowTurn, qp: &mut DenseQp, phase: f64) {
        for r in 0..turn.rows() {
            let (s, c) = (phase + 0.1 * r as f64).sin_cos();
            turn.set_angle(r, c, s);
        }
        turn.apply(&mut qp.constraints);
    }

    #[test]
    fn rows_from_the_bases_equal_the_rows_read_from_c() {
        let (n, m) = (12, 20);
        let (mut turn, mut qp) = turn_and_qp(n, m);
        set_angles(&mut turn, &mut qp, 0.3);
        let (mut turned, mut read) = (ActiveSetSolver::default(), ActiveSetSolver::default());
        turned.prepare(&qp).unwrap();
        read.prepare(&qp).unwrap();
        for (k, phase) in [0.5, 0.9, -1.2].into_iter().enumerate() {
            set_angles(&mut turn, &mut qp, phase);
            turned.update_turned_rows(&qp, &turn).unwrap();
            read.update_constraint_values(&qp).unwrap();
            // the first turn reads C and gathers the bases, the next ones
            // compute the rows from them
            assert!(turned.turned.valid, "turn {k}: bases gathered");
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&turned.packed), bits(&read.packed), "turn {k}");
            assert_eq!(
                bits(&turned.interleaved),
                bits(&read.interleaved),
                "turn {k}"
            );
            for (a, b) in turned.inv_norm.iter().zip(&read.inv_norm) {
                assert!((a - b).abs() <= 1e-14 * b.abs(), "turn {k}: {a} vs {b}");
            }
            let (a, b) = (turned.solve(&qp).unwrap(), read.solve(&qp).unwrap());
            assert!((a.objective - b.objective).abs() <= 1e-12 * b.objective.abs().max(1.0));
            for (x, y) in turned.solution().iter().zip(read.solution()) {
                assert!((x - y).abs() <= 1e-12, "turn {k}: {x} vs {y}");
            }
        }
        assert!(read.q > 0, "some row is active");
    }

    #[test]
    fn a_full_load_keeps_the_bases_for_the_next_turn() {
        let (n, m) = (12, 20);
        let (mut turn, mut qp) = turn_and_qp(n, m);
        set_angles(&mut turn, &mut qp, 0.3);
        let (mut loaded, mut read) = (ActiveSetSolver::default(), ActiveSetSolver::default());
        loaded.prepare(&qp).unwrap();
        read.prepare(&qp).unwrap();
        set_angles(&mut turn, &mut qp, 0.5);
        loaded.load_turned_rows(&qp, &turn).unwrap();
        read.update_constraints(&qp).unwrap();
        assert!(loaded.turned.valid, "bases gathered with the full load");
        // the next turn computes the rows from them (no reload from C)
        set_angles(&mut turn, &mut qp, -0.8);
        loaded.update_turned_rows(&qp, &turn).unwrap();
        read.update_constraint_values(&qp).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&loaded.packed), bits(&read.packed));
        assert_eq!(bits(&loaded.interleaved), bits(&read.interleaved));
        for (a, b) in loaded.inv_norm.iter().zip(&read.inv_norm) {
            assert!((a - b).abs() <= 1e-14 * b.abs(), "{a} vs {b}");
        }
        let (a, b) = (loaded.solve(&qp).unwrap(), read.solve(&qp).unwrap());
        assert!((a.objective - b.objective).abs() <= 1e-12 * b.objective.abs().max(1.0));
        // no row turned (every sine zero): nothing gathered
        for r in 0..m {
            turn.set_angle(r, 1.0, 0.0);
        }
        turn.apply(&mut qp.constraints);
        loaded.load_turned_rows(&qp, &turn).unwrap();
        assert!(!loaded.turned.valid, "no bases for an unturned load");
    }
}
