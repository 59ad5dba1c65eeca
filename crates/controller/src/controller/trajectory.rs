//! The previewed reference: a reference per horizon sample, copied into
//! storage allocated with the controller (room for the horizon).

use omnimpc_qp_formulation::Reference;

use super::Controller;
use crate::ControllerError;

/// The samples of a previewed reference (empty: the constant reference).
#[derive(Clone, Debug)]
pub(super) struct Trajectory {
    samples: Vec<Reference>,
}

impl Trajectory {
    /// Room for `steps` samples (the horizon).
    pub(super) fn with_capacity(steps: usize) -> Self {
        Self {
            samples: Vec::with_capacity(steps),
        }
    }

    pub(super) fn samples(&self) -> &[Reference] {
        &self.samples
    }

    /// The reference per sample the planner gets: these samples, or
    /// `constant` as a preview of one sample.
    pub(super) fn preview<'a>(&'a self, constant: &'a Reference) -> &'a [Reference] {
        match self.samples() {
            [] => std::slice::from_ref(constant),
            samples => samples,
        }
    }

    pub(super) fn clear(&mut self) {
        self.samples.clear();
    }
}

/// `v` if finite, else the error naming `what` of sample `k`.
fn finite(v: f64, k: usize, what: &str) -> Result<(), ControllerError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ControllerError::Config {
            key: format!("trajectory sample {k} {what}"),
            problem: format!("{v} is not finite"),
        })
    }
}

impl Controller {
    /// Track a previewed reference: `samples[k]` is the reference at sample
    /// `k` of the horizon, `(k + 1) T` after this cycle (`T` =
    /// `horizon.sampling_period_s`); a shorter trajectory holds its last
    /// sample. Each sample's velocity is in the base frame at that sample,
    /// its position target (if any, with `weights.position_tracking > 0`) in
    /// the world frame. The trajectory stays in effect until the next
    /// `set_trajectory`, [`set_velocity_reference`](Self::set_velocity_reference)
    /// or [`set_position_target`](Self::set_position_target): a caller that
    /// follows a path sets it every cycle. Between 1 and `horizon.steps`
    /// samples, every value finite; on an error the reference in effect is
    /// kept. Copies into storage allocated at construction: allocates
    /// nothing.
    pub fn set_trajectory(&mut self, samples: &[Reference]) -> Result<(), ControllerError> {
        let steps = self.trajectory.samples.capacity();
        if samples.is_empty() || samples.len() > steps {
            return Err(ControllerError::Config {
                key: "trajectory length".into(),
                problem: format!(
                    "{} samples: give 1 to {steps} (horizon.steps)",
                    samples.len()
                ),
            });
        }
        for (k, s) in samples.iter().enumerate() {
            finite(s.velocity_m_s[0], k, "vx_m_s")?;
            finite(s.velocity_m_s[1], k, "vy_m_s")?;
            finite(s.yaw_rate_rad_s, k, "wz_rad_s")?;
            if let Some([x, y]) = s.position_m {
                finite(x, k, "x_m")?;
                finite(y, k, "y_m")?;
            }
        }
        self.trajectory.samples.clear();
        self.trajectory.samples.extend_from_slice(samples);
        self.reference = samples[0];
        Ok(())
    }

    /// The previewed reference in effect (empty when the reference is
    /// constant: [`reference`](Self::reference)).
    pub fn trajectory(&self) -> &[Reference] {
        self.trajectory.samples()
    }
}
