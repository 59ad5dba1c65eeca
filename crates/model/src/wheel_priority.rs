//! Which part of a base twist yields when the wheels cannot give all of it
//! (docs/math.md §11): the best feasible twist under a stated priority.

use serde::{Deserialize, Serialize};

use crate::omniwheel::{BaseTwist, OmniwheelKinematics};

/// What keeps its value when a twist asks more than the wheel-speed limit.
/// The part that yields is scaled, never rotated: the linear velocity keeps
/// its direction (no sideways drift the twist did not ask for).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WheelPriority {
    /// The yaw rate is kept (scaled only if it alone exceeds the limit); the
    /// linear velocity is scaled down to what the wheels leave. Default.
    #[default]
    YawFirst,
    /// The linear velocity is kept (scaled only if it alone exceeds the
    /// limit); the yaw rate is scaled down to what the wheels leave.
    LinearFirst,
    /// The whole twist is scaled by one factor.
    Uniform,
}

/// The largest `s` in `[0, 1]` with `|s * part_i + fixed_i| <= limit` for
/// every wheel, given `|fixed_i| <= limit`.
fn largest_scale(part: [f64; 3], fixed: [f64; 3], limit: f64) -> f64 {
    let mut s = 1.0f64;
    for (p, c) in part.into_iter().zip(fixed) {
        if p > 0.0 {
            s = s.min((limit - c) / p);
        } else if p < 0.0 {
            s = s.min((limit + c) / -p);
        }
    }
    s.clamp(0.0, 1.0)
}

impl OmniwheelKinematics {
    /// The twist nearest `twist` whose wheel speeds stay within
    /// `limit_rad_s` (> 0), the part `priority` does not keep scaled down;
    /// `twist` itself when it is feasible. A non-finite or non-positive limit
    /// gives the zero twist.
    pub fn feasible_twist(
        &self,
        twist: &BaseTwist,
        limit_rad_s: f64,
        priority: WheelPriority,
    ) -> BaseTwist {
        if !(limit_rad_s > 0.0 && limit_rad_s.is_finite()) {
            return BaseTwist::default();
        }
        let linear = self.wheel_speeds(&BaseTwist {
            wz_rad_s: 0.0,
            ..*twist
        });
        let yaw = self.wheel_speeds(&BaseTwist {
            wz_rad_s: twist.wz_rad_s,
            ..BaseTwist::default()
        });
        let zero = [0.0; 3];
        let (kept_linear, kept_yaw) = match priority {
            WheelPriority::YawFirst => {
                let y = largest_scale(yaw, zero, limit_rad_s);
                let fixed = yaw.map(|w| y * w);
                (largest_scale(linear, fixed, limit_rad_s), y)
            }
            WheelPriority::LinearFirst => {
                let l = largest_scale(linear, zero, limit_rad_s);
                let fixed = linear.map(|w| l * w);
                (l, largest_scale(yaw, fixed, limit_rad_s))
            }
            WheelPriority::Uniform => {
                let both = [0, 1, 2].map(|i| linear[i] + yaw[i]);
                let s = largest_scale(both, zero, limit_rad_s);
                (s, s)
            }
        };
        BaseTwist {
            vx_m_s: kept_linear * twist.vx_m_s,
            vy_m_s: kept_linear * twist.vy_m_s,
            wz_rad_s: kept_yaw * twist.wz_rad_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric three-wheel base: drive directions at 90° to the contact
    /// rays, contacts 0.2 m from the origin, wheel radius 0.1 m.
    fn base() -> OmniwheelKinematics {
        let mut k = [[0.0; 3]; 3];
        for (i, row) in k.iter_mut().enumerate() {
            let theta = (i as f64) * 2.0 * std::f64::consts::PI / 3.0;
            let (s, c) = theta.sin_cos();
            // t = (-sin, cos): speed = (-s vx + c vy + 0.2 wz) / 0.1
            *row = [-s / 0.1, c / 0.1, 0.2 / 0.1];
        }
        OmniwheelKinematics {
            twist_to_wheels: k,
            wheels_to_twist: [[0.0; 3]; 3],
            radius_m: 0.1,
        }
    }

    fn twist(vx: f64, vy: f64, wz: f64) -> BaseTwist {
        BaseTwist {
            vx_m_s: vx,
            vy_m_s: vy,
            wz_rad_s: wz,
        }
    }

    #[test]
    fn a_feasible_twist_is_kept() {
        let t = twist(0.1, 0.05, 0.2);
        for p in [
            WheelPriority::YawFirst,
            WheelPriority::LinearFirst,
            WheelPriority::Uniform,
        ] {
            assert_eq!(base().feasible_twist(&t, 10.0, p), t);
        }
    }

    #[test]
    fn each_priority_scales_the_part_it_does_not_keep() {
        // vx = 0.6 drives wheel 1 at -0.6 sin(120°)/0.1 = -5.196 and wheel 2
        // at +5.196; wz = 1 adds 2 to each: wheel 2 at 7.196 > 6.
        let b = base();
        let t = twist(0.6, 0.0, 1.0);
        let s120 = (2.0 * std::f64::consts::PI / 3.0).sin();
        // yaw first: wheel 2 needs l * 0.6 * s120 / 0.1 + 2 <= 6
        let y = b.feasible_twist(&t, 6.0, WheelPriority::YawFirst);
        let l = 4.0 / (6.0 * s120);
        assert!(
            (y.vx_m_s - 0.6 * l).abs() < 1e-12 && y.vy_m_s == 0.0,
            "{y:?}"
        );
        assert_eq!(y.wz_rad_s, 1.0);
        // linear first: 5.196 + 2 wz <= 6
        let x = b.feasible_twist(&t, 6.0, WheelPriority::LinearFirst);
        assert_eq!((x.vx_m_s, x.vy_m_s), (0.6, 0.0));
        assert!(
            (x.wz_rad_s - (6.0 - 6.0 * s120) / 2.0).abs() < 1e-12,
            "{x:?}"
        );
        // uniform: s * 7.196 = 6
        let u = b.feasible_twist(&t, 6.0, WheelPriority::Uniform);
        let s = 6.0 / (6.0 * s120 + 2.0);
        assert!((u.vx_m_s - 0.6 * s).abs() < 1e-12 && (u.wz_rad_s - s).abs() < 1e-12);
        for v in [y, x, u] {
            let w = b.wheel_speeds(&v);
            assert!(w.iter().all(|w| w.abs() <= 6.0 + 1e-9), "{w:?}");
        }
    }

    #[test]
    fn a_kept_part_beyond_the_limit_alone_is_scaled_and_the_other_stops() {
        let b = base();
        let y = b.feasible_twist(&twist(0.3, 0.0, 5.0), 6.0, WheelPriority::YawFirst);
        assert_eq!((y.vx_m_s, y.wz_rad_s), (0.0, 3.0));
        let bad = b.feasible_twist(&twist(0.3, 0.0, 5.0), f64::NAN, WheelPriority::Uniform);
        assert_eq!(bad, BaseTwist::default());
    }
}
