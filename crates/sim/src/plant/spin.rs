//! A wheel sliding on the ground: its own spin (rim speed) driven by the
//! velocity servo against kinetic friction, so that its encoder reads what a
//! real slipping wheel's encoder reads (docs/sim.md "Wheel encoders").

/// A wheel whose traction is friction-limited: the rim slides over the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Spin {
    /// The rim's speed along the wheel's drive direction, m/s.
    pub rim_m_s: f64,
    /// The sign of the sliding (`rim - ground`) since it started: the wheel
    /// grips again once the rim comes back to the ground's speed.
    pub direction: f64,
}

/// The drive servo and the wheel, for one physics step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SpinStep {
    /// The rim's effective mass, spin inertia / radius², kg.
    pub rim_mass_kg: f64,
    /// Physics step, s.
    pub dt_s: f64,
    /// Servo gain on the integrated rim-speed error, N/m.
    pub kp: f64,
    /// Servo gain on the rim-speed error, N/(m/s).
    pub kd: f64,
    /// The motor's force cap at the rim (torque limit / radius), N.
    pub motor_cap_n: f64,
    /// The commanded rim speed, m/s.
    pub target_m_s: f64,
    /// The kinetic friction force on the ground (`mu N` times the sliding's
    /// sign): it drives the base and brakes the rim, N.
    pub friction_n: f64,
}

impl SpinStep {
    /// The rim speed after the step and the servo's integral (of the
    /// commanded minus the rim speed, m) after it, from `rim_m_s` and
    /// `integral_m`: `m (s' - s) / dt = F_servo(s') - F_friction`, implicit in
    /// the servo's terms (stable whatever the gains), the servo's force
    /// capped at the motor's (with the integral's anti-windup).
    pub(crate) fn advance(&self, rim_m_s: f64, integral_m: f64) -> (f64, f64) {
        let (m, dt, kp, kd) = (self.rim_mass_kg, self.dt_s, self.kp, self.kd);
        let cap = self.motor_cap_n;
        let r = self.target_m_s;
        let denominator = m / dt + kp * dt + kd;
        let mut rim = if denominator > 0.0 {
            (m / dt * rim_m_s + kp * (integral_m + r * dt) + kd * r - self.friction_n) / denominator
        } else {
            rim_m_s
        };
        let mut integral = integral_m + (r - rim) * dt;
        let servo = kp * integral + kd * (r - rim);
        if servo.abs() > cap && m > 0.0 {
            // The motor at its torque limit.
            rim = rim_m_s + dt / m * (cap.copysign(servo) - self.friction_n);
            integral = integral_m + (r - rim) * dt;
        }
        if kp > 0.0 {
            integral = integral.clamp(-cap / kp, cap / kp);
        }
        (rim, integral)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(friction_n: f64) -> SpinStep {
        SpinStep {
            rim_mass_kg: 0.003 / (0.07 * 0.07),
            dt_s: 1e-3,
            kp: 20_000.0,
            kd: 800.0,
            motor_cap_n: 3.25 / 0.07,
            target_m_s: 0.5,
            friction_n,
        }
    }

    #[test]
    fn a_sliding_wheel_spins_up_to_its_command_and_holds_it_against_friction() {
        // 19 N of friction (mu 0.2 under 95 N) against a 46 N motor: the rim
        // reaches the commanded 0.5 m/s from standstill and stays there, the
        // servo then holding exactly the friction force.
        let s = step(19.0);
        let (mut rim, mut integral) = (0.0, 0.0);
        let mut first_within = None;
        for k in 0..300 {
            (rim, integral) = s.advance(rim, integral);
            if first_within.is_none() && (rim - 0.5).abs() < 0.01 {
                first_within = Some(k);
            }
        }
        assert!((rim - 0.5).abs() < 1e-4, "rim {rim}");
        assert!(
            (s.kp * integral - 19.0).abs() < 0.1,
            "servo {}",
            s.kp * integral
        );
        // Spin-up limited by the motor: (46.4 - 19) N on 0.61 kg, 45 m/s^2.
        let k = first_within.unwrap();
        assert!(
            (8..=40).contains(&k),
            "within 1 cm/s after {k} ms (rim {rim})"
        );
    }

    #[test]
    fn friction_above_the_motor_cap_brakes_the_rim() {
        let s = SpinStep {
            target_m_s: 0.0,
            ..step(60.0)
        };
        let (rim, _) = s.advance(0.3, 0.0);
        // (cap 46.4 N against 60 N + the servo at its cap) on 0.61 kg over 1 ms
        let expected = 0.3 + 1e-3 / s.rim_mass_kg * (-s.motor_cap_n - 60.0);
        assert!((rim - expected).abs() < 1e-12, "{rim} vs {expected}");
    }

    #[test]
    fn a_massless_rim_follows_the_servo_quasi_statically() {
        let s = SpinStep {
            rim_mass_kg: 0.0,
            ..step(10.0)
        };
        let (rim, integral) = s.advance(0.0, 0.0);
        // F_servo(s') = friction: kp (I + (r - s') dt) + kd (r - s') = 10
        let servo = s.kp * integral + s.kd * (0.5 - rim);
        assert!((servo - 10.0).abs() < 1e-9, "{servo}");
    }
}
