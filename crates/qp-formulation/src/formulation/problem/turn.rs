//! A yaw replan in place: the rows that depend on the yaw plan are
//! rotations of fixed per-sample rows (Toeplitz rows of the jerk and CoP
//! responses times the row's rotated direction), so their entries are
//! rewritten column by column from those, without building dense rows.

use super::{MpcProblem, Row};

/// The entries of a turned row in the columns of one mass: `0 + (scale n) u`
/// with `u` the coefficient of `response` (0 CoP, 1 position, 2 velocity,
/// 3 acceleration) at the row's sample, plus `(base (-n)) u_position`
/// (`base` 1 for the CoP rows' base mass, 0 otherwise), `n` the component of
/// the row's rotated direction along the column's axis. Each entry is the same sum of the same
/// products as the row [`constraint_row`](MpcProblem::constraint_row) builds
/// (a zero term adds nothing).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct TurnTerm {
    scale: f64,
    response: u8,
    base: f64,
}

/// What a yaw replan needs of the row layout (built with the problem).
#[derive(Clone, Debug)]
pub(super) struct TurnLayout {
    /// Per mass, the rows with entries in its columns and their terms (see
    /// [`turn_terms`]), and where each sample's start (`steps + 1` per mass).
    terms: Vec<(u32, TurnTerm)>,
    start: Vec<usize>,
}

impl TurnLayout {
    /// The layout of `rows` (`masses`, `steps` samples).
    pub(super) fn new(rows: &[Row], masses: usize, steps: usize) -> Self {
        let sample_rows = sample_rows(rows, steps);
        let (terms, start) = turn_terms(rows, masses, &sample_rows);
        Self { terms, start }
    }
}
/// Per sample `t`, the first of `rows` of a sample `>= t`, then `rows.len()`.
fn sample_rows(rows: &[Row], steps: usize) -> Vec<usize> {
    let sample = |r: &Row| match *r {
        Row::Cop(_, k)
        | Row::EdgeCop(_, k)
        | Row::Velocity(_, k)
        | Row::Acceleration(_, k)
        | Row::Wheel(_, _, k)
        | Row::Body(_, _, _, k)
        | Row::TiltNonNegative(k) => k,
        Row::TiltTerminal => usize::MAX,
    };
    let mut first = vec![rows.len(); steps + 1];
    for t in 0..steps {
        first[t] = rows
            .iter()
            .position(|r| {
                let k = sample(r);
                k != usize::MAX && k >= t
            })
            .unwrap_or(rows.len());
    }
    first
}

/// Per mass `j` (outer), the rows with entries in its columns and their
/// [`TurnTerm`]s, in row order, and per mass and sample `k` (`steps + 1`
/// each) the first of them of a sample `>= k`. `sample_rows` as
/// [`sample_rows`].
fn turn_terms(
    rows: &[Row],
    masses: usize,
    sample_rows: &[usize],
) -> (Vec<(u32, TurnTerm)>, Vec<usize>) {
    let sign = |s: usize| if s == 0 { 1.0 } else { -1.0 };
    let term = |scale: f64, response: u8| {
        Some(TurnTerm {
            scale,
            response,
            base: 0.0,
        })
    };
    let mut terms = Vec::new();
    let mut starts = Vec::with_capacity(masses * sample_rows.len());
    for j in 0..masses {
        for (k, &first) in sample_rows.iter().enumerate() {
            let end = sample_rows.get(k + 1).copied().unwrap_or(rows.len());
            starts.push(terms.len());
            for (r, &row) in rows.iter().enumerate().take(end).skip(first) {
                let t = match row {
                    Row::Cop(..) | Row::EdgeCop(..) => Some(TurnTerm {
                        base: if j == 0 { 1.0 } else { 0.0 },
                        ..term(1.0, 0).unwrap_or_default()
                    }),
                    Row::Velocity(..) if j == 0 => term(1.0, 2),
                    Row::Acceleration(..) if j == 0 => term(1.0, 3),
                    Row::Wheel(_, s, _) if j == 0 => term(sign(s), 2),
                    Row::Body(_, _, s, _) if j == 0 => term(-sign(s), 1),
                    Row::Body(jj, _, s, _) if j == jj => term(sign(s), 1),
                    _ => None,
                };
                if let Some(t) = t {
                    terms.push((r as u32, t));
                }
            }
        }
    }
    (terms, starts)
}

impl MpcProblem {
    /// Rewrite the entries of `C` that depend on the yaw plan in use (every
    /// row but the tilt rows; the slack entries are constant), their
    /// directions and bound recipes. Bit for bit what
    /// [`build_constraints`](Self::build_constraints) writes (each entry is
    /// the same sum of the same products), column by column over the rows of
    /// the samples that reach the column. Notes in `pattern_changed`
    /// whether an entry turned zero or nonzero. Allocates nothing.
    pub(super) fn turn_constraints(&mut self) {
        for r in 0..self.rows.len() {
            self.row_normal[r] = self.row_direction(self.rows[r]);
            self.bound_recipes[r] = self.bound_recipe(self.rows[r], self.row_normal[r]);
        }
        if self.tilt.is_some() {
            // the tilt rows do not turn (and the tilt problems keep yaw)
            self.build_constraints();
            return;
        }
        let mut moved = 0u64;
        let samples = self.steps + 1;
        for j in 0..self.masses {
            let starts = &self.turn.start[j * samples..(j + 1) * samples];
            let (cop, position) = (&self.cop_markov[j][..], &self.markov[0][..]);
            let (velocity, acceleration) = (&self.markov[1][..], &self.markov[2][..]);
            for a in 0..2 {
                for t in 0..self.steps {
                    let col = self.var(j, a, t);
                    let column = self.qp.constraints.col_as_slice_mut(col);
                    for k in t..self.steps {
                        // the rows of sample k in these columns: one
                        // coefficient of each response
                        let u = [cop, position, velocity, acceleration].map(|c| c[k - t]);
                        for &(r, term) in &self.turn.terms[starts[k]..starts[k + 1]] {
                            let n = self.row_normal[r as usize][a];
                            let v = (0.0 + (term.scale * n) * u[term.response as usize])
                                + (term.base * -n) * u[1];
                            let c = &mut column[r as usize];
                            moved |= is_zero(*c) ^ is_zero(v);
                            *c = v;
                        }
                    }
                }
            }
        }
        self.pattern_changed |= moved != 0;
        self.constraints_changed = true;
    }
}

/// 1 when `v` is zero (of either sign), else 0: branch-free on the bits.
#[inline(always)]
fn is_zero(v: f64) -> u64 {
    u64::from(v.to_bits() << 1 == 0)
}
