//! A yaw replan in place: the rows that depend on the yaw plan are
//! rotations of fixed per-sample rows (Toeplitz rows of the jerk and CoP
//! responses times the row's rotated direction). Each entry of such a row is
//! `n_a E`: `E = scale u - base w` a response coefficient that does not
//! depend on the yaw, `n` the row's direction `v` rotated by the yaw of its
//! sample. With `n = (c v0 - s v1, s v0 + c v1)` that is `c A + s B` with
//! fixed bases (`A = v0 E`, `B = -v1 E` on the x columns, `A = v1 E`,
//! `B = v0 E` on the y ones), tabulated at construction in a
//! [`RowTurn`]: a replan sets each row's angle and writes `C` in one
//! vectorized pass per column, and a solver given the same [`RowTurn`]
//! computes its packed rows from the bases with the same arithmetic.

use omnimpc_qp::RowTurn;

use super::bounds::direction_factors;
use super::{MpcProblem, Row, rotate};

/// How row `r` enters the columns of one mass: `p = scale n`, `q = base
/// (-n)` (`n` the component of the row's rotated direction along the
/// column's axis) and `u` the coefficient of `response` (0 CoP, 1
/// position, 2 velocity, 3 acceleration) at the row's sample, `w` the
/// position coefficient (`base` 1 for the CoP rows' base mass, 0
/// otherwise). Each entry is the same sum of the same products as the row
/// [`constraint_row`](MpcProblem::constraint_row) builds (a zero term adds
/// nothing); a row with no entries in the mass has `scale = base = 0`.
#[derive(Clone, Copy, Debug, Default)]
struct TurnTerm {
    scale: f64,
    response: u8,
    base: f64,
}

/// What a yaw replan needs of the row layout (built with the problem).
#[derive(Clone, Debug)]
pub(super) struct TurnLayout {
    /// Per sample `t`, the first row of a sample `>= t` (`steps + 1`).
    first: Vec<usize>,
    /// Per mass and row, its [`TurnTerm`] (`masses * m`).
    terms: Vec<TurnTerm>,
    /// Per mass, column sample `t` and row `r` (index `(j steps + t) m +
    /// r`): the coefficient `u` of the row's response at its sample `k`,
    /// `response[k - t]` (0 for `k < t` or no term).
    u: Vec<f64>,
    /// Per column sample `t` and row `r` (index `t m + r`): the position
    /// coefficient `w = position[k - t]` (0 for `k < t`).
    w: Vec<f64>,
    /// The bases of the turned columns (the jerk columns), built with the
    /// directions by [`tabulate_turn`](MpcProblem::tabulate_turn) (`u` and
    /// `w` are emptied then).
    pub(super) rows: Option<RowTurn>,
    /// `C` was last written by a turn (not by a rebuild).
    pub(super) turned: bool,
    /// Per row, its direction before the yaw plan's rotation and the sample
    /// that turns it ([`row_base_direction`](MpcProblem::row_base_direction),
    /// tabulated by [`tabulate_turn`](MpcProblem::tabulate_turn)).
    directions: Vec<Option<([f64; 2], usize)>>,
    /// Per row, its bound recipe's [`direction_factors`].
    factors: Vec<[f64; 4]>,
}

impl TurnLayout {
    /// The layout of `rows` (`masses`, `steps` samples) with the responses'
    /// first columns: `cop[j]` the CoP's per mass, `markov` the position,
    /// velocity and acceleration ones.
    pub(super) fn new(
        rows: &[Row],
        masses: usize,
        steps: usize,
        cop: &[Vec<f64>],
        markov: &[Vec<f64>; 3],
    ) -> Self {
        let m = rows.len();
        let first = sample_rows(rows, steps);
        let terms = turn_terms(rows, masses);
        let mut u = vec![0.0; masses * steps * m];
        let mut w = vec![0.0; steps * m];
        for (r, &row) in rows.iter().enumerate() {
            let Some(k) = sample_of(row).filter(|&k| k < steps) else {
                continue;
            };
            for t in 0..=k {
                w[t * m + r] = markov[0][k - t];
                for j in 0..masses {
                    let term = terms[j * m + r];
                    let response = match term.response {
                        0 => &cop[j],
                        i => &markov[usize::from(i) - 1],
                    };
                    if term.scale != 0.0 || term.base != 0.0 {
                        u[(j * steps + t) * m + r] = response[k - t];
                    }
                }
            }
        }
        Self {
            first,
            terms,
            u,
            w,
            rows: None,
            turned: false,
            directions: Vec::new(),
            factors: rows.iter().map(|&r| direction_factors(r)).collect(),
        }
    }
}

/// The sample of a row (`None` for the tilt's terminal row).
fn sample_of(r: Row) -> Option<usize> {
    match r {
        Row::Cop(_, k)
        | Row::EdgeCop(_, k)
        | Row::Velocity(_, k)
        | Row::Acceleration(_, k)
        | Row::Wheel(_, _, k)
        | Row::Body(_, _, _, k)
        | Row::TiltNonNegative(k) => Some(k),
        // outside the turn layout (rebuilt after a replan)
        Row::TiltTerminal | Row::Traction(..) => None,
    }
}

/// Per sample `t`, the first of `rows` of a sample `>= t`, then `rows.len()`
/// (the rows come sample after sample).
fn sample_rows(rows: &[Row], steps: usize) -> Vec<usize> {
    let mut first = vec![rows.len(); steps + 1];
    for (t, f) in first.iter_mut().enumerate().take(steps) {
        *f = rows
            .iter()
            .position(|&r| sample_of(r).is_some_and(|k| k >= t))
            .unwrap_or(rows.len());
    }
    first
}

/// Per mass `j` (outer) and row, its [`TurnTerm`] (zero when the row has no
/// entries in the mass's columns).
fn turn_terms(rows: &[Row], masses: usize) -> Vec<TurnTerm> {
    let sign = |s: usize| if s == 0 { 1.0 } else { -1.0 };
    let term = |scale: f64, response: u8| TurnTerm {
        scale,
        response,
        base: 0.0,
    };
    let mut terms = Vec::with_capacity(masses * rows.len());
    for j in 0..masses {
        for &row in rows {
            terms.push(match row {
                Row::Cop(..) | Row::EdgeCop(..) => TurnTerm {
                    base: if j == 0 { 1.0 } else { 0.0 },
                    ..term(1.0, 0)
                },
                Row::Velocity(..) if j == 0 => term(1.0, 2),
                Row::Acceleration(..) if j == 0 => term(1.0, 3),
                Row::Wheel(_, s, _) if j == 0 => term(sign(s), 2),
                Row::Body(_, _, s, _) if j == 0 => term(-sign(s), 1),
                Row::Body(jj, _, s, _) if j == jj => term(sign(s), 1),
                _ => TurnTerm::default(),
            });
        }
    }
    terms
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
        if self.tilt.is_some() || self.turn.rows.is_none() {
            // the tilt rows do not turn (and the tilt problems keep yaw)
            self.build_constraints();
            return;
        }
        // the directions, the recipes' weights (their constants and
        // indices do not depend on the yaw) and the rows' angles
        let turn = &mut self.turn;
        let Some(rows) = turn.rows.as_mut() else {
            return;
        };
        let (cos, sin) = rows.angles_mut();
        let per_row = turn
            .directions
            .iter()
            .zip(&turn.factors)
            .zip(self.row_normal.iter_mut().zip(&mut self.bound_recipes))
            .zip(cos.iter_mut().zip(sin.iter_mut()));
        for (((direction, factors), (normal, recipe)), (cos, sin)) in per_row {
            let (n, (c, s)) = direction.map_or(([0.0; 2], (1.0, 0.0)), |(v, k)| {
                let (c, s) = (self.plan_cos[k], self.plan_sin[k]);
                (rotate(c, s, v), (c, s))
            });
            (*cos, *sin) = (c, s);
            *normal = n;
            recipe.turn(*factors, n);
        }
        let moved = rows.apply(&mut self.qp.constraints);
        turn.turned = true;
        self.pattern_changed |= moved;
        self.constraints_changed = true;
        self.rebuild_traction_rows();
    }
}

impl MpcProblem {
    /// Tabulate the rows' unrotated directions for
    /// [`turn_constraints`](Self::turn_constraints) (at construction).
    pub(super) fn tabulate_turn(&mut self) {
        self.turn.directions = self.rows[..self.turn_rows()]
            .iter()
            .map(|&r| self.row_base_direction(r))
            .collect();
        if self.tilt.is_some() || self.traction.is_some() {
            // the tilt rows do not turn; the traction rows (the last rows,
            // rebuilt after every replan) are not rotations of fixed rows, so
            // with them a replan rebuilds `C` and the solver reloads it
            return;
        }
        let (m, steps, masses) = (self.rows.len(), self.steps, self.masses);
        let t = &self.turn;
        let first = (0..2 * masses * steps)
            .map(|col| t.first[col % steps])
            .collect();
        let rows = RowTurn::new(m, 2 * masses * steps, first, |r, col| {
            let (j, a, k) = (col / (2 * steps), (col / steps) % 2, col % steps);
            let Some((v, _)) = t.directions[r] else {
                return (0.0, 0.0);
            };
            let term = t.terms[j * m + r];
            let e = term.scale * t.u[(j * steps + k) * m + r] - term.base * t.w[k * m + r];
            if a == 0 {
                (v[0] * e, -v[1] * e)
            } else {
                (v[1] * e, v[0] * e)
            }
        });
        self.turn.rows = Some(rows);
        self.turn.u = Vec::new();
        self.turn.w = Vec::new();
    }
}
