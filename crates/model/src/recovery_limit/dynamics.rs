//! The planar tilt dynamics and its fixed-step RK4 integration.

use super::{BaseMotion, LegShift, PivotKind, PlanarMass, TiltRun, TipAxis};

impl PlanarMass {
    /// `(w, w', w'')`: the distance from the pivot line with the leg shift
    /// `leg = (s, s', s'')` and its rates.
    fn shifted(&self, leg: [f64; 3]) -> [f64; 3] {
        if self.upper {
            [self.u_m + leg[0], leg[1], leg[2]]
        } else {
            [self.u_m, 0.0, 0.0]
        }
    }
}

/// The robot in the pivot's plane under one push.
pub(super) struct Plant<'a> {
    pub masses: &'a [PlanarMass],
    /// The push point's distance from the pivot line on three wheels, m.
    pub push_u_m: f64,
    pub push_height_m: f64,
    pub gravity_m_s2: f64,
    pub total_mass_kg: f64,
    /// Rolling radius of the wheels about the pivot line, m (0: a sharp contact).
    pub rolling_radius_m: f64,
}

/// `ψ'' = (q - a b) / iw`, and the traction `F_t = slope a + intercept`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Terms {
    q: f64,
    b: f64,
    iw: f64,
    slope: f64,
    intercept: f64,
}

impl Terms {
    pub fn tilt_acceleration(&self, a: f64) -> f64 {
        (self.q - a * self.b) / self.iw
    }

    /// The acceleration at which `ψ'' = 0`.
    pub fn grounding_acceleration(&self) -> f64 {
        self.q / self.b
    }

    pub fn traction_n(&self, a: f64) -> f64 {
        self.slope * a + self.intercept
    }

    /// The accelerations whose traction stays within `±limit_n`.
    pub fn traction_bounds(&self, limit_n: f64) -> (f64, f64) {
        (
            (-limit_n - self.intercept) / self.slope,
            (limit_n - self.intercept) / self.slope,
        )
    }
}

impl Plant<'_> {
    /// The CoP of the two grounded wheels along the edge, as its distance
    /// inside the nearer wheel (`span`: the wheels' coordinates along `e`),
    /// for a push component `f_e` along the edge; quasi-static along `e`.
    pub fn edge_cop_margin_m(
        &self,
        state: [f64; 3],
        f_e: f64,
        leg: [f64; 3],
        span: [f64; 2],
    ) -> f64 {
        let [psi, dpsi, psi_dd] = state;
        let (sn, cs) = psi.sin_cos();
        let r = self.rolling_radius_m;
        let (mut normal, mut moment) = (0.0, 0.0);
        for m in self.masses {
            let ([w, wd, wdd], h) = (m.shifted(leg), m.height_m - r);
            let (xi, zeta) = (w * cs + h * sn, -w * sn + h * cs);
            let zeta_dd = -wdd * sn - 2.0 * wd * dpsi * cs - zeta * dpsi * dpsi - xi * psi_dd;
            let load = m.mass_kg * (self.gravity_m_s2 + zeta_dd);
            normal += load;
            moment += load * m.e_m;
        }
        let push_height = -(self.push_u_m + leg[0]) * sn + (self.push_height_m - r) * cs + r;
        let cop = (moment + push_height * f_e) / normal;
        (cop - span[0].min(span[1])).min(span[0].max(span[1]) - cop)
    }

    /// The terms of the tilt equation at tilt `psi`, rate `dpsi`, push
    /// component `f_n` and leg shift `leg = (s, s', s'')`. Distances are taken
    /// from the wheels' rolling centre `O` (height `r`), moments about the
    /// contact point `C` below it (see the module documentation).
    pub fn terms(&self, psi: f64, dpsi: f64, f_n: f64, leg: [f64; 3]) -> Terms {
        let r = self.rolling_radius_m;
        let (sn, cs) = psi.sin_cos();
        let (mut iw, mut b, mut c, mut d, mut e) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for m in self.masses {
            let ([w, wd, wdd], h) = (m.shifted(leg), m.height_m - r);
            iw += m.mass_kg * (w * w + h * h);
            b += m.mass_kg * (-w * sn + h * cs);
            c += m.mass_kg * (w * cs + h * sn);
            d += m.mass_kg * (2.0 * w * wd * dpsi + h * wdd);
            e += m.mass_kg * (wdd * cs - 2.0 * wd * dpsi * sn);
        }
        let total = self.total_mass_kg;
        let push_lever = -(self.push_u_m + leg[0]) * sn + (self.push_height_m - r) * cs + r;
        let lever = b + total * r;
        let q = self.gravity_m_s2 * c + f_n * push_lever - d - r * (e - c * dpsi * dpsi);
        let inertia = iw + 2.0 * r * b + total * r * r;
        Terms {
            q,
            b: lever,
            iw: inertia,
            slope: total - lever * lever / inertia,
            intercept: lever * q / inertia + e - c * dpsi * dpsi - f_n,
        }
    }
}

/// One integration: the push, the motion, the limits.
pub(super) struct Run<'a> {
    pub plant: Plant<'a>,
    pub axis: TipAxis,
    pub push_n: f64,
    /// The push's component along the pivot line, N.
    pub push_e_n: f64,
    pub push_duration_s: f64,
    pub motion: BaseMotion,
    pub leg: Option<LegShift>,
    pub acceleration_limit_m_s2: f64,
    pub reaction_delay_s: f64,
    pub fall_tilt_rad: f64,
    pub horizon_s: f64,
    pub step_s: f64,
}

impl Run<'_> {
    fn leg_at(&self, t_s: f64) -> [f64; 3] {
        self.leg.map_or([0.0; 3], |l| l.at(t_s))
    }

    /// The acceleration held over the step starting at `t_s`, at tilt `psi`
    /// and rate `dpsi`.
    fn control(&self, terms: &Terms, state: [f64; 3], t_s: f64, h: f64) -> f64 {
        let [psi, dpsi, v] = state;
        let mut desired = match self.motion {
            BaseMotion::Pinned | BaseMotion::Held => 0.0,
            BaseMotion::Extreme | BaseMotion::ExtremeWithLeg if t_s >= self.reaction_delay_s => {
                self.acceleration_limit_m_s2
                    .min((self.axis.speed_limit_m_s - v) / h)
            }
            BaseMotion::Extreme | BaseMotion::ExtremeWithLeg => 0.0,
        };
        if psi <= 0.0 && dpsi <= 0.0 {
            // On three wheels, acceleration beyond what keeps the tilt moment
            // at zero is taken by the ground and only spends the speed budget.
            desired = desired.min(terms.grounding_acceleration().max(0.0));
        }
        if self.motion == BaseMotion::Pinned {
            return desired;
        }
        let (lo, hi) = terms.traction_bounds(self.axis.traction_limit_n);
        // Physics wins: beyond the traction limit the base slides.
        desired.max(lo).min(hi)
    }

    /// Integrate from rest on three wheels until the landing, the fall or the horizon.
    pub fn integrate(&self) -> TiltRun {
        let mut out = TiltRun {
            recovered: false,
            lifted: false,
            max_tilt_rad: 0.0,
            landing_s: None,
            landing_rate_rad_s: 0.0,
            peak_traction_n: 0.0,
            peak_speed_m_s: 0.0,
            leg: self.leg,
            min_edge_cop_margin_m: f64::INFINITY,
        };
        let edge = matches!(self.axis.kind, PivotKind::Edge { .. });
        let push_steps = (self.push_duration_s / self.step_s - 1e-9).ceil().max(1.0) as u64;
        let push_step_s = self.push_duration_s / push_steps as f64;
        let free_steps = ((self.horizon_s - self.push_duration_s) / self.step_s)
            .ceil()
            .max(0.0) as u64;
        let (mut psi, mut dpsi, mut v, mut t) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for k in 0..push_steps + free_steps {
            let (h, f_n, f_e) = if k < push_steps {
                (push_step_s, self.push_n, self.push_e_n)
            } else {
                (self.step_s, 0.0, 0.0)
            };
            let leg = self.leg_at(t);
            let terms = self.plant.terms(psi, dpsi, f_n, leg);
            let a = self.control(&terms, [psi, dpsi, v], t, h);
            out.peak_traction_n = out.peak_traction_n.max(terms.traction_n(a).abs());
            if edge && psi > 0.0 {
                let state = [psi, dpsi, terms.tilt_acceleration(a)];
                let margin =
                    self.plant
                        .edge_cop_margin_m(state, f_e, leg, self.axis.grounded_span_m);
                out.min_edge_cop_margin_m = out.min_edge_cop_margin_m.min(margin);
            }
            if psi <= 0.0 && dpsi <= 0.0 && terms.tilt_acceleration(a) <= 0.0 {
                // On three wheels: the contact holds the tilt at zero.
                psi = 0.0;
                dpsi = 0.0;
            } else {
                let (p0, d0) = (psi, dpsi);
                let f = |t_s: f64, p: f64, dp: f64| {
                    self.plant
                        .terms(p, dp, f_n, self.leg_at(t_s))
                        .tilt_acceleration(a)
                };
                let k1 = (d0, f(t, p0, d0));
                let k2 = (
                    d0 + 0.5 * h * k1.1,
                    f(t + 0.5 * h, p0 + 0.5 * h * k1.0, d0 + 0.5 * h * k1.1),
                );
                let k3 = (
                    d0 + 0.5 * h * k2.1,
                    f(t + 0.5 * h, p0 + 0.5 * h * k2.0, d0 + 0.5 * h * k2.1),
                );
                let k4 = (d0 + h * k3.1, f(t + h, p0 + h * k3.0, d0 + h * k3.1));
                psi = p0 + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                dpsi = d0 + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
                if psi > 0.0 {
                    out.lifted = true;
                }
                out.max_tilt_rad = out.max_tilt_rad.max(psi);
                if out.lifted && psi <= 0.0 {
                    out.recovered = true;
                    out.landing_s = Some(t + h * p0 / (p0 - psi).max(f64::MIN_POSITIVE));
                    out.landing_rate_rad_s = dpsi.min(0.0);
                    return out;
                }
                if psi >= self.fall_tilt_rad || !psi.is_finite() {
                    return out;
                }
            }
            v += a * h;
            t += h;
            out.peak_speed_m_s = out.peak_speed_m_s.max(v.abs());
        }
        out.recovered = !out.lifted;
        out
    }
}
