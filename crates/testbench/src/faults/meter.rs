//! What a fault run did: the outcome from the ground truth, the worst
//! command, and what the controller's diagnostics said.

use std::collections::BTreeMap;

use omnimpc_controller::{CycleFault, FallbackState, FrameTime};
use serde::Serialize;

use super::{Fault, Scenario};
use crate::TestbenchError;
use crate::closed_loop::CourseSummary;
use crate::run_loop::{Cycle, Meter};

/// How a fault run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The controller never fell back to its safe stop (it may have held
    /// its last plan for a few cycles) and the robot stands.
    KeptGoing,
    /// The controller stopped the robot safely at some point (fallback
    /// `stopping` or mode `safe_stop`) and the robot stands.
    SafeStop,
    /// The robot fell (the simulator's fall criterion).
    Fell,
}

impl Outcome {
    /// Short name, as in the JSON.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::KeptGoing => "kept going",
            Outcome::SafeStop => "safe stop",
            Outcome::Fell => "fell",
        }
    }
}

/// One row of the fault table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FaultRow {
    /// The fault ([`Fault::name`]).
    pub fault: String,
    /// The scenario ([`Scenario::name`]).
    pub scenario: String,
    /// How it ended.
    pub outcome: Outcome,
    /// Whether the last cycle had a fresh plan with the fallback nominal
    /// (control resumed after the fault).
    pub resumed: bool,
    /// Control cycles run.
    pub cycles: u64,
    /// Largest |wheel speed command|, rad/s.
    pub worst_wheel_command_rad_s: f64,
    /// Largest change of a leg joint command from one cycle to the next, rad.
    pub worst_leg_command_step_rad: f64,
    /// Commands with a non-finite value (must be 0).
    pub non_finite_commands: u64,
    /// Largest true base inclination from the ground normal, deg.
    pub max_tilt_deg: f64,
    /// RMS of the true base velocity minus the reference rate-limited at the
    /// configured acceleration, over the run, m/s ([`CourseSummary`]).
    pub tracking_rms_m_s: f64,
    /// Distance the base travelled, m.
    pub travel_m: f64,
    /// True base speed at the end (both scenarios end with a zero reference), m/s.
    pub final_speed_m_s: f64,
    /// Cycles after the fault's start ([`Fault::start_s`]) without a fresh plan.
    pub fault_cycles: u64,
    /// Cycles from the fault's start to the last cycle without a fresh plan
    /// plus one (0: none), a bound on how long control took to resume.
    pub last_fault_cycle: u64,
    /// What the diagnostics said after the fault's start: how many cycles
    /// had each `fault`, `frame_time`, `fallback` and `mode` other than the
    /// nominal (`fault:solver_failed`, `frame_time:jump`, `fallback:holding`,
    /// `mode:safe_stop`, ...), and `sensor_rejected` / `leg_ik_failed`.
    pub diagnostics: BTreeMap<String, u64>,
    /// The most frames rejected in a row for their timestamps.
    pub max_rejected_frames: u32,
}

impl FaultRow {
    /// The diagnostics' counts as `name×count, ...` (`-` if none).
    pub fn diagnostics_text(&self) -> String {
        if self.diagnostics.is_empty() {
            return "-".into();
        }
        self.diagnostics
            .iter()
            .map(|(k, v)| format!("{k}×{v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Measures a [`FaultRow`].
#[derive(Clone, Debug)]
pub struct FaultMeter {
    row: FaultRow,
    stopped: bool,
    fell: bool,
    previous_legs: Option<[f64; 3]>,
    start_s: f64,
    start_cycle: Option<u64>,
}

impl FaultMeter {
    /// A meter for `fault` in `scenario`.
    pub fn new(fault: Fault, scenario: Scenario) -> Self {
        Self {
            row: FaultRow {
                fault: fault.name(),
                scenario: scenario.name().into(),
                outcome: Outcome::KeptGoing,
                resumed: false,
                cycles: 0,
                worst_wheel_command_rad_s: 0.0,
                worst_leg_command_step_rad: 0.0,
                non_finite_commands: 0,
                max_tilt_deg: 0.0,
                tracking_rms_m_s: 0.0,
                travel_m: 0.0,
                final_speed_m_s: 0.0,
                fault_cycles: 0,
                last_fault_cycle: 0,
                diagnostics: BTreeMap::new(),
                max_rejected_frames: 0,
            },
            stopped: false,
            fell: false,
            previous_legs: None,
            start_s: fault.start_s(),
            start_cycle: None,
        }
    }

    /// The row, with the non-finite commands the plant counted and the
    /// course meter's figures.
    pub fn into_row(mut self, non_finite_commands: u64, course: &CourseSummary) -> FaultRow {
        self.row.non_finite_commands = self.row.non_finite_commands.max(non_finite_commands);
        self.row.tracking_rms_m_s = course.tracking_rms_m_s;
        self.row.travel_m = course.travel_m;
        self.row.outcome = if self.fell {
            Outcome::Fell
        } else if self.stopped {
            Outcome::SafeStop
        } else {
            Outcome::KeptGoing
        };
        self.row
    }

    fn count(&mut self, key: String) {
        *self.row.diagnostics.entry(key).or_default() += 1;
    }
}

/// The serde name of a diagnostics enum (`"solver_failed"`).
fn serde_name<T: Serialize>(value: &T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default()
}

impl Meter for FaultMeter {
    fn cycle(&mut self, cycle: &Cycle<'_>) -> Result<(), TestbenchError> {
        let c = cycle.commands;
        let values = c
            .wheel_speed_targets_rad_s
            .iter()
            .chain(&c.leg_joint_targets_rad);
        if values.clone().any(|v| !v.is_finite()) {
            self.row.non_finite_commands += 1;
        }
        for v in c.wheel_speed_targets_rad_s {
            self.row.worst_wheel_command_rad_s = self.row.worst_wheel_command_rad_s.max(v.abs());
        }
        if let Some(previous) = self.previous_legs {
            for (a, b) in previous.iter().zip(&c.leg_joint_targets_rad) {
                self.row.worst_leg_command_step_rad =
                    self.row.worst_leg_command_step_rad.max((a - b).abs());
            }
        }
        self.previous_legs = Some(c.leg_joint_targets_rad);
        self.row.cycles = cycle.index + 1;
        if let Some(truth) = cycle.truth {
            self.fell |= truth.fallen;
            self.row.max_tilt_deg = self.row.max_tilt_deg.max(truth.tilt_rad.to_degrees());
            let [vx, vy, _] = truth.base_velocity_m_s;
            self.row.final_speed_m_s = vx.hypot(vy);
        }
        let Some(controller) = cycle.controller else {
            return Ok(());
        };
        let d = *controller.diagnostics();
        let stopping = d.fallback == Some(FallbackState::Stopping) || d.mode_name() == "safe_stop";
        self.stopped |= stopping;
        self.row.resumed = d.fault == CycleFault::None
            && d.fallback == Some(FallbackState::Nominal)
            && d.mode_name() != "safe_stop";
        // Time from the plant's clock, not the loop's (a dropout or an
        // irregular period makes them differ): when the frame was read.
        let after = cycle
            .truth
            .is_none_or(|t| t.time_s - cycle.dt_s >= self.start_s - 1e-9);
        if !after {
            return Ok(());
        }
        let start = *self.start_cycle.get_or_insert(cycle.index);
        if d.fault != CycleFault::None {
            self.row.fault_cycles += 1;
            self.row.last_fault_cycle = cycle.index - start + 1;
            self.count(format!("fault:{}", serde_name(&d.fault)));
        }
        // The first frame of a run is `first` by definition: not a finding.
        let first = cycle.index == 0 && d.frame_time == FrameTime::First;
        if d.frame_time != FrameTime::Regular && !first {
            self.count(format!("frame_time:{}", d.frame_time.name()));
        }
        match d.fallback {
            Some(FallbackState::Holding(_)) => self.count("fallback:holding".into()),
            Some(FallbackState::Stopping) => self.count("fallback:stopping".into()),
            _ => {}
        }
        let mode = d.mode_name();
        if mode != "balanced" && !mode.is_empty() {
            self.count(format!("mode:{mode}"));
        }
        if d.sensor_rejected {
            self.count("sensor_rejected".into());
        }
        if d.leg_ik_failed {
            self.count("leg_ik_failed".into());
        }
        self.row.max_rejected_frames = self.row.max_rejected_frames.max(d.rejected_frames);
        Ok(())
    }
}

/// The rows as a Markdown table (docs/faults.md).
pub fn fault_table(rows: &[FaultRow]) -> String {
    let mut out = String::from(
        "| fault | scenario | outcome | resumed | worst wheel cmd (rad/s) | worst leg step (rad) \
         | non-finite | max tilt (°) | tracking RMS (m/s) | travel (m) | end speed (m/s) \
         | cycles w/o fresh plan | diagnostics |\n\
         |---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {:.2} | {:.3} | {} | {:.1} | {:.3} | {:.2} | {:.3} | {} | {} |\n",
            r.fault,
            r.scenario,
            r.outcome.name(),
            if r.resumed { "yes" } else { "no" },
            r.worst_wheel_command_rad_s,
            r.worst_leg_command_step_rad,
            r.non_finite_commands,
            r.max_tilt_deg,
            r.tracking_rms_m_s,
            r.travel_m,
            r.final_speed_m_s,
            r.fault_cycles,
            r.diagnostics_text(),
        ));
    }
    out
}
