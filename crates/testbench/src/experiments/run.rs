//! Running one case on the plant: the closed loop (through
//! [`crate::closed_loop::run_course_observed`]) or the plant alone with its
//! posture held, with the extra ground-truth figures the experiments need and
//! a down-sampled time series for the plots.

use std::cmp::Ordering;
use std::collections::BTreeMap;

use crate::closed_loop::{CourseRun, CourseSummary, run_course_observed};
use crate::meters::{CourseMeter, true_cop_margin};
use crate::run_loop::{Cycle, HoldPosture, Meter as LoopMeter, Pilot, WithSensorHook};
use crate::{Script, TestbenchError};
use omnimpc_controller::{Config, Controller, Course, CourseLeg};
use omnimpc_hw_interface::{RobotDriver, SensorFrame};
use omnimpc_model::LegKinematics;
use omnimpc_sim::{GroundTruth, PepperSim, SimSettings};
use serde::{Deserialize, Serialize};

use super::{Check, ExpError};

/// The wheel drive's torque cap at the rim, N (3.25 N·m / 0.07 m, `docs/sim.md`).
pub const WHEEL_TORQUE_FORCE_N: f64 = 3.25 / 0.07;

/// Figures from the ground truth and the diagnostics beyond [`CourseSummary`].
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Extra {
    /// RMS of the base jerk the MPC applied (first plan sample), m/s³.
    pub jerk_rms_m_s3: f64,
    /// RMS of the cycle-to-cycle change of the commanded base velocity, m/s.
    pub command_jitter_m_s: f64,
    /// RMS of the true leg joint speeds, rad/s (posture chatter).
    pub leg_speed_rms_rad_s: f64,
    /// Cycles with the wheel speeds scaled down to the wheel limit.
    pub wheel_saturated_cycles: u64,
    /// Cycles with a touching wheel's traction at its friction cap (`mu N`).
    pub friction_limited_cycles: u64,
    /// Cycles with a touching wheel's traction at the drive's torque cap.
    pub torque_limited_cycles: u64,
    /// Time with exactly two wheels on the ground, s.
    pub two_wheel_time_s: f64,
    /// Number of landings (back from fewer than three wheels to three).
    pub landings: u32,
    /// Largest tilt rate just before a landing, rad/s (the impact velocity).
    pub impact_velocity_rad_s: f64,
    /// Base displacement from start to end, ground frame, m.
    pub displacement_m: [f64; 2],
    /// Largest slack of the MPC's soft constraints.
    pub max_slack: f64,
    /// The observer's slope estimate at the end, rad.
    pub final_slope_estimate_rad: f64,
    /// Largest tilt the observer reported, rad.
    pub max_tilt_estimate_rad: f64,
    /// RMS of the observer's base velocity minus the true one, m/s.
    pub velocity_estimate_error_rms_m_s: f64,
    /// Largest true |base speed|, m/s.
    pub max_speed_m_s: f64,
}

/// A down-sampled time series: `t` and named channels.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Trace {
    /// Time, s.
    pub t: Vec<f64>,
    /// Channels by name, same length as `t`.
    pub channels: BTreeMap<String, Vec<f64>>,
}

impl Trace {
    fn push(&mut self, name: &str, v: f64) {
        self.channels.entry(name.to_string()).or_default().push(v);
    }

    /// The points `(t, channel)` of one channel (empty if absent).
    pub fn points(&self, name: &str) -> Vec<(f64, f64)> {
        self.channels
            .get(name)
            .map(|c| self.t.iter().copied().zip(c.iter().copied()).collect())
            .unwrap_or_default()
    }
}

/// The outcome of one run.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Outcome {
    /// The runner's summary (for the plant alone: the fields that apply).
    pub summary: CourseSummary,
    /// The extra figures.
    pub extra: Extra,
    /// The time series, if asked for.
    pub trace: Option<Trace>,
}

/// Replace the non-finite figures of a summary (JSON cannot hold them): a
/// margin of `-inf` (no wheel touching) becomes -1, other non-finite values 0.
pub fn sanitize(summary: &mut CourseSummary) {
    let fix = |v: &mut f64, bad: f64| {
        if !v.is_finite() {
            *v = bad;
        }
    };
    fix(&mut summary.min_cop_margin_m, -1.0);
    fix(&mut summary.tracking_rms_m_s, 0.0);
    fix(&mut summary.tracking_max_m_s, 0.0);
    fix(&mut summary.yaw_rate_rms_rad_s, 0.0);
    fix(&mut summary.max_tilt_deg, 0.0);
    fix(&mut summary.max_forward_speed_m_s, 0.0);
    fix(&mut summary.max_forward_acceleration_m_s2, 0.0);
    fix(&mut summary.travel_m, 0.0);
    for v in &mut summary.mean_body_offset_base_m {
        fix(v, 0.0);
    }
}

/// The controller's estimates a trace sample shows (zero without a
/// controller): the slope estimate and the reported tilt (0 when no wheel is
/// believed lifted), rad; the body offset `c - b`, m; the inclination lean
/// x, y and the tilt lean x, y, rad.
type Estimates = ([f64; 2], [f64; 2], [f64; 4]);

/// Accumulates [`Extra`] over the cycles of a run.
struct Meter {
    dt: f64,
    mu: f64,
    trace_every: Option<usize>,
    k: usize,
    start: [f64; 3],
    last_pos: [f64; 3],
    prev_tilt: f64,
    prev_rate: f64,
    prev_touching: usize,
    prev_joints: Option<[f64; 3]>,
    prev_cmd: Option<[f64; 2]>,
    sums: [f64; 5],
    n: f64,
    extra: Extra,
    trace: Trace,
    limited: omnimpc_controller::RateLimitedReference,
    /// The accelerations of the trace's rate-limited reference (as a meter of the loop).
    acceleration: (f64, f64),
    /// As a meter of the loop: a sample's time is `(index + 1) dt`, not the
    /// cycle's end time.
    time_from_index: bool,
}

impl Meter {
    fn new(dt: f64, mu: f64, trace_every: Option<usize>, start: &GroundTruth) -> Self {
        Self {
            dt,
            mu,
            trace_every,
            k: 0,
            start: start.base_position_m,
            last_pos: start.base_position_m,
            prev_tilt: start.tilt_rad,
            prev_rate: 0.0,
            prev_touching: 3,
            prev_joints: None,
            prev_cmd: None,
            sums: [0.0; 5],
            n: 0.0,
            extra: Extra::default(),
            trace: Trace::default(),
            limited: Default::default(),
            acceleration: (0.0, 0.0),
            time_from_index: false,
        }
    }

    fn update(
        &mut self,
        t: f64,
        truth: &GroundTruth,
        controller: Option<&Controller>,
        reference: [f64; 3],
        acceleration: (f64, f64),
    ) {
        let touching = truth.wheels_touching.iter().filter(|&&w| w).count();
        let rate = (truth.tilt_rad - self.prev_tilt) / self.dt;
        self.contacts(truth, touching);
        let estimates = controller
            .map(|c| self.controller(c, truth))
            .unwrap_or_default();
        self.n += 1.0;
        if let Some(every) = self.trace_every
            && self.k.is_multiple_of(every)
        {
            let expected = self.limited.step(
                reference,
                self.dt * every as f64,
                acceleration.0,
                acceleration.1,
            );
            self.sample(t, truth, touching, [reference, expected], &estimates);
        }
        self.k += 1;
        self.prev_rate = rate;
        self.prev_tilt = truth.tilt_rad;
        self.prev_touching = touching;
        self.last_pos = truth.base_position_m;
    }

    /// The figures of the ground truth: wheels on the ground, landings, the
    /// wheels' traction limits, speed and posture chatter.
    fn contacts(&mut self, truth: &GroundTruth, touching: usize) {
        let dt = self.dt;
        if touching == 2 {
            self.extra.two_wheel_time_s += dt;
        }
        if touching == 3 && self.prev_touching < 3 {
            self.extra.landings += 1;
            self.extra.impact_velocity_rad_s =
                self.extra.impact_velocity_rad_s.max(self.prev_rate.abs());
        }
        for w in 0..3 {
            if !truth.wheels_touching[w] {
                continue;
            }
            let f = truth.wheel_traction_forces_n[w].abs();
            let friction = self.mu * truth.wheel_normal_forces_n[w];
            if friction < WHEEL_TORQUE_FORCE_N {
                if f >= 0.98 * friction && friction > 0.0 {
                    self.extra.friction_limited_cycles += 1;
                    break;
                }
            } else if f >= 0.98 * WHEEL_TORQUE_FORCE_N {
                self.extra.torque_limited_cycles += 1;
                break;
            }
        }
        let v = truth.base_velocity_m_s;
        self.extra.max_speed_m_s = self
            .extra
            .max_speed_m_s
            .max((v[0] * v[0] + v[1] * v[1]).sqrt());
        if let Some(prev) = self.prev_joints {
            let s: f64 = (0..3)
                .map(|j| ((truth.leg_joint_positions_rad[j] - prev[j]) / dt).powi(2))
                .sum();
            self.sums[2] += s;
        }
        self.prev_joints = Some(truth.leg_joint_positions_rad);
    }

    /// The figures of the controller's diagnostics; returns its estimates
    /// for the trace.
    fn controller(&mut self, c: &Controller, truth: &GroundTruth) -> Estimates {
        let v = truth.base_velocity_m_s;
        let od = &c.estimate().diagnostics;
        let lean = [
            od.inclination_lean_rad[0],
            od.inclination_lean_rad[1],
            od.tilt_lean_rad[0],
            od.tilt_lean_rad[1],
        ];
        let d = c.diagnostics();
        if let Some(plan) = c.last_plan() {
            let j = plan.first_jerks_m_s3[0];
            self.sums[0] += j[0] * j[0] + j[1] * j[1];
        }
        let cmd = [d.commanded_twist[0], d.commanded_twist[1]];
        if let Some(p) = self.prev_cmd {
            self.sums[1] += (cmd[0] - p[0]).powi(2) + (cmd[1] - p[1]).powi(2);
        }
        self.prev_cmd = Some(cmd);
        if d.wheel_scale < 0.999 {
            self.extra.wheel_saturated_cycles += 1;
        }
        if d.max_slack.is_finite() {
            self.extra.max_slack = self.extra.max_slack.max(d.max_slack);
        }
        self.extra.final_slope_estimate_rad = d.slope_rad;
        let tilt = if d.tilt_lifted_wheel.is_some() {
            d.tilt_angle_rad
        } else {
            0.0
        };
        self.extra.max_tilt_estimate_rad = self.extra.max_tilt_estimate_rad.max(tilt);
        let e = [d.base_velocity_m_s[0] - v[0], d.base_velocity_m_s[1] - v[1]];
        self.sums[3] += e[0] * e[0] + e[1] * e[1];
        ([d.slope_rad, tilt], d.body_offset_m, lean)
    }

    /// One sample of the trace; `refs` = the reference and its rate-limited form.
    fn sample(
        &mut self,
        t: f64,
        truth: &GroundTruth,
        touching: usize,
        [reference, expected]: [[f64; 3]; 2],
        (angles, body, lean): &Estimates,
    ) {
        let h = truth.base_twist_in_heading;
        let trace = &mut self.trace;
        trace.t.push(t);
        trace.push("vx", h[0]);
        trace.push("vy", h[1]);
        trace.push("wz", h[2]);
        trace.push("vx_ref", reference[0]);
        trace.push("vy_ref", reference[1]);
        trace.push("wz_ref", reference[2]);
        trace.push("vx_limited", expected[0]);
        trace.push("vy_limited", expected[1]);
        trace.push("tilt_deg", truth.tilt_rad.to_degrees());
        trace.push("cop_margin_m", true_cop_margin(truth).max(-0.2));
        trace.push("slope_est_deg", angles[0].to_degrees());
        trace.push("tilt_est_deg", angles[1].to_degrees());
        trace.push("lean_x_deg", lean[0].to_degrees());
        trace.push("lean_y_deg", lean[1].to_degrees());
        trace.push("tilt_lean_x_deg", lean[2].to_degrees());
        trace.push("tilt_lean_y_deg", lean[3].to_degrees());
        trace.push("body_x_m", body[0]);
        trace.push("body_y_m", body[1]);
        trace.push("x_m", truth.base_position_m[0] - self.start[0]);
        trace.push("y_m", truth.base_position_m[1] - self.start[1]);
        trace.push("wheels_touching", touching as f64);
    }

    fn finish(mut self) -> (Extra, Option<Trace>) {
        let n = self.n.max(1.0);
        self.extra.jerk_rms_m_s3 = (self.sums[0] / n).sqrt();
        self.extra.command_jitter_m_s = (self.sums[1] / n).sqrt();
        self.extra.leg_speed_rms_rad_s = (self.sums[2] / n).sqrt();
        self.extra.velocity_estimate_error_rms_m_s = (self.sums[3] / n).sqrt();
        self.extra.displacement_m = [
            self.last_pos[0] - self.start[0],
            self.last_pos[1] - self.start[1],
        ];
        let trace = self.trace_every.map(|_| self.trace);
        (self.extra, trace)
    }
}

impl LoopMeter for Meter {
    fn cycle(&mut self, cycle: &Cycle<'_>) -> Result<(), TestbenchError> {
        let Some(truth) = cycle.truth else {
            return Ok(());
        };
        let t = if self.time_from_index {
            (cycle.index + 1) as f64 * cycle.dt_s
        } else {
            cycle.end_s
        };
        let acceleration = self.acceleration;
        self.update(t, truth, cycle.controller, cycle.target, acceleration);
        Ok(())
    }
}

/// How one cycle's sensor frame is altered before the controller sees it
/// (the slow-push experiment injects a slow base rotation into the IMU).
pub type SensorHook = Box<dyn FnMut(f64, &mut SensorFrame)>;

/// Run the closed loop over `course` and measure it; with `trace_every`,
/// sample the time series every that many cycles.
pub fn closed_loop(
    config: Config,
    sim: SimSettings,
    course: Course,
    trace_every: Option<usize>,
) -> Result<Outcome, ExpError> {
    let mu = sim.wheel_friction_mu;
    let dt = sim.control_period_ns as f64 * 1e-9;
    let acc = (
        config.mpc.limits.base_acceleration_m_s2,
        config.mpc.limits.yaw_acceleration_rad_s2,
    );
    let run = CourseRun {
        config,
        sim,
        course: course.clone(),
    };
    let mut meter: Option<Meter> = None;
    let mut summary = run_course_observed(&run, None, |t, controller, truth| {
        let m = meter.get_or_insert_with(|| Meter::new(dt, mu, trace_every, truth));
        m.update(t, truth, Some(controller), course.reference_at(t - dt), acc);
    })?;
    sanitize(&mut summary);
    let (extra, trace) = match meter {
        Some(m) => m.finish(),
        None => (Extra::default(), None),
    };
    Ok(Outcome {
        summary,
        extra,
        trace,
    })
}

/// The closed loop with a given controller (e.g. built on a modified model)
/// and the sensor frames optionally altered by `hook(time, frame)`: the one
/// loop ([`crate::run`]) with the course meter and this module's meter.
pub fn closed_loop_custom(
    controller: Controller,
    sim: SimSettings,
    course: Course,
    trace_every: Option<usize>,
    hook: Option<SensorHook>,
) -> Result<Outcome, ExpError> {
    let plant = (omnimpc_model::PEPPER_URDF, omnimpc_model::BUILTIN_SOURCE);
    closed_loop_on_plant(controller, plant, sim, course, trace_every, hook)
}

/// [`closed_loop_custom`] with the simulator built from the URDF text
/// `plant.0` (named `plant.1` in errors): a robot that differs from the
/// controller's model ([`crate::plant_variant::PlantVariant`]).
pub fn closed_loop_on_plant(
    mut controller: Controller,
    plant: (&str, &str),
    sim: SimSettings,
    course: Course,
    trace_every: Option<usize>,
    hook: Option<SensorHook>,
) -> Result<Outcome, ExpError> {
    let limits = &controller.config().mpc.limits;
    let acc = (
        limits.base_acceleration_m_s2,
        limits.yaw_acceleration_rad_s2,
    );
    let leg = controller.model().leg.clone();
    let script = Script::course(&course);
    let mut run = PlantRun::new(plant, sim, trace_every, acc, leg)?;
    match hook {
        Some(hook) => {
            let mut pilot = WithSensorHook {
                pilot: controller,
                hook,
            };
            run.run(&mut pilot, &script)?;
        }
        None => {
            run.run(&mut controller, &script)?;
        }
    }
    Ok(run.finish())
}

/// A fresh plant with the course meter and this module's meter on it.
struct PlantRun {
    plant: PepperSim,
    course: CourseMeter,
    meter: Meter,
}

impl PlantRun {
    /// The rate-limited reference of the meters uses the accelerations `acc`;
    /// the true body offset is computed through `leg`.
    fn new(
        (urdf, source): (&str, &str),
        sim: SimSettings,
        trace_every: Option<usize>,
        acc: (f64, f64),
        leg: LegKinematics,
    ) -> Result<Self, ExpError> {
        let mu = sim.wheel_friction_mu;
        let plant = PepperSim::from_urdf_str(urdf, source, sim)?;
        let dt = plant.cycle_period_ns() as f64 * 1e-9;
        let mut meter = Meter::new(dt, mu, trace_every, &plant.ground_truth());
        meter.acceleration = acc;
        Ok(Self {
            plant,
            course: CourseMeter::new(acc.0, acc.1, leg),
            meter,
        })
    }

    fn run(&mut self, pilot: &mut impl Pilot, script: &Script) -> Result<u64, ExpError> {
        let meters: &mut [&mut dyn LoopMeter] = &mut [&mut self.meter, &mut self.course];
        Ok(crate::run(pilot, &mut self.plant, script, meters)?)
    }

    /// The outcome: the course meter's summary (sanitised) and this meter's figures.
    fn finish(self) -> Outcome {
        let mut summary = self.course.into_summary();
        sanitize(&mut summary);
        let (extra, trace) = self.meter.finish();
        Outcome {
            summary,
            extra,
            trace,
        }
    }
}

/// The plant alone for `duration_s`: wheels commanded to zero speed (the
/// wheel servos hold the base), leg joints held at the initial posture; no MPC.
pub fn plant_only(
    sim: SimSettings,
    duration_s: f64,
    trace_every: Option<usize>,
) -> Result<Outcome, ExpError> {
    let mut pilot = HoldPosture {
        leg_joint_targets_rad: sim.initial_leg_joint_positions_rad,
    };
    let leg = omnimpc_model::RobotModel::pepper()?.leg;
    let builtin = (omnimpc_model::PEPPER_URDF, omnimpc_model::BUILTIN_SOURCE);
    let mut run = PlantRun::new(builtin, sim, trace_every, (1.0, 1.0), leg)?;
    // Trace times counted as `(k + 1) dt`, as this runner always has.
    run.meter.time_from_index = true;
    let script = Script {
        duration_s: Some(duration_s),
        ..Script::default()
    };
    run.run(&mut pilot, &script)?;
    Ok(run.finish())
}

/// A course from `(start_s, vx, vy, wz)` legs.
pub fn course(legs: &[(f64, f64, f64, f64)], duration_s: f64) -> Course {
    Course {
        legs: legs
            .iter()
            .map(|&(start_s, vx_m_s, vy_m_s, wz_rad_s)| CourseLeg {
                start_s,
                vx_m_s,
                vy_m_s,
                wz_rad_s,
            })
            .collect(),
        duration_s,
    }
}

/// Format a float with `d` decimals; `-` for NaN.
pub fn f(v: f64, d: usize) -> String {
    if v.is_nan() {
        "-".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{v:.d$}")
    }
}

/// The detail of a check comparing two figures, `"{a_label}A vs {b_label}B unit"`
/// with `digits` decimals (the labels carry their own trailing space).
pub fn versus(a_label: &str, a: f64, b_label: &str, b: f64, digits: usize, unit: &str) -> String {
    format!(
        "{a_label}{} vs {b_label}{} {unit}",
        f(a, digits),
        f(b, digits)
    )
}

/// A check named `name` that the first `(label, value)` figure compares to
/// the second as `order` (`Less`: below it, `Greater`: above it; a NaN fails),
/// detailed as [`versus`].
pub fn compare(
    name: impl Into<String>,
    (a_label, a): (&str, f64),
    order: Ordering,
    (b_label, b): (&str, f64),
    (digits, unit): (usize, &str),
) -> Check {
    let passed = a.partial_cmp(&b) == Some(order);
    Check::new(name, passed, versus(a_label, a, b_label, b, digits, unit))
}

/// The quick grid's values with `quick`, else the full grid's.
pub fn grid<T>(quick: bool, quick_grid: Vec<T>, full_grid: Vec<T>) -> Vec<T> {
    if quick { quick_grid } else { full_grid }
}

/// `yes` / `no`.
pub fn yn(b: bool) -> String {
    if b { "yes".into() } else { "no".into() }
}

/// A closed-loop case described declaratively: a named course, a TOML patch
/// of the controller configuration and one of the plant's settings. Most
/// experiments are grids of these; a new variant is a new TOML snippet.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ClosedCase {
    /// Course name (see [`named_course`]).
    pub course: String,
    /// Controller configuration patch (TOML over the defaults of `data/pepper.toml`).
    pub config: String,
    /// Plant settings patch (TOML over `SimSettings::default()`).
    pub sim: String,
    /// Sample the time series every this many cycles (0 = no trace).
    pub trace_every: usize,
    /// Free labels the summary groups by (variant, disturbance, ...).
    pub tags: BTreeMap<String, String>,
    /// Numeric labels (latency, alpha, slope, ...).
    pub values: BTreeMap<String, f64>,
}

impl ClosedCase {
    /// A tag's value (empty if absent).
    pub fn tag(&self, key: &str) -> &str {
        self.tags.get(key).map_or("", String::as_str)
    }
    /// A numeric label (NaN if absent).
    pub fn value(&self, key: &str) -> f64 {
        self.values.get(key).copied().unwrap_or(f64::NAN)
    }
}

/// Run a [`ClosedCase`].
pub fn run_closed_case(params: &serde_json::Value) -> Result<serde_json::Value, ExpError> {
    let case: ClosedCase = serde_json::from_value(params.clone())?;
    let config = Config::from_toml_str(&case.config, "experiment config patch")?;
    let sim = SimSettings::from_toml_str(&case.sim)?;
    let course = named_course(&case.course)?;
    let trace = (case.trace_every > 0).then_some(case.trace_every);
    let outcome = closed_loop(config, sim, course, trace)?;
    Ok(serde_json::to_value(outcome)?)
}

/// A course that stands still, holds the velocity `[vx, vy, wz]` from `start_s`
/// to `stop_s`, then stands still again until `duration_s`.
fn pulse(v: [f64; 3], start_s: f64, stop_s: f64, duration_s: f64) -> Course {
    course(
        &[
            (0.0, 0.0, 0.0, 0.0),
            (start_s, v[0], v[1], v[2]),
            (stop_s, 0.0, 0.0, 0.0),
        ],
        duration_s,
    )
}

/// A course that stands still, drives forward at `vx1` from `times[0]`, at
/// `vx2` from `times[1]`, stands still again from `times[2]` until `duration_s`.
fn forward_back(vx1: f64, vx2: f64, times: [f64; 3], duration_s: f64) -> Course {
    course(
        &[
            (0.0, 0.0, 0.0, 0.0),
            (times[0], vx1, 0.0, 0.0),
            (times[1], vx2, 0.0, 0.0),
            (times[2], 0.0, 0.0, 0.0),
        ],
        duration_s,
    )
}

/// The courses of the experiments by name.
pub fn named_course(name: &str) -> Result<Course, ExpError> {
    Ok(match name {
        "standard" => Course::standard(),
        "limits" => crate::courses::limits_course(),
        "stand" => course(&[(0.0, 0.0, 0.0, 0.0)], 6.0),
        "stand-long" => course(&[(0.0, 0.0, 0.0, 0.0)], 10.0),
        "step03" => pulse([0.3, 0.0, 0.0], 0.5, 4.5, 7.0),
        "sideways" => pulse([0.0, 0.2, 0.0], 0.5, 4.0, 6.0),
        "spin" => pulse([0.0, 0.0, 1.0], 0.5, 3.5, 5.0),
        "circle" => pulse([0.3, 0.0, 0.5], 0.5, 8.0, 10.0),
        "circle-slow" => pulse([0.2, 0.0, 0.3], 0.5, 21.5, 24.0),
        "fast1" => pulse([1.0, 0.0, 0.0], 0.5, 4.5, 7.0),
        "side1" => pulse([0.0, 1.0, 0.0], 0.5, 4.5, 7.0),
        "diag" => pulse([0.8, 0.8, 0.0], 0.5, 4.5, 7.0),
        "fast-turn" => pulse([1.0, 0.0, 2.5], 0.5, 4.5, 7.0),
        "spin3" => pulse([0.0, 0.0, 3.0], 0.5, 3.5, 5.0),
        "reverse" => forward_back(0.5, -0.5, [0.5, 3.0, 5.5], 8.0),
        "step05" => forward_back(0.5, -0.3, [0.5, 3.0, 5.5], 8.0),
        "drive-up" => pulse([0.3, 0.0, 0.0], 2.0, 6.0, 9.0),
        "drive-side" => pulse([0.0, 0.2, 0.0], 2.0, 6.0, 9.0),
        "up-down" => forward_back(0.3, -0.3, [1.0, 4.0, 7.0], 9.0),
        "ramp-drive" => pulse([0.3, 0.0, 0.0], 0.5, 11.5, 12.0),
        other => return Err(format!("unknown course {other:?}").into()),
    })
}
