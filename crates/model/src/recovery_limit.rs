//! The physical recovery limit: the largest push from which some admissible
//! motion brings the robot back onto three wheels (issue 19, "Must show").
//!
//! Computed offline from the model, independently of the controller: the
//! robot is the reduced model's point masses, rigid except for a leg shift of
//! the upper body, tipping about one pivot line on the ground; the base's
//! acceleration along the tipping direction is the control. The answer is a
//! figure per push direction that the controller's recoveries can be measured
//! against (`cargo run --release -p omnimpc-model --example recovery_limit`
//! prints the table).
//!
//! # The push and the pivot
//!
//! A horizontal force `F = J / T` (impulse `J`, duration `T`, default 0.15 s)
//! towards `u = (cos θ, sin θ)` (θ = 0 forward, `+x`; 90° left) acts at height
//! `H` (default 0.9 m) over the base centre (`base_footprint`), on the body it
//! hits (the upper body). On three wheels the centre of pressure moves from the
//! CoM projection `c` along `u` by `F H / (M g)`; the robot tips about the edge
//! of the support triangle that the ray `c + t u` crosses first, and the wheel
//! opposite lifts. If the ray passes within `vertex_tolerance_m` of a wheel
//! (on Pepper: θ = 180°, straight at the back wheel) two wheels lift at once
//! and the robot rolls over that one wheel; this module then takes as pivot
//! the line through that wheel perpendicular to the push, and also each of
//! the two edges that meet at it (the simulated robot rocks between them);
//! the limit is the weakest of the three.
//!
//! The pivot line has outward horizontal unit normal `n` (the edge's outward
//! normal; `u` at a vertex). Only the push's component `F_n = F u.n` tips the
//! robot; the component along the edge is taken by the wheels and rollers and
//! is left out (planar model). The CoP along the edge is only reported
//! ([`TiltRun::min_edge_cop_margin_m`]): a push far from the edge's normal
//! may also lift a second wheel, which the planar model does not follow.
//!
//! # Planar tilt equation with the base acceleration as input
//!
//! In the vertical plane `(n, z)` through the pivot, mass `j` (mass `m_j`,
//! height `h_j` on three wheels) sits at the horizontal distance
//! `w_j = u_j + s_j` from the pivot line, measured along the base's own `n`
//! axis (`u_j = n.(p_j - p_pivot)`, negative inside the triangle; `s_j` the leg
//! shift, zero for the base and the same `s(t)` for every upper-body mass).
//! `ψ >= 0` is the tilt about the pivot (positive: the top moves towards `+n`,
//! the lifted wheel rises), `a` the horizontal acceleration of the pivot, i.e.
//! of the base, along `+n` (positive: the base drives towards the tilt). In the
//! ground frame relative to the pivot
//!
//! ```text
//! ξ_j = w_j cos ψ + h_j sin ψ          (horizontal, along n)
//! ζ_j = -w_j sin ψ + h_j cos ψ         (height)
//! ```
//!
//! The moment balance about the (accelerating) pivot, where the contact forces
//! have no moment, with the fictitious force `-m_j a` of the pivot's frame:
//!
//! ```text
//! I_w ψ'' + Σ m_j (2 w_j w_j' ψ' + h_j w_j'')
//!     = g Σ m_j ξ_j  -  a Σ m_j ζ_j  +  F_n ζ_p          I_w = Σ m_j (w_j² + h_j²)
//! ```
//!
//! with `ζ_p = -w_p sin ψ + H cos ψ` the push point's height (`w_p` its
//! distance from the pivot, moving with the upper body). Linearised about
//! `ψ = 0` and without leg motion this is [`crate::TiltModel`]'s equation
//! (docs/math.md §5): `ψ'' = ω² ψ + (g Σ m_j u_j - S a + F_n H) / I_e` with
//! `S = Σ m_j h_j`. The horizontal force the ground must supply along `n`
//! (through the grounded wheels) is
//!
//! ```text
//! F_t = Σ m_j ξ_j''  +  M a  -  F_n
//!     = a (M - B²/I_w) + B Q / I_w + Σ m_j (w_j'' cos ψ - 2 w_j' ψ' sin ψ) - C ψ'² - F_n
//! ```
//!
//! with `B = Σ m_j ζ_j`, `C = Σ m_j ξ_j`, `Q = g C + F_n ζ_p - Σ m_j (2 w_j w_j' ψ' + h_j w_j'')`
//! (so that `ψ'' = (Q - a B) / I_w`). `M - B²/I_w > 0`, so `F_t` grows with `a`.
//!
//! # Admissible motions
//!
//! - Traction: the grounded wheels push along their drive directions `t_i`
//!   with at most `τ / ρ` each (wheel torque `τ`, radius `ρ`), with no net force
//!   along the edge: at most `F_max = |α₂ β₁ - α₁ β₂| τ/ρ / max(|α₁|, |α₂|)`
//!   along `n` (`α_i = t_i.e`, `β_i = t_i.n`, `e` along the edge; 81.7 N on
//!   Pepper's front edge at 3.25 N·m); at a vertex `|t.n| τ / ρ`. Friction
//!   (μ 0.8 of about 280 N on two wheels) is not the binding limit and is not
//!   modelled. `|F_t| <= F_max` is physics: when the commanded `a` would need
//!   more, the base slides and `a` is the one that saturates the traction.
//! - Base acceleration: `|a| <= base_acceleration_m_s2`.
//! - Wheel speed: the base speed along `n` is at most `ω_max ρ / max_i |β_i|`
//!   (no motion along the edge).
//! - Leg: the upper body shifts by `s(t)` along `n`, a minimum-jerk move of
//!   `s_f` (`|s_f|` at most the offset box's extent along `n`,
//!   `body_offset_x_m |n_x| + body_offset_y_m |n_y|`) whose peak acceleration
//!   `5.77 |s_f| / T²` is `body_acceleration_m_s2` (the knee's torque), starting
//!   at `t₀`; `(s_f, t₀)` on a small grid.
//! - Reaction: no base or leg motion before `reaction_delay_s` (default 0: the
//!   limit is physical, not a detector's).
//!
//! # The best motion
//!
//! For a given leg motion, `ψ''` is strictly decreasing in `a` (`B > 0` while
//! the masses are above the ground) and increasing in `ψ` (`g B + a C > 0` for
//! any acceleration below 40 m/s²): by the comparison theorem for
//! `ψ'' = f(ψ, ψ', t)` with `f` nondecreasing in `ψ`, the tilt under the
//! largest admissible `a` at every instant stays at or below the tilt under
//! any other admissible acceleration. So if any base motion lands the robot
//! before the fall angle, the extreme one does: the base drives towards the
//! tilt at its limit (bang-bang, front-loaded). The speed limit does not change
//! this: linearised, the effect of `a(s)` on `ψ(t)` is
//! `-(S/I) sinh(ω (t - s)) / ω`, largest for the earliest `s`, so with a
//! bounded total `∫ a` spending it first is best for every `t` at once. One
//! exception, from the contact: while the robot is still on three wheels,
//! acceleration beyond the `a₀ = Q / B` that brings the tilt moment to zero
//! is taken by the ground and only spends the speed budget, so there the
//! base accelerates at `min(a_max, max(a₀, 0))`. Without this cap the
//! forward limit fell with a higher acceleration limit (15.54 N·s at
//! 100 m/s² against 16.23 at 4), as it does in the simulator driven by a
//! wheel speed command that jumps to its limit (15.80 N·s); with it the
//! limit grows with the acceleration limit until the wheels' torque binds
//! (16.80 N·s forward from 8 m/s² on). A test
//! checks that weaker or later base motions never recover above the limit.
//! Over leg motions the search is a small direct optimisation on `(s_f, t₀)`,
//! so the limit with leg motion is a lower bound of the true one.
//!
//! The state `(ψ, ψ', v)` is integrated with a fixed-step RK4 (`step_s`,
//! default 1 ms; the push phase is split into whole steps ending exactly at
//! `T`), the control held over each step (computed at its start). The contact
//! `ψ >= 0` is kept: on three wheels `ψ` stays 0 while the tilt moment is
//! negative. **Recovered**: the robot never lifts, or `ψ` returns to 0 (the
//! lifted wheel lands) before reaching `fall_tilt_rad` within `horizon_s`.
//! The limit is the largest recovered impulse, found by bisection on `J`
//! (the outcome is taken to be monotone in `J`).
//!
//! # The passive limit in closed form
//!
//! With the wheels held and the pivot fixed (`a = 0`, no leg motion): in the
//! push phase the linearised equation `ψ'' = κ + λ ψ`,
//! `κ = (g Σ m_j u_j + F_n H) / I`, `λ = (g S - F_n u_p) / I`, from rest gives
//! `ψ_T = κ (cosh(√λ T) - 1) / λ`, `ψ'_T = κ sinh(√λ T) / √λ`; after it the
//! energy is conserved exactly, and the robot falls if
//! `I ψ'_T² / 2 >= M g (z(ψ*) - z(ψ_T))`, with `z(ψ) = (-U sin ψ + S cos ψ) / M`
//! the CoM height (`U = Σ m_j u_j`) and `ψ*` the smaller of the static tip
//! angle `atan(-U / S)` (the CoM over the pivot) and the fall angle. The
//! largest `J` meeting it is found by bisection of this closed-form
//! condition ([`RecoveryLimit::passive_limit_closed_form`]). The only
//! approximation against the integrator is the linearised push phase
//! (`ψ_T` is 2–4°): they agree within 1 % (unit test). With round wheels
//! (below) the same holds with `S`, `I` taken about the rolling centre and
//! the kinetic energy about the contact point.
//!
//! # Round wheels
//!
//! The wheels are round (radius `r`, `wheel_rolling_radius_m`, default
//! 0.07 m): tipping, they roll about the pivot line without slipping, so the
//! contact point `C` moves outwards by `r ψ`. Distances and heights above are
//! then taken from the rolling centre `O` (height `r`; `h_j - r`, `H - r`),
//! and the moment balance is taken about `C`:
//!
//! ```text
//! I_C ψ'' = g C - a (B + M r) + (ζ_p + r) F_n - Σ m_j (2 w_j w_j' ψ' + h_j w_j'') - r (E - C ψ'²)
//! I_C = I_w + 2 r B + M r²,    E = Σ m_j (w_j'' cos ψ - 2 w_j' ψ' sin ψ)
//! ```
//!
//! (`r = 0` gives the sharp contact above). The simulator's wheels are
//! spheres: with `r` = 0.07 m the model's passive limit is the simulator's
//! within 1 % forward; a sharp contact is 6–7 % lower.
//!
//! # Figures for Pepper (default settings)
//!
//! `cargo run --release -p omnimpc-model --example recovery_limit`; impulses
//! in N·s for a 0.15 s push at 0.9 m. "Held": wheels held, joints stiff;
//! "pinned": the pivot fixed whatever the traction; "base": the extreme base
//! motion; "+ leg": with the best leg shift of the grid.
//!
//! | direction | pivot | passive, closed form | held | pinned | sharp contact, held | base | + leg | edge CoP margin, passive / base, mm |
//! |---|---|---|---|---|---|---|---|---|
//! |   0° | front edge, WheelB lifts | 9.35 | 9.35 | 9.35 | 8.74 | 16.23 | 16.29 | 155 / 155 |
//! |  45° | front edge, WheelB lifts | 13.22 | 13.23 | 13.23 | 12.35 | 22.95 | 23.03 | −42 / −185 |
//! |  90° | left edge, WheelFR lifts | 12.43 | 12.44 | 12.44 | 11.62 | 20.60 | 20.68 | 15 / −71 |
//! | 135° | left edge, WheelFR lifts | 11.01 | 11.02 | 11.02 | 10.30 | 18.25 | 18.33 | 97 / 61 |
//! | 180° | over WheelB or a rear edge | 20.85 | 20.87 | 20.87 | 19.50 | 29.17 | 29.42 | – |
//! | 225° | right edge, WheelFL lifts | 11.01 | 11.02 | 11.02 | 10.30 | 18.25 | 18.33 | 97 / 61 |
//! | 270° | right edge, WheelFL lifts | 12.43 | 12.44 | 12.44 | 11.62 | 20.60 | 20.68 | 15 / −71 |
//! | 315° | front edge, WheelB lifts | 13.22 | 13.23 | 13.23 | 12.35 | 22.95 | 23.03 | −42 / −185 |
//!
//! The last column ([`TiltRun::min_edge_cop_margin_m`], at the limit): the
//! smallest distance of the two grounded wheels' CoP inside the nearer one,
//! from the push's component along the edge at its height and the tilt's
//! vertical accelerations. Negative: the second wheel would lift too and the
//! planar figure is not to be trusted there (45°, 315°, and with base motion
//! also 90°, 270°): the robot would roll over one wheel.
//!
//! The same at 6 N·m: on Pepper the wheel **speed** limit binds, not the
//! torque. Tilting, the base's effective mass is `M - B²/I ≈ 11.6 kg`, so
//! 4 m/s² needs about 50 N of the edge's 81.7 N; the 0.50 m/s the wheels
//! allow along the front edge's normal are reached after 0.13 s, and from
//! then on the base coasts: the base motion is worth one velocity step of
//! 0.5 m/s of the pivot, spent as early as possible. The leg adds little
//! (an 8 cm shift inwards in 0.39 s, +0.4 %). At the limit the robot lands
//! after about 2.9 s (of the 3 s horizon) at up to 18–20° of tilt, the
//! base at its speed limit.
//!
//! Over the back wheel (180°) the wheel's drive is along `y`, so it cannot
//! hold the pivot along the push: held, the base slides, and the pivot line
//! through the wheel alone gives 29.17 (pinned 21.03). The simulator's robot
//! instead rocks from one rear edge to the other while sliding back, so the
//! limits there are the weakest of the vertex and the two edges that meet at
//! it ([`RecoveryLimit::candidate_axes`]): passive, a rear edge with 51 % of
//! the push (20.87); with base motion, the vertex (29.17, the wheel cannot
//! drive along `x`: no better than sliding).
//!
//! # Against the simulator
//!
//! `crates/sim/tests/recovery_limit_vs_sim.rs` (wheels held, joints stiff,
//! fall at 25° of tilt), the simulator's passive limit by bisection to
//! 0.05 N·s against the held figure above: 0° 9.30 (−0.5 %), 45°/315° 15.33
//! (+15.9 %), 90°/270° 13.62 (+9.5 %), 135°/225° 11.36 (+3.1 %), 180° 18.46
//! (−11.5 %: the robot slides back as it rocks between the rear edges, which
//! neither planar pivot captures). The excess grows with the angle between the push and
//! the edge's normal (14°, 31°, 45°): the push's component along the edge at
//! 0.9 m loads one grounded wheel more than the other, beyond what the edge's
//! half-length can hold at 45° (edge CoP margin −42 mm), and the robot starts
//! rolling over the front wheel instead (a vertex, farther from the CoM); the
//! planar model leaves that out, so its passive figure is the lower,
//! conservative one there.
//!
//! The base motion too: the simulator driven open-loop by the model's
//! extreme forward motion (the wheel speed command ramped at the
//! acceleration limit to 0.50 m/s from the push's start) stands up to
//! 15.09 N·s at 2 m/s² (model 15.05, +0.3 %) and 16.00 N·s at 4 m/s² (model
//! 16.23, −1.4 %).

use crate::error::ModelError;
use crate::robot::RobotModel;
use crate::support::SupportTriangle;

/// The inputs of the recovery-limit computation (`Default` = Pepper's figures).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecoveryLimitSettings {
    /// Height of the push above the ground, m. Default 0.9.
    pub push_height_m: f64,
    /// Duration of the constant push, s. Default 0.15.
    pub push_duration_s: f64,
    /// Torque limit of each wheel, N·m at the wheel (URDF effort). Default 3.25.
    pub wheel_torque_n_m: f64,
    /// Wheel speed limit, rad/s (URDF). Default 6.28319.
    pub wheel_speed_rad_s: f64,
    /// Largest base acceleration, m/s² (the upper end of the published
    /// research runs, docs/pepper.md "Motion limits"; the wheel torque binds first
    /// on Pepper). Default 4.0.
    pub base_acceleration_m_s2: f64,
    /// Largest forward/backward shift of the upper body from the base, m
    /// (the controller's `limits.body_offset_x_m`). Default 0.08.
    pub body_offset_x_m: f64,
    /// Largest lateral shift, m (`limits.body_offset_y_m`). Default 0.04.
    pub body_offset_y_m: f64,
    /// Largest acceleration of the upper body relative to the base during a
    /// leg shift, m/s²: the knee's 27.7 N·m effort, less the 9.7 N·m that
    /// gravity takes at an 8 cm lean, over the upper body's 12.3 kg at 0.46 m
    /// above the knee gives 3.1. A minimum-jerk shift of `s` then lasts
    /// `sqrt(5.77 |s| / this)` (0.39 s for 8 cm). Default 3.0.
    pub body_acceleration_m_s2: f64,
    /// Tilt at which the robot counts as fallen, rad (the simulator's
    /// `fall_tilt_deg` 25°). Default 0.436332.
    pub fall_tilt_rad: f64,
    /// Time from the push's start before the base or the leg may move, s. Default 0.
    pub reaction_delay_s: f64,
    /// Simulated time after the push's start; a robot still tilted then counts as fallen, s. Default 3.
    pub horizon_s: f64,
    /// Integration step, s. Default 0.001.
    pub step_s: f64,
    /// Upper end of the bisection, N·s (a larger limit is reported as this). Default 100.
    pub max_impulse_n_s: f64,
    /// Width of the bisection's final bracket, N·s. Default 0.001.
    pub impulse_tolerance_n_s: f64,
    /// A ray from the CoM passing this close to a wheel tips over that wheel, m. Default 0.005.
    pub vertex_tolerance_m: f64,
    /// Radius on which the wheels roll when the robot tips, m: the wheel
    /// radius for round wheels that roll without slipping about the pivot
    /// line (the simulator's spheres: it matches the simulator within 1 %
    /// forward), 0 for a sharp contact fixed at the contact points (the
    /// support triangle's own definition; 6–7 % lower limits). Default 0.07.
    pub wheel_rolling_radius_m: f64,
}

impl Default for RecoveryLimitSettings {
    fn default() -> Self {
        Self {
            push_height_m: 0.9,
            push_duration_s: 0.15,
            wheel_torque_n_m: 3.25,
            wheel_speed_rad_s: 6.28319,
            base_acceleration_m_s2: 4.0,
            body_offset_x_m: 0.08,
            body_offset_y_m: 0.04,
            body_acceleration_m_s2: 3.0,
            fall_tilt_rad: 0.436332,
            reaction_delay_s: 0.0,
            horizon_s: 3.0,
            step_s: 0.001,
            max_impulse_n_s: 100.0,
            impulse_tolerance_n_s: 0.001,
            vertex_tolerance_m: 0.005,
            wheel_rolling_radius_m: 0.07,
        }
    }
}

fn check(key: &str, value: f64, ok: bool, problem: &str) -> Result<(), ModelError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::ConfigValue {
            key: format!("recovery_limit.{key}"),
            value: value.to_string(),
            problem: problem.to_string(),
        })
    }
}

impl RecoveryLimitSettings {
    /// Check ranges; the error names the key (`recovery_limit.<field>`).
    pub fn validate(&self) -> Result<(), ModelError> {
        // (key, value, whether 0 is allowed)
        let lower_bounded = [
            ("push_height_m", self.push_height_m, false),
            ("push_duration_s", self.push_duration_s, false),
            ("wheel_speed_rad_s", self.wheel_speed_rad_s, false),
            ("body_acceleration_m_s2", self.body_acceleration_m_s2, false),
            ("fall_tilt_rad", self.fall_tilt_rad, false),
            ("horizon_s", self.horizon_s, false),
            ("step_s", self.step_s, false),
            ("max_impulse_n_s", self.max_impulse_n_s, false),
            ("impulse_tolerance_n_s", self.impulse_tolerance_n_s, false),
            ("wheel_torque_n_m", self.wheel_torque_n_m, true),
            ("base_acceleration_m_s2", self.base_acceleration_m_s2, true),
            ("body_offset_x_m", self.body_offset_x_m, true),
            ("body_offset_y_m", self.body_offset_y_m, true),
            ("reaction_delay_s", self.reaction_delay_s, true),
            ("vertex_tolerance_m", self.vertex_tolerance_m, true),
            ("wheel_rolling_radius_m", self.wheel_rolling_radius_m, true),
        ];
        for (key, value, zero_allowed) in lower_bounded {
            if zero_allowed {
                check(key, value, value >= 0.0, "must be >= 0")?;
            } else {
                check(key, value, value > 0.0, "must be > 0")?;
            }
        }
        check(
            "push_height_m",
            self.push_height_m,
            self.push_height_m < 3.0,
            "must be below 3 m",
        )?;
        check(
            "wheel_rolling_radius_m",
            self.wheel_rolling_radius_m,
            self.wheel_rolling_radius_m < 0.3,
            "must be in [0, 0.3) m",
        )?;
        check(
            "fall_tilt_rad",
            self.fall_tilt_rad,
            self.fall_tilt_rad < 1.2,
            "must be in (0, 1.2) rad",
        )?;
        check(
            "step_s",
            self.step_s,
            self.step_s <= 0.01 && self.step_s <= self.push_duration_s,
            "must be in (0, min(0.01, push_duration_s)] s",
        )?;
        check(
            "horizon_s",
            self.horizon_s,
            self.horizon_s >= self.push_duration_s && self.horizon_s / self.step_s <= 1e6,
            "must be >= push_duration_s and at most 1e6 steps",
        )?;
        check(
            "impulse_tolerance_n_s",
            self.impulse_tolerance_n_s,
            self.impulse_tolerance_n_s < self.max_impulse_n_s,
            "must be below max_impulse_n_s",
        )
    }
}

/// What the robot pivots about.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PivotKind {
    /// An edge of the support triangle; `lifted_wheel` (driver order) lifts.
    Edge {
        /// The wheel that lifts.
        lifted_wheel: usize,
    },
    /// A single wheel: the line through it perpendicular to the push.
    Vertex {
        /// The wheel that stays on the ground.
        wheel: usize,
    },
}

/// The pivot line of one push direction and what the grounded wheels can do along it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TipAxis {
    /// Edge or vertex.
    pub kind: PivotKind,
    /// A point of the pivot line, base-mass frame of [`RobotModel::support_triangle`], m.
    pub point_m: [f64; 2],
    /// Outward horizontal unit normal `n` of the pivot line (the tipping direction).
    pub normal: [f64; 2],
    /// `u.n`: the fraction of the push that tips the robot.
    pub push_fraction: f64,
    /// `u.e`: the fraction of the push along the pivot line (`e`, `n` turned by +90°).
    pub push_tangential_fraction: f64,
    /// Coordinates along `e` of the grounded contacts from `point_m`, m (`[0, 0]` at a vertex).
    pub grounded_span_m: [f64; 2],
    /// Largest traction force of the grounded wheels along `n`, N.
    pub traction_limit_n: f64,
    /// Largest base speed along `n` within the wheel speed limit, m/s (infinite if no grounded wheel drives along `n`).
    pub speed_limit_m_s: f64,
    /// Largest leg shift of the upper body along `n`, m.
    pub reach_m: f64,
}

/// The base motion after a push.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseMotion {
    /// The pivot does not move at all (`a = 0`, the traction is not checked):
    /// the assumption of the closed form.
    Pinned,
    /// Wheels held at zero speed and joints stiff: `a = 0` unless the
    /// traction limit is exceeded, then the base slides.
    Held,
    /// The largest admissible acceleration towards the tilt (bang-bang),
    /// without leg motion.
    Extreme,
    /// [`BaseMotion::Extreme`] and the best leg shift of a small grid.
    ExtremeWithLeg,
}

/// A minimum-jerk shift of the upper body along `n`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LegShift {
    /// Final shift, m (positive towards the tilt).
    pub shift_m: f64,
    /// Start, s after the push's start.
    pub start_s: f64,
    /// Duration, s.
    pub duration_s: f64,
}

impl LegShift {
    /// `(s, s', s'')` at time `t_s`.
    fn at(&self, t_s: f64) -> [f64; 3] {
        let tau = ((t_s - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        if self.shift_m == 0.0 || tau <= 0.0 {
            return [0.0; 3];
        }
        let d = self.duration_s;
        let (t2, t3) = (tau * tau, tau * tau * tau);
        [
            self.shift_m * t3 * (10.0 - 15.0 * tau + 6.0 * t2),
            self.shift_m * t2 * (30.0 - 60.0 * tau + 30.0 * t2) / d,
            self.shift_m * tau * (60.0 - 180.0 * tau + 120.0 * t2) / (d * d),
        ]
    }
}

/// What one simulated push did.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TiltRun {
    /// Whether the robot is back on three wheels (or never lifted) before the fall angle.
    pub recovered: bool,
    /// Whether a wheel lifted at all.
    pub lifted: bool,
    /// Largest tilt, rad.
    pub max_tilt_rad: f64,
    /// Time of the landing from the push's start, s (`None` if it did not land).
    pub landing_s: Option<f64>,
    /// Tilt rate at the landing, rad/s (<= 0; 0 without a landing).
    pub landing_rate_rad_s: f64,
    /// Largest traction force the ground supplied along `n`, N (absolute).
    pub peak_traction_n: f64,
    /// Largest base speed along `n`, m/s.
    pub peak_speed_m_s: f64,
    /// The leg shift of the run, if any.
    pub leg: Option<LegShift>,
    /// Smallest distance, while tilted, of the two grounded wheels' centre of
    /// pressure from the nearer of them along the edge, m: negative when the
    /// push's component along the edge (at its height) and the tilt's
    /// vertical accelerations would also lift the second wheel, which the
    /// planar model does not follow. Infinite at a vertex or without a tilt.
    pub min_edge_cop_margin_m: f64,
}

/// The limits of one push direction.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DirectionLimit {
    /// Push direction, degrees (0 = +x forward, 90 = +y left).
    pub direction_deg: f64,
    /// The pivot.
    pub axis: TipAxis,
    /// Passive limit, closed form, N·s.
    pub passive_closed_form_n_s: f64,
    /// Passive limit, integrated with the wheels held ([`BaseMotion::Held`]), N·s.
    pub passive_n_s: f64,
    /// With the extreme base motion ([`BaseMotion::Extreme`]), N·s.
    pub base_motion_n_s: f64,
    /// With the extreme base motion and the best leg shift ([`BaseMotion::ExtremeWithLeg`]), N·s.
    pub base_and_leg_n_s: f64,
}

/// One point mass in the pivot's plane.
#[derive(Clone, Copy, Debug)]
struct PlanarMass {
    mass_kg: f64,
    /// `u_j`: distance from the pivot line along `n` on three wheels, m.
    u_m: f64,
    /// Coordinate along the pivot line (`e`, `n` turned by +90°) from its point, m.
    e_m: f64,
    height_m: f64,
    /// Moves with the leg shift (every mass but the base).
    upper: bool,
}

/// The robot's figures the computation needs, taken from a [`RobotModel`].
#[derive(Clone, Debug)]
pub struct RecoveryLimit {
    settings: RecoveryLimitSettings,
    triangle: SupportTriangle,
    /// Mass, height, offset from the base mass (base first).
    masses: Vec<(f64, f64, [f64; 2])>,
    /// The push point's horizontal position (the base footprint) from the base mass, m.
    push_point_m: [f64; 2],
    drive_directions: [[f64; 2]; 3],
    wheel_radius_m: f64,
    gravity_m_s2: f64,
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn finite(what: &str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::NotFinite {
            what: what.to_string(),
            value,
        })
    }
}

impl RecoveryLimit {
    /// From the robot model at its reference posture and validated settings.
    pub fn new(robot: &RobotModel, settings: &RecoveryLimitSettings) -> Result<Self, ModelError> {
        settings.validate()?;
        let offsets = robot.reference_offsets_m();
        let masses = robot
            .reduced
            .masses
            .iter()
            .zip(offsets)
            .map(|(m, r)| (m.mass_kg, m.height_m, r))
            .collect();
        let b = robot.base_mass_position_m();
        Ok(Self {
            settings: settings.clone(),
            triangle: robot.support_triangle().clone(),
            masses,
            push_point_m: [-b[0], -b[1]],
            drive_directions: robot.wheels.clone().map(|w| w.drive_direction),
            wheel_radius_m: robot.omniwheel.radius_m,
            gravity_m_s2: robot.gravity_m_s2,
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &RecoveryLimitSettings {
        &self.settings
    }

    /// The CoM's horizontal position from the base mass, m.
    fn com_m(&self) -> [f64; 2] {
        let total: f64 = self.masses.iter().map(|m| m.0).sum();
        let mut c = [0.0; 2];
        for (m, _, r) in &self.masses {
            c[0] += m * r[0] / total;
            c[1] += m * r[1] / total;
        }
        c
    }

    /// The pivot for a push towards `direction_deg` (0 = +x, 90 = +y).
    pub fn tip_axis(&self, direction_deg: f64) -> Result<TipAxis, ModelError> {
        finite("recovery limit: push direction (deg)", direction_deg)?;
        let a = direction_deg.to_radians();
        let u = [a.cos(), a.sin()];
        let c = self.com_m();
        let mut best: Option<(f64, usize)> = None;
        for (k, e) in self.triangle.edges().iter().enumerate() {
            let along = dot(e.normal, u);
            if along <= 1e-12 {
                continue;
            }
            let t = -e.signed_distance(c) / along;
            if best.is_none_or(|(tb, _)| t < tb) {
                best = Some((t, k));
            }
        }
        let Some((t, k)) = best else {
            return Err(ModelError::DegenerateSupport(
                "no edge faces the push direction".to_string(),
            ));
        };
        let edge = self.triangle.edges()[k];
        let crossing = [c[0] + t * u[0], c[1] + t * u[1]];
        let tolerance = self.settings.vertex_tolerance_m;
        let near = |p: [f64; 2]| (p[0] - crossing[0]).hypot(p[1] - crossing[1]) <= tolerance;
        let vertex = if near(edge.start_m) {
            Some((edge.wheels[0], edge.start_m))
        } else if near(edge.end_m) {
            Some((edge.wheels[1], edge.end_m))
        } else {
            None
        };
        Ok(match vertex {
            Some((wheel, p)) => self.axis(PivotKind::Vertex { wheel }, p, u, &[wheel], u),
            None => self.axis(
                PivotKind::Edge {
                    lifted_wheel: edge.lifted_wheel,
                },
                edge.start_m,
                edge.normal,
                &edge.wheels,
                u,
            ),
        })
    }

    /// The pivots a push towards `direction_deg` may tip the robot over:
    /// [`tip_axis`](Self::tip_axis), and for a vertex also the two edges
    /// that meet there (the slightest asymmetry rocks the robot onto one of
    /// them, as in the simulator); the limits are the weakest of them.
    pub fn candidate_axes(&self, direction_deg: f64) -> Result<Vec<TipAxis>, ModelError> {
        let first = self.tip_axis(direction_deg)?;
        let mut out = vec![first];
        if let PivotKind::Vertex { wheel } = first.kind {
            let u = first.normal;
            for e in self.triangle.edges() {
                if e.wheels.contains(&wheel) && dot(e.normal, u) > 1e-12 {
                    let kind = PivotKind::Edge {
                        lifted_wheel: e.lifted_wheel,
                    };
                    out.push(self.axis(kind, e.start_m, e.normal, &e.wheels, u));
                }
            }
        }
        Ok(out)
    }

    /// The axis of a pivot line through `point_m` with outward normal
    /// `normal` on the `grounded` wheels, for a push towards `u`.
    fn axis(
        &self,
        kind: PivotKind,
        point_m: [f64; 2],
        normal: [f64; 2],
        grounded: &[usize],
        u: [f64; 2],
    ) -> TipAxis {
        let force_limit = self.settings.wheel_torque_n_m / self.wheel_radius_m;
        let rim_limit = self.settings.wheel_speed_rad_s * self.wheel_radius_m;
        let beta = |w: usize| dot(self.drive_directions[w], normal);
        let traction_limit_n = if let [w1, w2] = *grounded {
            let e = [-normal[1], normal[0]];
            let (a1, a2) = (
                dot(self.drive_directions[w1], e),
                dot(self.drive_directions[w2], e),
            );
            let scale = a1.abs().max(a2.abs());
            if scale < 1e-12 {
                force_limit * (beta(w1).abs() + beta(w2).abs())
            } else {
                force_limit * (a2 * beta(w1) - a1 * beta(w2)).abs() / scale
            }
        } else {
            force_limit * grounded.iter().map(|&w| beta(w).abs()).sum::<f64>()
        };
        let beta_max = grounded.iter().fold(0.0f64, |m, &w| m.max(beta(w).abs()));
        let speed_limit_m_s = if beta_max < 1e-12 {
            f64::INFINITY
        } else {
            rim_limit / beta_max
        };
        let e = [-normal[1], normal[0]];
        let contacts = self.triangle.contacts_m();
        let along = |w: usize| {
            dot(
                e,
                [contacts[w][0] - point_m[0], contacts[w][1] - point_m[1]],
            )
        };
        let grounded_span_m = match *grounded {
            [w1, w2] => [along(w1), along(w2)],
            _ => [0.0, 0.0],
        };
        TipAxis {
            kind,
            point_m,
            normal,
            push_fraction: dot(u, normal),
            push_tangential_fraction: dot(u, e),
            grounded_span_m,
            traction_limit_n,
            speed_limit_m_s,
            reach_m: self.settings.body_offset_x_m * normal[0].abs()
                + self.settings.body_offset_y_m * normal[1].abs(),
        }
    }

    /// The masses in the pivot's plane, and the push point's distance `u_p`.
    fn planar(&self, axis: &TipAxis) -> (Vec<PlanarMass>, f64) {
        let n = axis.normal;
        let q = axis.point_m;
        let rel = |r: [f64; 2]| n[0] * (r[0] - q[0]) + n[1] * (r[1] - q[1]);
        let along = |r: [f64; 2]| n[0] * (r[1] - q[1]) - n[1] * (r[0] - q[0]);
        let masses = self
            .masses
            .iter()
            .enumerate()
            .map(|(k, (m, h, r))| PlanarMass {
                mass_kg: *m,
                u_m: rel(*r),
                e_m: along(*r),
                height_m: *h,
                upper: k > 0,
            })
            .collect();
        (masses, rel(self.push_point_m))
    }
}

/// `(U, S, I, M)`: `Σ m u`, `Σ m h`, `Σ m (u² + h²)`, `Σ m` of planar
/// masses, heights `h` taken above the rolling centre at `rolling_radius_m`.
fn sums(masses: &[PlanarMass], rolling_radius_m: f64) -> (f64, f64, f64, f64) {
    masses.iter().fold((0.0, 0.0, 0.0, 0.0), |(u, s, i, m), p| {
        let h = p.height_m - rolling_radius_m;
        (
            u + p.mass_kg * p.u_m,
            s + p.mass_kg * h,
            i + p.mass_kg * (p.u_m * p.u_m + h * h),
            m + p.mass_kg,
        )
    })
}

mod dynamics;
mod search;

pub use search::table_directions_deg;

#[cfg(test)]
mod tests;
