//! A known motion of the upper body's centre of mass (the arms' gesture):
//! the planned offset `d_k` of the top mass's CoM from where the leg
//! kinematics put it, per sample of the horizon. It is not a decision
//! variable: `d_k` and its second difference add a known term to the CoP's
//! free response (the CoP rows and the CoP-centring objective) and to the
//! decoded plan's CoP (docs/math.md §4, "A known offset of the upper body").

use super::super::types::FormulationError;
use super::MpcProblem;

impl MpcProblem {
    /// The planned offset of the upper body's CoM over the horizon:
    /// `offsets_m[k]` = `[x, y]`, m, in the base frame at sample `k`
    /// (`(k + 1) T` from now), of the top mass's CoM relative to where the
    /// leg kinematics put it (the arms at rest). A shorter list holds its
    /// last sample; an empty one is no offset. Taken into account from the
    /// next [`update`](Self::update) on, until replaced. Up to `N` samples,
    /// each finite, and a model with an upper body (two masses or more); on
    /// an error the offsets in effect are kept. Copies into storage
    /// allocated with the problem: allocates nothing.
    pub fn set_upper_body_offsets(
        &mut self,
        offsets_m: &[[f64; 2]],
    ) -> Result<(), FormulationError> {
        if offsets_m.len() > self.steps {
            return Err(FormulationError::InvalidInput {
                field: "upper body offsets",
                detail: format!(
                    "{} samples: give 0 to {} (the horizon)",
                    offsets_m.len(),
                    self.steps
                ),
            });
        }
        if !offsets_m.is_empty() && self.masses < 2 {
            return Err(FormulationError::InvalidInput {
                field: "upper body offsets",
                detail: "the one-mass model has no upper body to offset".into(),
            });
        }
        for (k, d) in offsets_m.iter().enumerate() {
            if !(d[0].is_finite() && d[1].is_finite()) {
                return Err(FormulationError::InvalidInput {
                    field: "upper body offsets",
                    detail: format!("sample {k} = {d:?} is not finite"),
                });
            }
        }
        self.arm_active = !offsets_m.is_empty();
        let last = offsets_m.last().copied().unwrap_or([0.0; 2]);
        for (k, slot) in self.arm_offsets_m.iter_mut().enumerate() {
            *slot = offsets_m.get(k).copied().unwrap_or(last);
        }
        Ok(())
    }

    /// The upper-body offsets in effect, one per sample (held last sample;
    /// zeros without offsets), base frame at each sample, m.
    pub fn upper_body_offsets(&self) -> &[[f64; 2]] {
        &self.arm_offsets_m
    }

    /// This cycle's CoP term of the offsets (horizon frame) into
    /// `arm_cop_m`, added to the CoP's free response: with the offset `d_k`
    /// turned by the sample's planned yaw, `w_p d_k + w_a d''_k` (the top
    /// mass's CoP weights, `d''_k` the second difference over the sampling
    /// period: central inside the horizon, the held last sample after it,
    /// and at the first sample that of the second). Nothing without offsets,
    /// so the nominal problem is unchanged bit for bit. Allocates nothing.
    pub(super) fn add_upper_body_offsets(&mut self) {
        if !self.arm_active {
            return;
        }
        let n = self.steps;
        let top = self.masses - 1;
        let (w_p, w_a) = (self.cop_position[top], self.cop_acceleration[top]);
        let turned = |k: usize| {
            let d = self.arm_offsets_m[k.min(n - 1)];
            let (c, s) = (self.plan_cos[k.min(n - 1)], self.plan_sin[k.min(n - 1)]);
            [c * d[0] - s * d[1], s * d[0] + c * d[1]]
        };
        let t2 = self.period_s * self.period_s;
        let second = |k: usize| {
            // the first sample has no sample before it in the horizon: the
            // second difference of the next one
            let k = if n >= 2 { k.max(1) } else { k };
            let (before, at, after) = (turned(k.saturating_sub(1)), turned(k), turned(k + 1));
            [0, 1].map(|a| (after[a] - 2.0 * at[a] + before[a]) / t2)
        };
        for k in 0..n {
            let (d, dd) = (turned(k), second(k));
            let term = [0, 1].map(|a| w_p * d[a] + w_a * dd[a]);
            self.arm_cop_m[k] = term;
            for (a, t) in term.iter().enumerate() {
                self.cop_free[a * n + k] += t;
            }
        }
    }
}
