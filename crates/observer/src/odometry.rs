//! Wheel odometry: the ground-frame origin's planar pose integrated from base twists.

use omnimpc_model::BaseTwist;

/// Planar pose of the robot's ground frame (`base_footprint`) in the world
/// (odometry) frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanarPose {
    /// Position of the ground frame's origin, world frame, m.
    pub position_m: [f64; 2],
    /// Yaw, rad, unwrapped (continuous over turns).
    pub yaw_rad: f64,
}

/// Rotate `v` by `angle_rad` counter-clockwise.
pub(crate) fn rotate(v: [f64; 2], angle_rad: f64) -> [f64; 2] {
    let (s, c) = angle_rad.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

impl PlanarPose {
    /// The pose after moving with the constant base-frame twist `twist` for `dt_s`:
    /// the exact exponential on SE(2) (a straight line or a circular arc).
    pub fn advanced(&self, twist: &BaseTwist, dt_s: f64) -> Self {
        let turn = twist.wz_rad_s * dt_s;
        // sin(turn)/turn and (1 - cos(turn))/turn, with their series near 0.
        let (sinc, versc) = if turn.abs() > 1e-4 {
            (turn.sin() / turn, (1.0 - turn.cos()) / turn)
        } else {
            let t2 = turn * turn;
            (
                1.0 - t2 / 6.0 + t2 * t2 / 120.0,
                turn / 2.0 - turn * t2 / 24.0,
            )
        };
        let (vx, vy) = (twist.vx_m_s * dt_s, twist.vy_m_s * dt_s);
        let local = [sinc * vx - versc * vy, versc * vx + sinc * vy];
        let world = rotate(local, self.yaw_rad);
        Self {
            position_m: [self.position_m[0] + world[0], self.position_m[1] + world[1]],
            yaw_rad: self.yaw_rad + turn,
        }
    }
}

/// The mean of two twists (the odometry integrates the mean of the previous and
/// the current reading over the interval between them).
pub(crate) fn mean_twist(a: &BaseTwist, b: &BaseTwist) -> BaseTwist {
    BaseTwist {
        vx_m_s: 0.5 * (a.vx_m_s + b.vx_m_s),
        vy_m_s: 0.5 * (a.vy_m_s + b.vy_m_s),
        wz_rad_s: 0.5 * (a.wz_rad_s + b.wz_rad_s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_circle_in_one_step() {
        // vx = 1 m/s, wz = pi/2 rad/s for 1 s: a quarter circle of radius 2/pi.
        let r = 2.0 / std::f64::consts::PI;
        let twist = BaseTwist {
            vx_m_s: 1.0,
            vy_m_s: 0.0,
            wz_rad_s: std::f64::consts::FRAC_PI_2,
        };
        let p = PlanarPose::default().advanced(&twist, 1.0);
        assert!((p.position_m[0] - r).abs() < 1e-12);
        assert!((p.position_m[1] - r).abs() < 1e-12);
        assert!((p.yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }

    #[test]
    fn series_branch_matches_closed_form_at_the_switch() {
        let twist = BaseTwist {
            vx_m_s: 0.4,
            vy_m_s: -0.3,
            wz_rad_s: 1.0,
        };
        let start = PlanarPose {
            position_m: [1.0, 2.0],
            yaw_rad: 0.7,
        };
        let a = start.advanced(&twist, 0.99e-4);
        let b = start.advanced(&twist, 1.01e-4);
        // Both are exact to rounding: compare the displacement per unit time.
        for k in 0..2 {
            let da = (a.position_m[k] - start.position_m[k]) / 0.99e-4;
            let db = (b.position_m[k] - start.position_m[k]) / 1.01e-4;
            assert!((da - db).abs() < 1e-6, "{da} {db}");
        }
    }
}
