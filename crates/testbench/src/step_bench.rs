//! The whole `Controller::step` over recorded courses (issue 21, the step
//! profiled as a whole): the sensor frames and references of the standard
//! course on flat ground (standing, straight, a turn, a stop) and on a 5°
//! slope are recorded once (closed loop, defaults, no clock), and the
//! frames of the pushes of [`crate::tilting_bench`] (tilting cycles); each
//! is replayed into a fresh controller and every step is timed and
//! classified by mode: `balanced` (no yaw replan), `replan` (the balanced
//! problem turned its rows), `tilting`, `other` (landing, safe stop). The
//! criterion benchmark `cargo bench -p omnimpc-testbench --bench step` and
//! the benchmark page (`cargo xtask bench --markdown`) use it.

use std::time::Instant;

use omnimpc_controller::{Config, Controller, Course};
use omnimpc_hw_interface::{CommandFrame, SensorFrame};
use omnimpc_sim::{PepperSim, SimSettings};
use omnimpc_supervisor::Mode;
use serde::Serialize;

use crate::TestbenchError;
use crate::cpu_bench::StepFigure;
use crate::run_loop::Pilot;
use crate::script::Script;
use crate::stats::{percentile, sorted};

/// The frames of one recorded run, with the reference in force at each.
#[derive(Clone, Debug)]
pub struct RecordedRun {
    /// `flat`, `slope` or `push <deg>°`.
    pub name: String,
    /// Per cycle: the velocity reference `[vx, vy, wz]` and the sensor frame.
    pub frames: Vec<([f64; 3], SensorFrame)>,
}

/// The kind of a control cycle (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepMode {
    /// Balanced, the rows as before.
    Balanced,
    /// Balanced with a yaw replan.
    Replan,
    /// Tilting (the impact search).
    Tilting,
    /// Landing or safe stop.
    Other,
}

impl StepMode {
    /// The modes in table order.
    pub const ALL: [StepMode; 4] = [Self::Balanced, Self::Replan, Self::Tilting, Self::Other];

    /// The name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Balanced => "balanced",
            Self::Replan => "replan",
            Self::Tilting => "tilting",
            Self::Other => "other",
        }
    }
}

/// A controller recording what it is given.
struct Recorder {
    controller: Controller,
    reference: [f64; 3],
    frames: Vec<([f64; 3], SensorFrame)>,
}

impl Pilot for Recorder {
    fn set_velocity_reference(
        &mut self,
        r: [f64; 3],
    ) -> Result<(), omnimpc_controller::ControllerError> {
        self.reference = r;
        Pilot::set_velocity_reference(&mut self.controller, r)
    }

    fn step(&mut self, time_s: f64, sensors: &SensorFrame) -> CommandFrame {
        self.frames.push((self.reference, *sensors));
        Pilot::step(&mut self.controller, time_s, sensors)
    }

    fn controller(&self) -> Option<&Controller> {
        Some(&self.controller)
    }
}

/// Record the standard course on flat ground (`flat`) and on a 5° slope
/// uphill (`slope`), and the tilting pushes (`push 0°`, ..).
pub fn record_runs() -> Result<Vec<RecordedRun>, TestbenchError> {
    let mut runs = Vec::new();
    for (name, slope_pitch_deg) in [("flat", 0.0), ("slope", 5.0)] {
        let settings = SimSettings {
            slope_pitch_deg,
            ..SimSettings::default()
        };
        let mut sim = PepperSim::from_urdf_str(omnimpc_model::PEPPER_URDF, "pepper", settings)?;
        let mut recorder = Recorder {
            controller: Controller::new(Config::default())?,
            reference: [0.0; 3],
            frames: Vec::with_capacity(1000),
        };
        crate::run(
            &mut recorder,
            &mut sim,
            &Script::course(&Course::standard()),
            &mut [],
        )?;
        runs.push(RecordedRun {
            name: name.to_owned(),
            frames: recorder.frames,
        });
    }
    for push in crate::tilting_bench::record_pushes()? {
        runs.push(RecordedRun {
            name: format!("push {}°", push.direction_deg),
            frames: push.frames.into_iter().map(|f| ([0.0; 3], f)).collect(),
        });
    }
    Ok(runs)
}

/// One timed step.
#[derive(Clone, Copy, Debug)]
pub struct TimedStep {
    /// Its kind.
    pub mode: StepMode,
    /// Wall time of `Controller::step`, µs.
    pub step_us: f64,
}

/// Replay `run` into a fresh default controller (no clock: the commands are
/// those recorded), timing every step.
pub fn time_steps(run: &RecordedRun) -> Result<Vec<TimedStep>, TestbenchError> {
    time_steps_counted(run, &|| 0).map(|(steps, _)| steps)
}

/// [`time_steps`], also returning the allocations the steps made, from
/// `allocations()` (the calling thread's count of a counting allocator, read
/// before and after each step).
pub fn time_steps_counted(
    run: &RecordedRun,
    allocations: &dyn Fn() -> usize,
) -> Result<(Vec<TimedStep>, usize), TestbenchError> {
    let mut controller = Controller::new(Config::default())?;
    let mut out = Vec::with_capacity(run.frames.len());
    let mut allocated = 0usize;
    for (reference, frame) in &run.frames {
        Pilot::set_velocity_reference(&mut controller, *reference)?;
        let before = allocations();
        let start = Instant::now();
        let commands = controller.step(frame);
        let step_us = start.elapsed().as_secs_f64() * 1e6;
        allocated += allocations().wrapping_sub(before);
        std::hint::black_box(&commands);
        out.push(TimedStep {
            mode: step_mode(&controller),
            step_us,
        });
    }
    Ok((out, allocated))
}

/// The kind of the controller's last cycle.
pub fn step_mode(controller: &Controller) -> StepMode {
    match controller.diagnostics().mode {
        Some(Mode::Balanced) if controller.yaw_replanned() => StepMode::Replan,
        Some(Mode::Balanced) => StepMode::Balanced,
        Some(Mode::Tilting { .. }) => StepMode::Tilting,
        _ => StepMode::Other,
    }
}

/// The figures of the steps of `mode` (zero steps: all zero).
pub fn figure(steps: &[TimedStep], mode: StepMode) -> StepFigure {
    figure_of(steps.iter().filter(|s| s.mode == mode))
}

/// The figures of every step, whatever its kind (zero steps: all zero).
pub fn figure_all(steps: &[TimedStep]) -> StepFigure {
    figure_of(steps.iter())
}

/// The figures of `steps`.
fn figure_of<'a>(steps: impl Iterator<Item = &'a TimedStep>) -> StepFigure {
    let times = sorted(steps.map(|s| s.step_us).collect());
    if times.is_empty() {
        return StepFigure::default();
    }
    StepFigure {
        median_us: percentile(&times, 50.0),
        p99_us: percentile(&times, 99.0),
        max_us: times[times.len() - 1],
        steps: times.len(),
    }
}

/// The Markdown table rows (`| run | mode | steps | median | p99 | max |`,
/// µs) of the kinds of cycle among `steps` of run `name` (none for a kind
/// absent), then the row `all cycles` over every step of the run.
pub fn markdown_rows(name: &str, steps: &[TimedStep]) -> String {
    rows(name, steps, true)
}

/// [`markdown_rows`] without the `all cycles` row (for steps of one kind).
pub fn markdown_kind_rows(name: &str, steps: &[TimedStep]) -> String {
    rows(name, steps, false)
}

/// The rows of [`markdown_rows`], the `all cycles` one if `with_all`.
fn rows(name: &str, steps: &[TimedStep], with_all: bool) -> String {
    let mut out = String::new();
    let kinds = StepMode::ALL.map(|mode| (mode.name(), figure(steps, mode)));
    let all = with_all.then(|| ("all cycles", figure_all(steps)));
    for (kind, f) in kinds.into_iter().chain(all) {
        if f.steps > 0 {
            out += &format!(
                "| {name} | {kind} | {} | {:.1} | {:.1} | {:.1} |\n",
                f.steps, f.median_us, f.p99_us, f.max_us
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_all_cycles_row_covers_every_step_of_the_run() {
        // 100 balanced steps of 10 µs, one replan of 500 µs, one safe stop of 40 µs
        let step = |mode, step_us| TimedStep { mode, step_us };
        let mut steps = vec![step(StepMode::Balanced, 10.0); 100];
        steps.push(step(StepMode::Replan, 500.0));
        steps.push(step(StepMode::Other, 40.0));
        let all = figure_all(&steps);
        assert_eq!(all.steps, 102);
        assert_eq!(all.max_us, 500.0);
        // the nearest rank of 99 % of 102 steps is the 101st: the safe stop
        assert_eq!(all.p99_us, 40.0);
        let rows = markdown_rows("flat", &steps);
        let lines: Vec<&str> = rows.lines().collect();
        assert_eq!(lines.len(), 4, "{rows}");
        assert_eq!(
            lines[3],
            "| flat | all cycles | 102 | 10.0 | 40.0 | 500.0 |"
        );
        assert!(lines[1].starts_with("| flat | replan | 1 |"), "{rows}");
        assert_eq!(markdown_kind_rows("flat", &steps).lines().count(), 3);
    }
}
