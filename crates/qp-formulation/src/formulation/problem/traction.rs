//! The traction rows of the balanced problem (docs/formulation.md "Traction
//! rows"): per wheel `i` and sample `k` of the first
//! `limits.traction_samples`, `+-f_i - mu' N_i <= s W` with `mu' =
//! traction_mu - traction_margin`, both sides divided by the normal load
//! `W = M g_n`:
//!
//! - `f_i = c_i . (sum_j m_j a_j - M g_h)` the wheel's traction along its
//!   drive direction ([`omnimpc_model::TractionModel::split`], the yaw
//!   torque left out), `a_j` the planned accelerations, `g_h` the slope's
//!   gravity in the ground plane;
//! - `N_i = W (beta_i . (D - b) + alpha_i)` the wheel's share of the load by
//!   the barycentric coordinates of the planned CoP `D` in the wheel triangle.
//!
//! `c_i` and `beta_i` live in the base frame and turn with the yaw plan;
//! the rows are the last of `C`, outside the in-place yaw replan of
//! [`turn`](super::turn) (their two directions do not fit its one-direction
//! entries): [`rebuild_traction_rows`](MpcProblem::rebuild_traction_rows)
//! rewrites them after it, and their right-hand sides are evaluated here
//! rather than by a [`BoundRecipe`](super::BoundRecipe) (eight terms).

use super::{MpcProblem, Quantity, Row, rotate};

/// What the traction rows need (balanced problem with `limits.traction_mu > 0`).
#[derive(Clone, Debug)]
pub(super) struct TractionPart {
    /// Index of the first traction row (they are the last rows of `C`).
    pub(super) first_row: usize,
    /// The traction's slack (one, shared), in units of the normal load.
    pub(super) slack: usize,
    /// Per wheel, `c_i` (base frame): traction per newton of ground force.
    split: [[f64; 2]; 3],
    /// Per wheel, `(beta_x, beta_y, alpha)` of its barycentric coordinate.
    barycentric: [[f64; 3]; 3],
    /// `mu' = traction_mu - traction_margin`.
    cap: f64,
    /// The normal gravity `g_n` of the construction, m/s² (the rows'
    /// coefficients are built with `C`).
    gravity_n: f64,
    /// `limits.traction_keeps_hold`.
    keeps_hold: bool,
    /// Per traction sample, whether this cycle's rows that hold the robot
    /// against the slope are released: standing still in the current
    /// posture needs more than the cap.
    hold_released: Vec<bool>,
    /// Per traction sample and wheel, the traction standing still needs
    /// (units of the normal load, signed along the wheel's drive direction).
    hold_traction: Vec<[f64; 3]>,
}

impl TractionPart {
    pub(super) fn new(
        model: &omnimpc_model::TractionModel,
        limits: &crate::settings::LimitSettings,
        first_row: usize,
        slack: usize,
        gravity_n: f64,
        samples: usize,
    ) -> Self {
        Self {
            first_row,
            slack,
            split: model.split.map(|r| [r[0], r[1]]),
            barycentric: model.barycentric,
            cap: limits.traction_mu - limits.traction_margin,
            gravity_n,
            keeps_hold: limits.traction_keeps_hold,
            hold_released: vec![false; samples],
            hold_traction: vec![[0.0; 3]; samples],
        }
    }

    /// Whether this cycle released the hold-direction rows of a sample
    /// (`limits.traction_keeps_hold`).
    pub(super) fn hold_released(&self) -> bool {
        self.hold_released.iter().any(|&r| r)
    }
}

/// The traction rows of samples `0..samples`: per sample, per wheel, `+` then `-`.
pub(super) fn traction_rows(samples: usize) -> impl Iterator<Item = Row> {
    (0..samples).flat_map(|k| (0..3).flat_map(move |w| (0..2).map(move |s| Row::Traction(w, s, k))))
}

impl TractionPart {
    /// Take `gravity_n` (this cycle's normal gravity, m/s²) for the rows'
    /// normal load `M g_n`; whether it moved by more than a millionth, so
    /// that the rows' coefficients must be rewritten (on a slope the load is
    /// `M g cos(slope)`, not the construction's).
    pub(super) fn set_normal_gravity(&mut self, gravity_n: f64) -> bool {
        let moved =
            (gravity_n - self.gravity_n).abs() > 1e-6 * self.gravity_n.abs() && gravity_n > 0.0;
        if moved {
            self.gravity_n = gravity_n;
        }
        moved
    }
}

impl MpcProblem {
    /// The coefficient row of traction row `(wheel, sign, k)` (yaw plan in
    /// use) added to `row`; returns the slack.
    pub(super) fn traction_row(
        &self,
        wheel: usize,
        sign: usize,
        k: usize,
        row: &mut [f64],
    ) -> usize {
        let Some(t) = &self.traction else {
            return 0;
        };
        let s = if sign == 0 { 1.0 } else { -1.0 };
        let (c, b) = self.traction_directions(t, wheel, k);
        let load = self.total_mass_kg;
        for a in 0..2 {
            for j in 0..self.masses {
                let scale = s * self.mass_kg[j] * c[a] / load;
                self.add_mass(row, Quantity::Acceleration, j, a, k, scale);
            }
            self.add_cop(row, a, k, -t.cap * b[a]);
            self.add_mass(row, Quantity::Position, 0, a, k, t.cap * b[a]);
        }
        row[t.slack] = -1.0;
        t.slack
    }

    /// `c_i` (divided by `g_n`: the rows are per unit of `M g_n` and the
    /// accelerations per kilogram) and `beta_i` of `wheel` rotated by the
    /// planned yaw at sample `k`.
    fn traction_directions(
        &self,
        t: &TractionPart,
        wheel: usize,
        k: usize,
    ) -> ([f64; 2], [f64; 2]) {
        let rot = |v: [f64; 2]| rotate(self.plan_cos[k], self.plan_sin[k], v);
        let c = rot(t.split[wheel]).map(|v| v / t.gravity_n);
        let bary = t.barycentric[wheel];
        (c, rot([bary[0], bary[1]]))
    }

    /// Rewrite the traction rows of `C` for the yaw plan in use (after an
    /// in-place replan that leaves them out); notes in `pattern_changed`
    /// whether an entry turned zero or nonzero. Allocates nothing.
    pub(super) fn rebuild_traction_rows(&mut self) {
        let Some(first) = self.traction.as_ref().map(|t| t.first_row) else {
            return;
        };
        let n = self.qp.n();
        let mut row = std::mem::take(&mut self.row_scratch);
        let mut moved = false;
        for r in first..self.rows.len() {
            let Row::Traction(wheel, sign, k) = self.rows[r] else {
                continue;
            };
            let line = &mut row[..n];
            line.iter_mut().for_each(|v| *v = 0.0);
            let slack = self.traction_row(wheel, sign, k, line);
            for block in 0..2 * self.masses {
                for col in block * self.steps..=block * self.steps + k {
                    let entry = &mut self.qp.constraints[(r, col)];
                    moved |= (*entry == 0.0) != (line[col] == 0.0);
                    *entry = line[col];
                }
            }
            self.qp.constraints[(r, slack)] = line[slack];
            line[slack] = 0.0;
        }
        row[..n].iter_mut().for_each(|v| *v = 0.0);
        self.row_scratch = row;
        self.pattern_changed |= moved;
    }

    /// Per traction sample, the traction standing still needs (the ground
    /// force `-M g_h` split over the wheels by the planned yaw) and whether
    /// the current posture can give it within the cap: the CoP of the
    /// masses where they are now, at rest, with the slope's offset
    /// `S g_h / (M g_n)`. When it cannot, meeting the rows means
    /// accelerating downhill, which their few samples do not see run away:
    /// the rows that hold the robot against the slope are released
    /// (`limits.traction_keeps_hold`, docs/formulation.md "Traction rows").
    fn update_hold(&mut self) {
        let Some(mut t) = self.traction.take() else {
            return;
        };
        let mut posture = self.cop_offset_m;
        for j in 1..self.masses {
            for (a, p) in posture.iter_mut().enumerate() {
                *p += self.cop_position[j] * (self.x0[2 * j + a][0] - self.x0[a][0]);
            }
        }
        for k in 0..t.hold_released.len() {
            let mut released = false;
            for wheel in 0..3 {
                let (c, b) = self.traction_directions(&t, wheel, k);
                // `c` is per unit of `M g_n`: the wheel's share of `-M g_h`
                let f = -(c[0] * self.gravity_h[0] + c[1] * self.gravity_h[1]);
                t.hold_traction[k][wheel] = f;
                let share = b[0] * posture[0] + b[1] * posture[1] + t.barycentric[wheel][2];
                // (a CoP outside the triangle gives the wheel no load)
                released |= f.abs() > t.cap * share.max(0.0);
            }
            t.hold_released[k] = t.keeps_hold && released;
        }
        self.traction = Some(t);
    }

    /// The traction rows' right-hand sides from this cycle's free responses
    /// (after [`update_bounds`](Self::update_bounds)).
    pub(super) fn update_traction_bounds(&mut self) {
        self.update_hold();
        let Some(t) = &self.traction else {
            return;
        };
        let steps = self.steps;
        for r in t.first_row..self.rows.len() {
            let Row::Traction(wheel, sign, k) = self.rows[r] else {
                continue;
            };
            let s = if sign == 0 { 1.0 } else { -1.0 };
            let (c, b) = self.traction_directions(t, wheel, k);
            let alpha = t.barycentric[wheel][2];
            if t.hold_released[k] && s * t.hold_traction[k][wheel] > 0.0 {
                self.qp.upper[r] = f64::INFINITY;
                continue;
            }
            let mut upper = t.cap * alpha;
            for a in 0..2 {
                let mut force = -self.total_mass_kg * self.gravity_h[a];
                for j in 0..self.masses {
                    force += self.mass_kg[j] * self.free_of(Quantity::Acceleration, j, a, k);
                }
                let relative_cop =
                    self.cop_free[a * steps + k] - self.free_of(Quantity::Position, 0, a, k);
                upper += t.cap * b[a] * relative_cop - s * c[a] * force / self.total_mass_kg;
            }
            self.qp.upper[r] = upper;
        }
    }
}
