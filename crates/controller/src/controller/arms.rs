//! The planned offset of the upper body's CoM caused by the arms (a gesture
//! known ahead), copied into storage allocated with the controller (room
//! for the horizon).

use super::Controller;
use crate::ControllerError;

impl Controller {
    /// Tell the MPC how the arms will move the upper body's centre of mass:
    /// `offsets_m[k]` = `[x, y]`, m, in the base frame at sample `k` of the
    /// horizon (`(k + 1) T` after this cycle, `T` =
    /// `horizon.sampling_period_s`), the offset of the upper body's CoM from
    /// its position with the arms at rest (where the leg kinematics put it).
    /// A shorter list holds its last sample; an empty one is no offset (the
    /// default). The prediction of the CoP and its rows take the offset and
    /// its second difference into account (docs/math.md §4); the leg's
    /// reach box stays on the legs' `c - b` alone. It stays in effect until
    /// the next call: a caller whose gesture moves sets it every cycle. Up
    /// to `horizon.steps` samples, every value finite; on an error the
    /// offsets in effect are kept. Copies into storage allocated at
    /// construction: allocates nothing.
    pub fn set_arm_offsets(&mut self, offsets_m: &[[f64; 2]]) -> Result<(), ControllerError> {
        let steps = self.arm_offsets.capacity();
        if offsets_m.len() > steps {
            return Err(ControllerError::Config {
                key: "arm offsets length".into(),
                problem: format!(
                    "{} samples: give 0 to {steps} (horizon.steps)",
                    offsets_m.len()
                ),
            });
        }
        for (k, d) in offsets_m.iter().enumerate() {
            for (axis, v) in ["x_m", "y_m"].iter().zip(d) {
                if !v.is_finite() {
                    return Err(ControllerError::Config {
                        key: format!("arm offset sample {k} {axis}"),
                        problem: format!("{v} is not finite"),
                    });
                }
            }
        }
        self.planner
            .set_upper_body_offsets(offsets_m)
            .map_err(|source| ControllerError::Formulation {
                problem: "arm offsets",
                source,
            })?;
        self.arm_offsets.clear();
        self.arm_offsets.extend_from_slice(offsets_m);
        Ok(())
    }

    /// The arm offsets in effect, as last given (empty: none).
    pub fn arm_offsets(&self) -> &[[f64; 2]] {
        &self.arm_offsets
    }
}
