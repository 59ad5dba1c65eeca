//! The rows' layout for the widest pattern of turned rows ([`RowTurn`]):
//! once the rows turn (every angle off the axes), each entry whose bases are
//! not both zero is nonzero, so the runs, blocks and gathered bases of that
//! pattern are a function of the bases alone. They are tabulated outside the
//! control cycle ([`QpSolver::tabulate_turned_pattern`](crate::QpSolver::tabulate_turned_pattern));
//! a full load of turned rows whose pattern is that one (the first turn
//! after straight driving, where the pattern widens) then takes them and
//! computes the entries from the bases instead of finding the pattern in
//! `C` again: the same runs, entries and row norms as the full load, bit for
//! bit (the entries are the same products as [`RowTurn::apply`]'s, the norms
//! the same sums as `pack_row`'s).

use super::ActiveSetSolver;
use super::rows::{Block, Run};
use super::turned::TurnedBases;
use crate::qp::DenseQp;
use crate::turn::RowTurn;

/// The tabulated layout (see the module documentation).
#[derive(Clone, Debug, Default)]
pub(super) struct WideLayout {
    /// The [`RowTurn`] and the solver's dimensions and row sources it is for.
    id: u64,
    n: usize,
    sources: Vec<(u32, u32)>,
    /// The runs and blocks of the pattern (`segments`, `segment_start`,
    /// `blocks`, `block_of_row` whole).
    segments: Vec<Run>,
    segment_start: Vec<u32>,
    blocks: Vec<Block>,
    n_blocks: usize,
    block_of_row: Vec<u32>,
    /// The packed entries the bases make nonzero (the others are zero at
    /// every angle), and the used length of `packed`.
    nonzeros: usize,
    packed_len: usize,
    /// The bases gathered over these runs and blocks; while `lent`, the
    /// solver's own (swapped, not copied) and these are the solver's
    /// previous ones.
    bases: TurnedBases,
    lent: bool,
}

impl ActiveSetSolver {
    /// Tabulate the [`WideLayout`] of `turn` for the current dimensions
    /// (column `j` of the solver is `turn`'s column `col_index(j)`, row `i`
    /// its row `source(i).0`), or none when the bases do not cover the
    /// solver's columns or could not be gathered. Allocates (outside the
    /// control cycle).
    pub(super) fn tabulate_wide(
        &mut self,
        turn: &RowTurn,
        col_index: &impl Fn(usize) -> usize,
        source: &impl Fn(usize) -> (u32, u32),
    ) {
        self.return_wide_bases();
        self.wide = None;
        let (n, m) = (self.n, self.m);
        let covered = (0..n).all(|j| col_index(j) < turn.columns())
            && (0..m).all(|i| (source(i).0 as usize) < turn.rows());
        if !self.prepared || self.elastic.is_some() || !covered || m == 0 {
            return;
        }
        // `C` of the pattern: 1 where a basis is nonzero
        let mut qp = DenseQp::zeros(n, m);
        for j in 0..n {
            let (a, b) = turn.bases(col_index(j));
            let col = qp.constraints.col_as_slice_mut(j);
            for (i, v) in col.iter_mut().enumerate() {
                let r = source(i).0 as usize;
                if a[r] != 0.0 || b[r] != 0.0 {
                    *v = 1.0;
                }
            }
        }
        let mut scratch = self.clone();
        if !scratch.load_constraints(&qp, false) {
            return;
        }
        scratch.gather_bases(turn, col_index, source);
        if !scratch.turned.is_valid_for(turn) {
            return;
        }
        let packed_len = scratch.packed_len();
        let nonzeros = scratch.packed[..packed_len]
            .iter()
            .filter(|v| **v != 0.0)
            .count();
        self.wide = Some(Box::new(WideLayout {
            id: turn.id(),
            n,
            sources: (0..m).map(source).collect(),
            segments: std::mem::take(&mut scratch.segments),
            segment_start: std::mem::take(&mut scratch.segment_start),
            blocks: std::mem::take(&mut scratch.blocks),
            n_blocks: scratch.n_blocks,
            block_of_row: std::mem::take(&mut scratch.block_of_row),
            nonzeros,
            packed_len,
            bases: std::mem::take(&mut scratch.turned),
            lent: false,
        }));
    }

    /// The end of the packed entries of the current runs.
    fn packed_len(&self) -> usize {
        let last = self.segment_start[self.m] as usize;
        self.segments[..last]
            .last()
            .map_or(0, |r| (r.offset + r.end - r.start) as usize)
    }

    /// Give the [`WideLayout`]'s bases back when the solver holds them (its
    /// rows change: before the bases are invalidated).
    pub(super) fn return_wide_bases(&mut self) {
        if let Some(w) = self.wide.as_deref_mut()
            && w.lent
        {
            std::mem::swap(&mut self.turned, &mut w.bases);
            w.lent = false;
        }
    }

    /// Load the rows of `turn` (row `i` is its row `source(i).0`) in the
    /// tabulated [`WideLayout`]: its runs, blocks and bases installed, the
    /// entries computed from the bases (packed and interleaved, as a turn
    /// computes them), the row norms summed as `pack_row` sums them.
    /// `None` (nothing taken: load the rows in full) when there is no
    /// layout for `turn` and these rows, an angle is not finite or a twin's
    /// differs from its row's, an entry is not finite, or an entry the bases
    /// make nonzero is zero (the pattern is not the widest). Allocates
    /// nothing.
    pub(super) fn load_wide(
        &mut self,
        turn: &RowTurn,
        source: &impl Fn(usize) -> (u32, u32),
    ) -> Option<bool> {
        // (out of `self` while the rows are written; put back after)
        let mut wide = self.wide.take()?;
        let loaded = self.install_wide(&mut wide, turn, source);
        self.wide = Some(wide);
        if loaded.is_none() {
            self.return_wide_bases();
            self.turned.invalidate();
        }
        loaded
    }

    /// [`load_wide`](Self::load_wide) from `wide`.
    fn install_wide(
        &mut self,
        wide: &mut WideLayout,
        turn: &RowTurn,
        source: &impl Fn(usize) -> (u32, u32),
    ) -> Option<bool> {
        let (n, m) = (self.n, self.m);
        let fits = wide.id == turn.id()
            && wide.n == n
            && wide.sources.len() == m
            && (0..m).all(|i| source(i) == wide.sources[i])
            && self.segments.len() == wide.segments.len()
            && self.blocks.len() == wide.blocks.len();
        if !fits {
            return None;
        }
        if !wide.lent {
            std::mem::swap(&mut self.turned, &mut wide.bases);
            wide.lent = true;
        }
        if !self.turned.set_angles(turn, source) {
            return None;
        }
        self.segments.copy_from_slice(&wide.segments);
        self.segment_start.copy_from_slice(&wide.segment_start);
        self.blocks.copy_from_slice(&wide.blocks);
        self.n_blocks = wide.n_blocks;
        self.block_of_row.copy_from_slice(&wide.block_of_row);
        // (the gather map belongs to the runs it was built for)
        self.gather.valid = false;
        self.scan_valid = false;
        self.turn_entries();
        let nonzeros = self.packed[..wide.packed_len]
            .iter()
            .fold(0usize, |k, v| k + usize::from(*v != 0.0));
        let exact_norms = (0..m).all(|i| self.row_norm(i));
        if nonzeros != wide.nonzeros || !exact_norms {
            return None;
        }
        self.turn_block_lanes(turn.avx2());
        Some(true)
    }
}

#[cfg(test)]
mod tests {
    use crate::active_set::ActiveSetSolver;
    use crate::active_set::turned::tests::test_qp;
    use crate::qp::{DenseQp, QpSolver};
    use crate::turn::RowTurn;

    /// Rows zero before column `r / 2`; the even rows lie along an axis:
    /// their first basis is zero on the second half of the columns and
    /// their second on the first half (so that turning them off the axis
    /// widens their pattern, as the MPC's rows along x or y).
    fn turn_and_qp(n: usize, m: usize) -> (RowTurn, DenseQp) {
        let turn = RowTurn::new(m, n, vec![0; n], |r, j| {
            let x = (r * 7 + j * 3) as f64;
            let (a, b) = (1.0 + (0.37 * x).sin(), 0.5 - (0.23 * x).cos());
            match (j < r / 2, r % 2 == 0, j < n / 2) {
                (true, _, _) => (0.0, 0.0),
                (false, true, true) => (a, 0.0),
                (false, true, false) => (0.0, b),
                (false, false, _) => (a, b),
            }
        });
        (turn, test_qp(n, m))
    }

    /// Every row at `phase + 0.1 r` (rows `zero_rows` at angle 0), `C` written.
    fn set_angles(turn: &mut RowTurn, qp: &mut DenseQp, phase: f64, zero_rows: usize) {
        for r in 0..turn.rows() {
            let (s, c) = if r < zero_rows {
                (0.0, 1.0)
            } else {
                (phase + 0.1 * r as f64).sin_cos()
            };
            turn.set_angle(r, c, s);
        }
        turn.apply(&mut qp.constraints);
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// The two solvers' rows and answers are the same bits.
    fn assert_same(a: &mut ActiveSetSolver, b: &mut ActiveSetSolver, qp: &DenseQp, what: &str) {
        let used = a.packed_len();
        assert_eq!(used, b.packed_len(), "{what}: packed entries");
        assert_eq!(bits(&a.packed[..used]), bits(&b.packed[..used]), "{what}");
        assert_eq!(bits(&a.inv_norm), bits(&b.inv_norm), "{what}: row norms");
        let (x, y) = (a.solve(qp).unwrap(), b.solve(qp).unwrap());
        assert_eq!(x.objective.to_bits(), y.objective.to_bits(), "{what}");
        assert_eq!(x.iterations, y.iterations, "{what}");
        assert_eq!(bits(a.solution()), bits(b.solution()), "{what}");
    }

    #[test]
    fn the_widest_pattern_from_the_table_equals_a_full_load() {
        let (n, m) = (12, 20);
        let (mut turn, mut qp) = turn_and_qp(n, m);
        set_angles(&mut turn, &mut qp, 0.0, m);
        let (mut tabulated, mut full) = (ActiveSetSolver::default(), ActiveSetSolver::default());
        tabulated.prepare(&qp).unwrap();
        tabulated.tabulate_turned_pattern(&turn);
        full.prepare(&qp).unwrap();
        assert_same(&mut tabulated, &mut full, &qp, "unturned");
        let lent = |s: &ActiveSetSolver| s.wide.as_ref().is_some_and(|w| w.lent);
        // the turn's start: the pattern widens, both load in full
        set_angles(&mut turn, &mut qp, 0.4, 0);
        tabulated.load_turned_rows(&qp, &turn).unwrap();
        full.load_turned_rows(&qp, &turn).unwrap();
        assert!(lent(&tabulated), "the rows taken from the table");
        assert!(tabulated.turned.is_valid_for(&turn) && full.turned.is_valid_for(&turn));
        assert_same(&mut tabulated, &mut full, &qp, "turn's start");
        // the next turns from the bases, the same for both
        for (k, phase) in [0.7, -0.9].into_iter().enumerate() {
            set_angles(&mut turn, &mut qp, phase, 0);
            tabulated.update_turned_rows(&qp, &turn).unwrap();
            full.update_turned_rows(&qp, &turn).unwrap();
            assert_same(&mut tabulated, &mut full, &qp, &format!("turn {k}"));
        }
        // back to a narrower pattern (the first rows on the axes again):
        // a full load from `C`, the table's bases given back
        set_angles(&mut turn, &mut qp, 0.3, 6);
        tabulated.load_turned_rows(&qp, &turn).unwrap();
        full.load_turned_rows(&qp, &turn).unwrap();
        assert!(!lent(&tabulated), "not the widest pattern: loaded from C");
        assert_same(&mut tabulated, &mut full, &qp, "narrower");
        // and the widest again: from the table once more
        set_angles(&mut turn, &mut qp, -0.5, 0);
        tabulated.load_turned_rows(&qp, &turn).unwrap();
        full.load_turned_rows(&qp, &turn).unwrap();
        assert!(lent(&tabulated), "the table again");
        assert_same(&mut tabulated, &mut full, &qp, "widest again");
        assert!(full.q > 0, "some row is active");
    }

    #[test]
    fn no_table_for_bases_that_do_not_cover_the_columns() {
        let (n, m) = (12, 20);
        let (_, qp) = turn_and_qp(n, m);
        let narrow = RowTurn::new(m, n - 1, vec![0; n - 1], |_, _| (1.0, 0.0));
        let mut solver = ActiveSetSolver::default();
        solver.prepare(&qp).unwrap();
        solver.tabulate_turned_pattern(&narrow);
        assert!(solver.wide.is_none());
    }
}
