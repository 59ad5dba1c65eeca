//! The supervisor strategy's schedule: the linear tilt model of one edge and
//! the closed-form earliest soft landing (or return) of the tilt under the
//! recovery limits.

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::MpcState;

/// The linear tilt model of one edge (docs/math.md §5) as the supervisor strategy
/// uses it: `psi'' = omega^2 psi + c + sum_j g_j n.a_j`, with the masses'
/// offsets from the base held and the whole robot accelerating together.
#[derive(Clone, Debug)]
pub(super) struct EdgeDynamics {
    /// Outward normal of the edge, base yaw frame.
    normal: [f64; 2],
    omega_sq: f64,
    /// The constant on flat ground, rad/s².
    constant: f64,
    /// `S / I_e`, rad/s² per m/s² (the sum of the acceleration gains).
    gain_s_over_i: f64,
    /// `S / I_e` per m/s² of `g_n`.
    slope_gain: f64,
    position_gain: Vec<f64>,
    acceleration_gain: Vec<f64>,
    /// Largest base speed along the normal (wheel speed limit, base velocity
    /// limit), m/s.
    speed_limit_m_s: f64,
    /// Recovery base acceleration and jerk limits.
    acceleration_limit_m_s2: f64,
    jerk_limit_m_s3: f64,
}

impl EdgeDynamics {
    pub(super) fn new(
        model: &RobotModel,
        config: &MpcSettings,
        lifted_wheel: usize,
    ) -> Option<Self> {
        let tilt = model.tilt_model(lifted_wheel, model.flat_gravity())?;
        let normal = tilt.edge.normal;
        let k = &model.omniwheel.twist_to_wheels;
        let wheel_per_speed = k
            .iter()
            .map(|row| (row[0] * normal[0] + row[1] * normal[1]).abs())
            .fold(0.0, f64::max);
        let wheel_speed = if wheel_per_speed > 0.0 {
            config.limits.wheel_speed_rad_s / wheel_per_speed
        } else {
            f64::INFINITY
        };
        let gain_s_over_i = -tilt.acceleration_gain.iter().sum::<f64>();
        Some(Self {
            normal,
            omega_sq: tilt.omega_sq,
            constant: tilt.constant,
            gain_s_over_i,
            slope_gain: model.reduced.sum_mass_height() / tilt.inertia_kg_m2,
            position_gain: tilt.position_gain,
            acceleration_gain: tilt.acceleration_gain,
            speed_limit_m_s: wheel_speed.min(config.limits.base_velocity_m_s),
            acceleration_limit_m_s2: config.limits.base_acceleration_m_s2,
            jerk_limit_m_s3: config.limits.base_jerk_m_s3,
        })
    }

    /// The tilt model's inputs at `state`: the constant input with the
    /// posture held (slope, mass offsets), the masses' acceleration along the
    /// normal as the tilt sees it (mass-weighted), and the base speed along
    /// the normal. `None` without masses.
    fn inputs(&self, state: &MpcState) -> Option<(f64, f64, f64)> {
        let (sy, cy) = state.yaw_rad.sin_cos();
        let n = [
            cy * self.normal[0] - sy * self.normal[1],
            sy * self.normal[0] + cy * self.normal[1],
        ];
        let dot = |v: [f64; 2]| n[0] * v[0] + n[1] * v[1];
        let base = state.masses.first()?;
        let mut c =
            self.constant + self.slope_gain * dot([state.gravity_m_s2[0], state.gravity_m_s2[1]]);
        let mut a0 = 0.0;
        for (j, m) in state.masses.iter().enumerate() {
            let offset = [
                m.position_m[0] - base.position_m[0],
                m.position_m[1] - base.position_m[1],
            ];
            c += self.position_gain.get(j).copied().unwrap_or(0.0) * dot(offset);
            a0 += self.acceleration_gain.get(j).copied().unwrap_or(0.0) * dot(m.acceleration_m_s2)
                / -self.gain_s_over_i;
        }
        Some((c, a0, dot(base.velocity_m_s)))
    }

    /// When the tilt of `state` returns to 0 with the present accelerations
    /// held (the linear tilt model's free response), if it does within
    /// `within_s`: s from now (0 when the tilt is already 0 or negative).
    pub(super) fn free_impact_within_s(&self, state: &MpcState, within_s: f64) -> Option<f64> {
        let tilt = state.tilt?;
        let (psi, rate) = (tilt.angle_rad, tilt.rate_rad_s);
        if !(psi.is_finite() && rate.is_finite()) {
            return None;
        }
        if psi <= 0.0 {
            return Some(0.0);
        }
        let (c, a0, _) = self.inputs(state)?;
        first_zero(
            self.omega_sq,
            c - self.gain_s_over_i * a0,
            psi,
            rate,
            within_s,
        )
    }

    /// The impact time, s, the supervisor derives from the tilt of `state`
    /// under the recovery limits: the robot's acceleration along the edge's
    /// normal ramps up at the jerk limit to the acceleration limit and is
    /// held until the base reaches its speed limit along the normal, then
    /// is 0 (closed form of the linear tilt model in each phase). The
    /// earliest soft landing ([`soft_landing_s`]: recover, then brake at the
    /// acceleration limit to reach `psi = 0` at rest) when braking can hold
    /// the tilt, otherwise the earliest return to `psi = 0`. Infinite when
    /// the tilt does not come back within `MAX_S` (or the input is not
    /// finite); 0 when the tilt is 0.
    pub(super) fn earliest_return_s(&self, state: &MpcState) -> f64 {
        const MAX_S: f64 = 10.0;
        let Some(tilt) = state.tilt else {
            return 0.0;
        };
        let (psi, rate) = (tilt.angle_rad, tilt.rate_rad_s);
        if !(psi.is_finite() && rate.is_finite()) {
            return f64::INFINITY;
        }
        if psi <= 0.0 {
            return 0.0;
        }
        let Some((c, a0, v0)) = self.inputs(state) else {
            return f64::INFINITY;
        };
        let a_max = self.acceleration_limit_m_s2;
        // phase 1: ramp from the current acceleration (mass-weighted as the
        // tilt sees it) to a_max at the jerk limit, taken at its mean
        let a_start = a0.max(-a_max).min(a_max);
        let ramp_s = if self.jerk_limit_m_s3 > 0.0 {
            ((a_max - a_start) / self.jerk_limit_m_s3).max(0.0)
        } else {
            0.0
        };
        let a_ramp = 0.5 * (a_start + a_max);
        let ramp_s = if v0 + a_ramp * ramp_s > self.speed_limit_m_s {
            ((self.speed_limit_m_s - v0) / a_ramp.max(1e-9)).max(0.0)
        } else {
            ramp_s
        };
        // phase 2: a_max until the speed limit along the normal
        let v1 = v0 + a_ramp * ramp_s;
        let hold_s = ((self.speed_limit_m_s - v1) / a_max).max(0.0);
        let phases = [
            (ramp_s, c - self.gain_s_over_i * a_ramp),
            (hold_s, c - self.gain_s_over_i * a_max),
            (MAX_S, c),
        ];
        let braking = c + self.gain_s_over_i * a_max;
        if let Some(t) = soft_landing_s(self.omega_sq, braking, &phases, psi, rate) {
            return t;
        }
        let (mut t, mut x, mut v) = (0.0, psi, rate);
        for (duration, input) in phases {
            if let Some(dt) = first_zero(self.omega_sq, input, x, v, duration) {
                return t + dt;
            }
            (x, v) = propagate(self.omega_sq, input, x, v, duration);
            t += duration;
            if !(x.is_finite() && v.is_finite()) || t >= MAX_S {
                break;
            }
        }
        f64::INFINITY
    }
}

/// The earliest soft landing (`psi = 0` reached with `psi' = 0`): the
/// recovering `phases` until the state meets the braking switch curve, then
/// the braking input (`psi'' = w2 psi + braking`, the base decelerating at
/// its limit) up to rest at 0. From `(psi_s, v_s)` braking ends at rest at 0
/// exactly when `v_s = -w sqrt(psi_s (psi_s - 2 e))`, `e = -braking / w2`
/// (the invariant `v^2 - w2 (psi - e)^2`), after `atanh(-v_s / (w (psi_s - e))) / w`.
/// `None` when braking cannot hold the tilt at 0 (`braking <= 0`: the
/// landing is never soft) or the state is already past the curve.
fn soft_landing_s(
    w2: f64,
    braking: f64,
    phases: &[(f64, f64)],
    psi: f64,
    rate: f64,
) -> Option<f64> {
    const STEP_S: f64 = 0.005;
    const MAX_S: f64 = 3.0;
    if !(braking > 0.0 && w2 > 0.0 && psi > 0.0) {
        return None;
    }
    let w = w2.sqrt();
    let e = -braking / w2;
    let curve = |x: f64, v: f64| v + w * (x * (x - 2.0 * e)).max(0.0).sqrt();
    if curve(psi, rate) <= 0.0 {
        return None;
    }
    let (mut t, mut x, mut v) = (0.0, psi, rate);
    let mut phase = 0;
    let mut left = phases.first().map_or(0.0, |p| p.0);
    while t < MAX_S {
        while left <= 0.0 {
            phase += 1;
            left = phases.get(phase)?.0;
        }
        let dt = STEP_S.min(left);
        let (nx, nv) = propagate(w2, phases[phase].1, x, v, dt);
        if !(nx.is_finite() && nv.is_finite()) || nx <= 0.0 {
            return None;
        }
        let (f0, f1) = (curve(x, v), curve(nx, nv));
        if f1 <= 0.0 {
            // interpolate the crossing within the step
            let s = if f0 > f1 { f0 / (f0 - f1) } else { 1.0 };
            let (xs, vs) = propagate(w2, phases[phase].1, x, v, s * dt);
            let ratio = (-vs / (w * (xs - e))).clamp(0.0, 1.0 - 1e-12);
            return Some(t + s * dt + ratio.atanh() / w);
        }
        (t, x, v) = (t + dt, nx, nv);
        left -= dt;
    }
    None
}

/// `psi(t), psi'(t)` of `psi'' = w2 psi + b` from `(x, v)`.
fn propagate(w2: f64, b: f64, x: f64, v: f64, t: f64) -> (f64, f64) {
    let w = w2.sqrt();
    let e = -b / w2; // equilibrium
    let (ch, sh) = ((w * t).cosh(), (w * t).sinh());
    let d = x - e;
    (e + d * ch + v / w * sh, d * w * sh + v * ch)
}

/// The first `t` in `[0, duration]` with `psi(t) = 0` for
/// `psi'' = w2 psi + b` from `psi(0) = x > 0`, `psi'(0) = v` (closed form:
/// with `z = e^(w t)`, `A z^2 + e z + B = 0`).
fn first_zero(w2: f64, b: f64, x: f64, v: f64, duration: f64) -> Option<f64> {
    if x <= 0.0 {
        return Some(0.0);
    }
    if w2.is_nan() || w2 <= 0.0 || duration <= 0.0 {
        return None;
    }
    let w = w2.sqrt();
    let e = -b / w2;
    let d = x - e;
    let (a, bb) = (0.5 * (d + v / w), 0.5 * (d - v / w));
    // A z^2 + e z + B = 0, z >= 1
    let mut best: Option<f64> = None;
    let mut consider = |z: f64| {
        if z.is_finite() && z >= 1.0 {
            let t = z.ln() / w;
            if t <= duration && best.is_none_or(|b| t < b) {
                best = Some(t);
            }
        }
    };
    if a.abs() < 1e-12 {
        if e.abs() > 0.0 {
            consider(-bb / e);
        }
    } else {
        let disc = e * e - 4.0 * a * bb;
        if disc >= 0.0 {
            let r = disc.sqrt();
            consider((-e - r) / (2.0 * a));
            consider((-e + r) / (2.0 * a));
        }
    }
    best
}
#[cfg(test)]
mod tests {
    use super::*;
    use omnimpc_qp_formulation::TiltState;

    /// RK4 of `psi'' = w2 psi + b(t)` over `t_end` with `steps` substeps.
    fn integrate(w2: f64, b: impl Fn(f64) -> f64, x: f64, v: f64, t_end: f64) -> (f64, f64) {
        let steps = 20_000;
        let h = t_end / steps as f64;
        let (mut x, mut v, mut t) = (x, v, 0.0);
        for _ in 0..steps {
            let f = |t: f64, x: f64| w2 * x + b(t);
            let (k1x, k1v) = (v, f(t, x));
            let (k2x, k2v) = (v + 0.5 * h * k1v, f(t + 0.5 * h, x + 0.5 * h * k1x));
            let (k3x, k3v) = (v + 0.5 * h * k2v, f(t + 0.5 * h, x + 0.5 * h * k2x));
            let (k4x, k4v) = (v + h * k3v, f(t + h, x + h * k3x));
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            t += h;
        }
        (x, v)
    }

    #[test]
    fn closed_form_return_matches_integration() {
        let w2 = 14.4;
        for (x0, v0, b) in [(0.05, 0.5, -4.0), (0.1, -0.2, -1.5), (0.02, 0.0, -3.0)] {
            let t = first_zero(w2, b, x0, v0, 5.0).unwrap();
            let (x, _) = integrate(w2, |_| b, x0, v0, t);
            assert!(x.abs() < 1e-9, "x0 {x0} v0 {v0} b {b}: psi({t}) = {x}");
            let (px, pv) = propagate(w2, b, x0, v0, 0.3);
            let (ix, iv) = integrate(w2, |_| b, x0, v0, 0.3);
            assert!((px - ix).abs() < 1e-9 && (pv - iv).abs() < 1e-9);
        }
        // no return: the input cannot overcome the tilt
        assert_eq!(first_zero(w2, -0.5, 0.1, 0.5, 5.0), None);
        // too short a phase
        assert_eq!(first_zero(w2, -4.0, 0.05, 0.5, 0.01), None);
    }

    #[test]
    fn soft_landing_reaches_zero_at_rest() {
        let w2 = 14.4;
        // recover at b = -4 until the switch, then brake at +0.3
        let recover = -4.0;
        let braking = 0.3;
        let phases = [(10.0, recover)];
        let (x0, v0) = (0.08, 0.4);
        let t = soft_landing_s(w2, braking, &phases, x0, v0).unwrap();
        // find the switch time by the same curve, then integrate both phases
        let w = w2.sqrt();
        let e = -braking / w2;
        let mut switch = 0.0;
        let (mut x, mut v) = (x0, v0);
        while v + w * (x * (x - 2.0 * e)).max(0.0).sqrt() > 0.0 {
            (x, v) = propagate(w2, recover, x, v, 1e-5);
            switch += 1e-5;
        }
        let (x, v) = integrate(
            w2,
            |s| if s < switch { recover } else { braking },
            x0,
            v0,
            t,
        );
        assert!(x.abs() < 2e-4 && v.abs() < 2e-3, "t {t}: psi {x}, psi' {v}");
        // braking that cannot hold the tilt at 0: never soft
        assert_eq!(soft_landing_s(w2, -0.1, &phases, x0, v0), None);
    }

    #[test]
    fn earliest_return_is_finite_and_ordered() {
        let model = RobotModel::pepper().unwrap();
        let config = crate::SupervisorSettings::default().recovery_config(&MpcSettings::default());
        let mut state = MpcState::at_rest(&model, model.base_mass_position_m(), 0.0);
        for lifted_wheel in 0..3 {
            let edge = EdgeDynamics::new(&model, &config, lifted_wheel).unwrap();
            let mut previous = 0.0;
            for (angle, rate) in [(0.01, 0.1), (0.03, 0.3), (0.06, 0.5)] {
                state.tilt = Some(TiltState {
                    lifted_wheel,
                    angle_rad: angle,
                    rate_rad_s: rate,
                });
                let t = edge.earliest_return_s(&state);
                assert!(t.is_finite() && t > previous, "edge {lifted_wheel}: {t}");
                previous = t;
            }
            // far beyond what the limits can stop: no return
            state.tilt = Some(TiltState {
                lifted_wheel,
                angle_rad: 0.3,
                rate_rad_s: 3.0,
            });
            assert!(edge.earliest_return_s(&state).is_infinite());
            state.tilt = Some(TiltState {
                lifted_wheel,
                angle_rad: f64::NAN,
                rate_rad_s: 0.0,
            });
            assert!(edge.earliest_return_s(&state).is_infinite());
        }
    }
}
