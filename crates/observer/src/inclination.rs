//! Inclination of the base from the IMU (complementary filter of gyro and
//! accelerometer), split into the ground slope (slow part) and the tilt about
//! an edge (fast part).
//!
//! The filter keeps the world's "up" direction expressed in the base frame as
//! a unit vector `u`. The gyro rotates it (`u' = u x omega`, integrated exactly
//! for a constant rate); the accelerometer, once the base's own acceleration
//! is removed, measures it (`f - R^T a = -R^T g = |g| u`) and pulls the
//! gyro-integrated `u` towards it with the time constant
//! `accelerometer_time_constant_s`.
//!
//! The inclination is then the *lean vector* `lambda`: the horizontal direction
//! towards which the base's z axis leans, times the lean angle. For the small
//! angles at stake (a 5° slope, a tilt of a few degrees) slope and tilt add as
//! lean vectors; the slope is a property of the ground, so it is low-passed in
//! the world frame, and the tilt is the remainder in the base's yaw frame.
//!
//! The slope's low-pass adapts to what the physics allows: frozen while the
//! base rotates about a horizontal axis (a tilt in progress), slow while a tilt
//! is plausible (a recent rotation, or the model's CoP near an edge), fast once
//! the gyro has been quiet long enough that no unsupported tilt could persist
//! and the CoP is well inside the support triangle: the base then stands on its
//! three wheels and its inclination is the ground's.

use omnimpc_model::TriangleEdge;

use crate::odometry::rotate;

/// Cross product.
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// `v` scaled to unit length (`None` if its length is not finite or below 1e-9).
pub(crate) fn normalized(v: [f64; 3]) -> Option<[f64; 3]> {
    let n = norm(v);
    (n > 1e-9 && n.is_finite()).then(|| [v[0] / n, v[1] / n, v[2] / n])
}

/// Rotate `v` by the angle `|w|` about the axis `w / |w|` (Rodrigues).
fn rotate_by(v: [f64; 3], w: [f64; 3]) -> [f64; 3] {
    let angle = norm(w);
    if angle < 1e-12 {
        let c = cross(w, v);
        return [v[0] + c[0], v[1] + c[1], v[2] + c[2]];
    }
    let k = [w[0] / angle, w[1] / angle, w[2] / angle];
    let (s, c) = angle.sin_cos();
    let kxv = cross(k, v);
    let kv = dot(k, v);
    [
        v[0] * c + kxv[0] * s + k[0] * kv * (1.0 - c),
        v[1] * c + kxv[1] * s + k[1] * kv * (1.0 - c),
        v[2] * c + kxv[2] * s + k[2] * kv * (1.0 - c),
    ]
}

/// The lean vector of the base for the world's up direction `up` in the base frame.
pub(crate) fn lean_of_up(up: [f64; 3]) -> [f64; 2] {
    let horizontal = (up[0] * up[0] + up[1] * up[1]).sqrt();
    if horizontal < 1e-12 {
        return [0.0, 0.0];
    }
    let angle = horizontal.atan2(up[2]);
    [-up[0] / horizontal * angle, -up[1] / horizontal * angle]
}

/// The world's up direction in the base frame for a lean vector (inverse of [`lean_of_up`]).
pub(crate) fn up_of_lean(lean: [f64; 2]) -> [f64; 3] {
    let angle = (lean[0] * lean[0] + lean[1] * lean[1]).sqrt();
    if angle < 1e-15 {
        return [0.0, 0.0, 1.0];
    }
    let s = angle.sin() / angle;
    [-lean[0] * s, -lean[1] * s, angle.cos()]
}

/// Output of one inclination update.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct InclinationOutput {
    pub inclination_lean_world: [f64; 2],
    pub slope_lean_world: [f64; 2],
    pub tilt_lean_base: [f64; 2],
    /// (lifted wheel, normal, psi >= 0, psi') of the best-matching edge.
    pub edge: (usize, [f64; 2], f64, f64),
    pub slope_drift_rad_s: f64,
    pub slope_frozen: bool,
    /// The fast slope filter was used this cycle.
    pub slope_fast: bool,
    /// The low-passed horizontal gyro rate's magnitude, rad/s.
    pub filtered_rate_rad_s: f64,
    pub accelerometer_gated: bool,
}

/// The complementary filter's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct InclinationFilter {
    /// World up direction in the base frame (unit).
    up: [f64; 3],
    /// Slope lean vector, world frame, rad.
    slope_lean_world: [f64; 2],
    /// Last accepted gyro reading, rad/s.
    last_gyro: [f64; 3],
    /// Horizontal gyro rate (base frame x, y), low-passed over `slope_quiet_time_s`, rad/s.
    filtered_rate: [f64; 2],
    /// How long the filtered rate has been below the quiet rate, s (capped).
    quiet_for_s: f64,
    /// The slope when the rate freeze last let go, and the time since, s
    /// (`None` once `slope_rollback_s` has passed or the fast filter ran).
    since_unfrozen: Option<([f64; 2], f64)>,
    /// The rate freeze held the slope last update.
    was_frozen: bool,
    /// The innovation gate is armed (the accelerometer agreed with the
    /// attitude since the last (re)initialisation or timeout), and how long
    /// it has rejected the accelerometer in a row, s.
    innovation_armed: bool,
    innovation_gated_s: f64,
    /// The accelerometer's direction low-passed over
    /// `innovation_time_constant_s` (unit after normalising), what the gate
    /// compares with the attitude.
    innovation_direction: Option<[f64; 3]>,
    edges: [TriangleEdge; 3],
    gravity_m_s2: f64,
}

/// Settings the filter needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct InclinationSettings {
    pub accelerometer_time_constant_s: f64,
    pub accelerometer_gate_m_s2: f64,
    pub slope_time_constant_s: f64,
    pub slope_freeze_rate_rad_s: f64,
    pub slope_fast_time_constant_s: f64,
    pub slope_quiet_rate_rad_s: f64,
    pub slope_quiet_time_s: f64,
    pub slope_fast_min_cop_margin_m: f64,
    pub slope_rollback_s: f64,
    pub innovation_gate_rad: f64,
    pub innovation_max_gate_s: f64,
    pub innovation_time_constant_s: f64,
}

impl InclinationFilter {
    pub(crate) fn new(edges: [TriangleEdge; 3], gravity_m_s2: f64) -> Self {
        Self {
            up: [0.0, 0.0, 1.0],
            slope_lean_world: [0.0; 2],
            last_gyro: [0.0; 3],
            filtered_rate: [0.0; 2],
            quiet_for_s: 0.0,
            since_unfrozen: None,
            was_frozen: false,
            innovation_armed: false,
            innovation_gated_s: 0.0,
            innovation_direction: None,
            edges,
            gravity_m_s2,
        }
    }

    /// The slope lean vector, world frame, rad.
    pub(crate) fn slope_lean_world(&self) -> [f64; 2] {
        self.slope_lean_world
    }

    /// The world's up direction in the base frame (unit; as of the last update).
    pub(crate) fn up(&self) -> [f64; 3] {
        self.up
    }

    /// The whole inclination of the base as a lean vector in the base frame, rad
    /// (as of the last update).
    pub(crate) fn lean_base(&self) -> [f64; 2] {
        lean_of_up(self.up)
    }

    /// The smallest distance of `point` (base yaw frame, relative to the base
    /// mass) to the support triangle's edge lines, positive inside, m.
    pub(crate) fn support_margin_m(&self, point: [f64; 2]) -> f64 {
        self.edges
            .iter()
            .map(|e| -e.signed_distance(point))
            .fold(f64::INFINITY, f64::min)
    }

    /// Restart from the gyro reading (`None`: zero) and either a known slope
    /// lean (world frame) or the specific force reading's own inclination. The
    /// attitude is the known slope's when `attitude_from_slope` (the robot is
    /// then assumed on its three wheels: one noisy accelerometer sample must not
    /// look like a tilt), else the reading's (`None`: level). The robot being
    /// assumed at rest on its three wheels, the gyro counts as quiet already
    /// when its reading is below `quiet_rate_rad_s` (the fast slope filter may
    /// then be used from the next frame on).
    pub(crate) fn initialize(
        &mut self,
        specific_force: Option<[f64; 3]>,
        gyro: Option<[f64; 3]>,
        slope_lean_world: Option<[f64; 2]>,
        attitude_from_slope: bool,
        yaw_rad: f64,
        settings: &InclinationSettings,
    ) {
        self.up = match (slope_lean_world, specific_force) {
            (Some(slope), _) if attitude_from_slope => up_of_lean(rotate(slope, -yaw_rad)),
            (_, Some(f)) if norm(f) > 1e-6 => {
                let n = norm(f);
                [f[0] / n, f[1] / n, f[2] / n]
            }
            _ => [0.0, 0.0, 1.0],
        };
        self.last_gyro = gyro.unwrap_or([0.0; 3]);
        self.filtered_rate = [self.last_gyro[0], self.last_gyro[1]];
        self.since_unfrozen = None;
        self.was_frozen = false;
        self.innovation_armed = false;
        self.innovation_gated_s = 0.0;
        self.innovation_direction = None;
        self.quiet_for_s = if self.filtered_rate[0].hypot(self.filtered_rate[1])
            < settings.slope_quiet_rate_rad_s
        {
            settings.slope_quiet_time_s
        } else {
            0.0
        };
        self.slope_lean_world =
            slope_lean_world.unwrap_or_else(|| rotate(lean_of_up(self.up), yaw_rad));
    }

    /// One update over `dt_s` (> 0) with the compensated specific force (if the
    /// accelerometer was accepted), the gyro reading (if accepted) and the
    /// model's CoP margin inside the support triangle (`None`: unknown, which
    /// keeps the slow slope filter).
    pub(crate) fn update(
        &mut self,
        settings: &InclinationSettings,
        dt_s: f64,
        compensated_force: Option<[f64; 3]>,
        gyro: Option<[f64; 3]>,
        yaw_rad: f64,
        cop_margin_m: Option<f64>,
    ) -> InclinationOutput {
        let current_gyro = gyro.unwrap_or(self.last_gyro);
        // Trapezoidal mean rate over the interval; u' = u x omega = -omega x u.
        let mean = [
            0.5 * (self.last_gyro[0] + current_gyro[0]),
            0.5 * (self.last_gyro[1] + current_gyro[1]),
            0.5 * (self.last_gyro[2] + current_gyro[2]),
        ];
        self.last_gyro = current_gyro;
        self.up = rotate_by(self.up, [-mean[0] * dt_s, -mean[1] * dt_s, -mean[2] * dt_s]);
        let mut accelerometer_gated = false;
        // While the base rotates fast (a tilt in progress) the gyro carries the
        // attitude alone: the accelerometer then also reads the push's and the
        // rotation's own accelerations, which would drag the tilt estimate.
        let rotating = (current_gyro[0] * current_gyro[0] + current_gyro[1] * current_gyro[1])
            .sqrt()
            > settings.slope_freeze_rate_rad_s;
        if let Some(f) = compensated_force {
            let magnitude = norm(f);
            if rotating {
                accelerometer_gated = true;
            } else if (magnitude - self.gravity_m_s2).abs() <= settings.accelerometer_gate_m_s2
                && magnitude > 1e-6
            {
                let measured = [f[0] / magnitude, f[1] / magnitude, f[2] / magnitude];
                if self.innovation_admits(settings, measured, dt_s) {
                    let k = 1.0 - (-dt_s / settings.accelerometer_time_constant_s).exp();
                    for i in 0..3 {
                        self.up[i] += k * (measured[i] - self.up[i]);
                    }
                } else {
                    accelerometer_gated = true;
                }
            } else {
                accelerometer_gated = true;
            }
        }
        self.up = normalized(self.up).unwrap_or([0.0, 0.0, 1.0]);

        let lean_base = lean_of_up(self.up);
        let lean_world = rotate(lean_base, yaw_rad);
        let horizontal_rate =
            (current_gyro[0] * current_gyro[0] + current_gyro[1] * current_gyro[1]).sqrt();
        let rotating_about_edge = horizontal_rate > settings.slope_freeze_rate_rad_s;
        // Quiet gyro: the low-passed horizontal rate (white noise averages out,
        // a slow steady rotation does not) below the quiet rate, and no fast
        // rotation this cycle.
        let kq = 1.0 - (-dt_s / settings.slope_quiet_time_s).exp();
        for i in 0..2 {
            self.filtered_rate[i] += kq * (current_gyro[i] - self.filtered_rate[i]);
        }
        let filtered_rate = self.filtered_rate[0].hypot(self.filtered_rate[1]);
        if !filtered_rate.is_finite() {
            self.filtered_rate = [0.0; 2];
        }
        let quiet = !rotating_about_edge && filtered_rate < settings.slope_quiet_rate_rad_s;
        self.quiet_for_s = if quiet {
            (self.quiet_for_s + dt_s).min(1e6)
        } else {
            0.0
        };
        // Three wheels on the ground: no tilt could have stayed this still
        // without a holding force, and the robot's own motion cannot lift a
        // wheel (CoP well inside the triangle).
        let slope_fast = self.quiet_for_s >= settings.slope_quiet_time_s
            && cop_margin_m.is_some_and(|m| m >= settings.slope_fast_min_cop_margin_m);
        let slope_frozen = rotating_about_edge;
        self.roll_back_apex(settings, slope_frozen, slope_fast, dt_s);
        let before = self.slope_lean_world;
        if !slope_frozen {
            let tau = if slope_fast {
                settings.slope_fast_time_constant_s
            } else {
                settings.slope_time_constant_s
            };
            let k = 1.0 - (-dt_s / tau).exp();
            for i in 0..2 {
                self.slope_lean_world[i] += k * (lean_world[i] - self.slope_lean_world[i]);
            }
        }
        let drift = [
            (self.slope_lean_world[0] - before[0]) / dt_s,
            (self.slope_lean_world[1] - before[1]) / dt_s,
        ];
        let tilt_world = [
            lean_world[0] - self.slope_lean_world[0],
            lean_world[1] - self.slope_lean_world[1],
        ];
        let tilt_lean_base = rotate(tilt_world, -yaw_rad);
        // Lean rate in the base frame from the gyro: lambda' = (w_y, -w_x).
        let lean_rate = [current_gyro[1], -current_gyro[0]];
        InclinationOutput {
            inclination_lean_world: lean_world,
            slope_lean_world: self.slope_lean_world,
            tilt_lean_base,
            edge: self.best_edge(tilt_lean_base, lean_rate),
            slope_drift_rad_s: (drift[0] * drift[0] + drift[1] * drift[1]).sqrt(),
            slope_frozen,
            slope_fast,
            filtered_rate_rad_s: if filtered_rate.is_finite() {
                filtered_rate
            } else {
                0.0
            },
            accelerometer_gated,
        }
    }

    /// The innovation gate (`accelerometer_innovation_gate_rad`): whether
    /// the accelerometer's direction `measured` (unit) may correct the
    /// attitude this frame.
    fn innovation_admits(
        &mut self,
        settings: &InclinationSettings,
        measured: [f64; 3],
        dt_s: f64,
    ) -> bool {
        if settings.innovation_gate_rad <= 0.0 {
            return true;
        }
        let k = 1.0 - (-dt_s / settings.innovation_time_constant_s).exp();
        let mut direction = self.innovation_direction.unwrap_or(measured);
        for i in 0..3 {
            direction[i] += k * (measured[i] - direction[i]);
        }
        let filtered = normalized(direction).unwrap_or(measured);
        self.innovation_direction = Some(filtered);
        let angle = norm(cross(filtered, self.up)).atan2(dot(filtered, self.up));
        if !(angle > settings.innovation_gate_rad) {
            self.innovation_armed = true;
            self.innovation_gated_s = 0.0;
            return true;
        }
        if !self.innovation_armed {
            return true;
        }
        self.innovation_gated_s += dt_s;
        if self.innovation_gated_s > settings.innovation_max_gate_s {
            self.innovation_armed = false;
            return true;
        }
        false
    }

    /// The apex of a tilt: the rate passes zero between two fast
    /// rotations. What the slow filter learnt since the rate freeze let go
    /// is taken back when the base rotates fast again within
    /// `slope_rollback_s` (a ramp driven onto stays quiet after its
    /// transition and keeps what was learnt).
    fn roll_back_apex(
        &mut self,
        settings: &InclinationSettings,
        slope_frozen: bool,
        slope_fast: bool,
        dt_s: f64,
    ) {
        self.since_unfrozen = match (self.since_unfrozen, slope_frozen) {
            // (the state is only kept while within `slope_rollback_s`)
            (Some((slope, _)), true) => {
                self.slope_lean_world = slope;
                None
            }
            (Some((slope, t)), false) if t + dt_s <= settings.slope_rollback_s && !slope_fast => {
                Some((slope, t + dt_s))
            }
            (Some(_), false) => None,
            (None, false) if self.was_frozen && settings.slope_rollback_s > 0.0 => {
                Some((self.slope_lean_world, 0.0))
            }
            (None, _) => None,
        };
        self.was_frozen = slope_frozen;
    }

    /// The output without moving the filter (a (re)initialising frame).
    pub(crate) fn current(&self, yaw_rad: f64) -> InclinationOutput {
        let lean_world = rotate(lean_of_up(self.up), yaw_rad);
        let tilt_world = [
            lean_world[0] - self.slope_lean_world[0],
            lean_world[1] - self.slope_lean_world[1],
        ];
        let tilt_lean_base = rotate(tilt_world, -yaw_rad);
        InclinationOutput {
            inclination_lean_world: lean_world,
            slope_lean_world: self.slope_lean_world,
            tilt_lean_base,
            edge: self.best_edge(tilt_lean_base, [self.last_gyro[1], -self.last_gyro[0]]),
            slope_drift_rad_s: 0.0,
            slope_frozen: false,
            slope_fast: false,
            filtered_rate_rad_s: self.filtered_rate[0].hypot(self.filtered_rate[1]),
            accelerometer_gated: false,
        }
    }

    /// The edge whose outward normal best matches the tilt lean vector, the tilt
    /// angle about it (clamped at 0) and its rate.
    fn best_edge(
        &self,
        tilt_lean_base: [f64; 2],
        lean_rate: [f64; 2],
    ) -> (usize, [f64; 2], f64, f64) {
        let mut best = (
            self.edges[0].lifted_wheel,
            self.edges[0].normal,
            f64::NEG_INFINITY,
            0.0,
        );
        for e in &self.edges {
            let psi = e.normal[0] * tilt_lean_base[0] + e.normal[1] * tilt_lean_base[1];
            if psi > best.2 {
                let rate = e.normal[0] * lean_rate[0] + e.normal[1] * lean_rate[1];
                best = (e.lifted_wheel, e.normal, psi, rate);
            }
        }
        best.2 = best.2.max(0.0);
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lean_and_up_are_inverse() {
        for lean in [[0.0, 0.0], [0.1, 0.0], [-0.05, 0.08], [0.3, -0.2]] {
            let back = lean_of_up(up_of_lean(lean));
            assert!((back[0] - lean[0]).abs() < 1e-14 && (back[1] - lean[1]).abs() < 1e-14);
        }
    }

    #[test]
    fn pitching_nose_down_leans_forward() {
        // Base pitched by +0.1 rad about y (nose down): world up in the base frame
        // is (-sin 0.1, 0, cos 0.1), the base leans towards +x.
        let lean = lean_of_up([-(0.1f64).sin(), 0.0, (0.1f64).cos()]);
        assert!((lean[0] - 0.1).abs() < 1e-15 && lean[1].abs() < 1e-15);
    }

    #[test]
    fn gyro_rotation_is_exact_for_a_constant_rate() {
        // Pitch rate 0.2 rad/s for 0.5 s: lean 0.1 rad forward.
        let up = rotate_by([0.0, 0.0, 1.0], [0.0, -0.2 * 0.5, 0.0]);
        let lean = lean_of_up(up);
        assert!((lean[0] - 0.1).abs() < 1e-15, "{lean:?}");
    }
}
