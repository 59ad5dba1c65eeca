//! Replay a recorded MCAP log through the full controller pipeline.

use std::path::Path;
use std::time::Instant;

use omnimpc_controller::{Config, Controller, ControllerError};
use omnimpc_hw_interface::log::{ARM_OFFSET_TOPIC, ArmOffsetMessage, McapReplay, RecordedLog};
use omnimpc_hw_interface::{CommandFrame, RobotDriver, SensorFrame};
use serde::Serialize;

use crate::closed_loop::RunError;
use crate::meters::TimingMeter;
use crate::recording::{
    CONFIG_METADATA_NAME, CONFIG_TOML_KEY, REFERENCE_TOPIC, Recording, RecordingContent,
    ReferenceMessage,
};
use crate::run_loop::{Cycle, Meter, Observer, Pilot};
use crate::script::{References, Script};
use crate::stats::{median, percentile, sorted};
use crate::tilting_bench::{cpu_s_since, thread_cpu_ns};

/// What a replay did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ReplaySummary {
    /// Sensor frames replayed.
    pub frames: u64,
    /// Time span of the log, s.
    pub duration_s: f64,
    /// Modes the controller was in.
    pub modes: Vec<String>,
    /// Largest |recomputed - recorded| over every command field (rad/s or rad);
    /// 0 means bit-for-bit identical values; `null` in JSON when the log holds no commands.
    pub max_command_diff: Option<f64>,
    /// Whether every recomputed command equals the recorded one bit for bit.
    pub bit_identical: bool,
    /// Median QP solve time, µs (wall clock).
    pub qp_time_median_us: f64,
    /// 99th percentile QP solve time, µs.
    pub qp_time_p99_us: f64,
    /// Median wall time of `Controller::step` per cycle, µs (the whole
    /// cycle: estimation, mode, formulation, solve, decode, actuation,
    /// diagnostics).
    pub step_time_median_us: f64,
    /// 99th percentile of the step's wall time, µs.
    pub step_time_p99_us: f64,
    /// Largest step wall time, µs.
    pub step_time_max_us: f64,
    /// Log duration divided by the wall time of the replay loop (reading
    /// each frame, stepping the controller, comparing and writing); the
    /// set-up before it is [`setup_s`](Self::setup_s).
    pub realtime_factor: f64,
    /// Log duration divided by the CPU time the replaying thread spent in
    /// that loop: the factor without the time other processes took the CPU
    /// (`None` where the thread clock is unavailable).
    pub cpu_realtime_factor: Option<f64>,
    /// Wall time before the replay loop, s: reading and checking the log,
    /// building the controller (its solvers, the tilt-recovery candidates and
    /// their first solves). Not in [`realtime_factor`](Self::realtime_factor).
    pub setup_s: f64,
    /// Where the configuration came from.
    pub config_source: String,
    /// Damage found in the log (replay stopped before it), if any.
    pub damage: Option<String>,
}

/// Compares each cycle's commands with the recorded ones and notes the modes.
struct CommandComparison<'a> {
    recorded: &'a [CommandFrame],
    modes: Vec<&'static str>,
    max_diff: Option<f64>,
    identical: bool,
    frames: usize,
}

impl Meter for CommandComparison<'_> {
    fn cycle(&mut self, cycle: &Cycle<'_>) -> Result<(), RunError> {
        if let Some(c) = cycle.controller {
            let mode = c.diagnostics().mode_name();
            if !self.modes.contains(&mode) {
                self.modes.push(mode);
            }
        }
        let commands = cycle.commands;
        if let Some(recorded) = self.recorded.get(self.frames) {
            let pairs = commands
                .wheel_speed_targets_rad_s
                .iter()
                .zip(&recorded.wheel_speed_targets_rad_s)
                .chain(
                    commands
                        .leg_joint_targets_rad
                        .iter()
                        .zip(&recorded.leg_joint_targets_rad),
                );
            for (a, b) in pairs {
                self.identical &= a.to_bits() == b.to_bits();
                let d = (a - b).abs();
                self.max_diff = Some(self.max_diff.map_or(d, |m: f64| m.max(d)));
            }
            self.identical &= commands.timestamp_ns == recorded.timestamp_ns;
        } else {
            self.identical = false;
        }
        self.frames += 1;
        Ok(())
    }
}

/// The configuration to replay with and where it came from: `config` if
/// given, else the one recorded in the log, else the defaults.
fn replay_config(
    log: &Path,
    recorded: &RecordedLog,
    config: Option<Config>,
) -> Result<(Config, String), RunError> {
    Ok(match config {
        Some(c) => (c, "--config".to_string()),
        None => match recorded
            .metadata
            .get(CONFIG_METADATA_NAME)
            .and_then(|m| m.get(CONFIG_TOML_KEY))
        {
            Some(text) => (
                Config::from_toml_str(
                    text,
                    &format!("{} metadata {CONFIG_METADATA_NAME}", log.display()),
                )?,
                "log metadata".to_string(),
            ),
            None => (Config::default(), "defaults".to_string()),
        },
    })
}

/// The messages of `recorded` on `topic`, decoded, in file order.
fn recorded_messages<T: serde::de::DeserializeOwned>(
    log: &Path,
    recorded: &RecordedLog,
    topic: &'static str,
) -> Result<Vec<T>, RunError> {
    recorded
        .messages_on(topic)
        .map(|message| {
            serde_json::from_slice(&message.data).map_err(|source| RunError::Message {
                log: log.to_path_buf(),
                topic,
                sequence: message.sequence,
                offset: message.offset,
                source,
            })
        })
        .collect()
}

/// The recorded references of `recorded`, by timestamp.
fn recorded_references(
    log: &Path,
    recorded: &RecordedLog,
) -> Result<Vec<ReferenceMessage>, RunError> {
    let mut references: Vec<ReferenceMessage> = recorded_messages(log, recorded, REFERENCE_TOPIC)?;
    references.sort_by_key(|r| r.timestamp_ns);
    Ok(references)
}

/// The recorded arm offsets of `recorded`, by timestamp.
fn recorded_arm_offsets(
    log: &Path,
    recorded: &RecordedLog,
) -> Result<Vec<ArmOffsetMessage>, RunError> {
    let mut offsets: Vec<ArmOffsetMessage> = recorded_messages(log, recorded, ARM_OFFSET_TOPIC)?;
    offsets.sort_by_key(|m| m.timestamp_ns);
    Ok(offsets)
}

/// Replay `log` with `config` (`None`: the configuration recorded in the log,
/// else the defaults), writing recomputed commands and diagnostics to `out`.
pub fn replay(
    log: &Path,
    config: Option<Config>,
    out: Option<&Path>,
) -> Result<ReplaySummary, RunError> {
    replay_observed(log, config, out, |_, _| {})
}

/// The controller with the wall time of each step, µs (room for every
/// frame reserved before the loop).
struct TimedPilot<'a> {
    controller: &'a mut Controller,
    times_us: Vec<f64>,
}

impl Pilot for TimedPilot<'_> {
    fn set_velocity_reference(&mut self, r: [f64; 3]) -> Result<(), ControllerError> {
        Pilot::set_velocity_reference(self.controller, r)
    }

    fn set_trajectory(
        &mut self,
        samples: &[omnimpc_controller::Reference],
    ) -> Result<(), ControllerError> {
        self.controller.set_trajectory(samples)
    }

    fn set_arm_offsets(&mut self, offsets_m: &[[f64; 2]]) -> Result<(), ControllerError> {
        self.controller.set_arm_offsets(offsets_m)
    }

    fn step(&mut self, _time_s: f64, sensors: &SensorFrame) -> CommandFrame {
        let start = Instant::now();
        let command = self.controller.step(sensors);
        self.times_us.push(start.elapsed().as_secs_f64() * 1e6);
        command
    }

    fn controller(&self) -> Option<&Controller> {
        Some(self.controller)
    }
}

/// [`replay`], calling `on_frame(replayed, total)` after every frame (a
/// progress display).
pub fn replay_observed(
    log: &Path,
    config: Option<Config>,
    out: Option<&Path>,
    mut on_frame: impl FnMut(u64, u64),
) -> Result<ReplaySummary, RunError> {
    let setup = Instant::now();
    let mut replay = McapReplay::open(log)?;
    let (config, config_source) = replay_config(log, replay.log(), config)?;
    let script = Script {
        references: References::Recorded(recorded_references(log, replay.log())?),
        arm_offsets: crate::ArmOffsets::Recorded(recorded_arm_offsets(log, replay.log())?),
        ..Script::default()
    };
    // what the loop compares with (the replay driver is borrowed by the loop)
    let recorded_commands = replay.recorded_commands().to_vec();
    let sensor = replay.sensor_frames();
    let frames = sensor.len() as u64;
    let duration_s = match (sensor.first(), sensor.last()) {
        (Some(a), Some(b)) => {
            (b.timestamp_ns - a.timestamp_ns) as f64 * 1e-9 + replay.cycle_period_ns() as f64 * 1e-9
        }
        _ => 0.0,
    };
    let mut controller = Controller::new(config)?;
    controller.set_clock(std::sync::Arc::new(omnimpc_controller::StdClock::new()));
    let mut recording = match out {
        Some(path) => Some(Recording::create(
            path,
            replay.cycle_period_ns(),
            RecordingContent::default(),
        )?),
        None => None,
    };
    let mut timing = TimingMeter::all().with_capacity(frames as usize);
    let mut comparison = CommandComparison {
        recorded: &recorded_commands,
        modes: Vec::with_capacity(8),
        max_diff: None,
        identical: true,
        frames: 0,
    };
    let mut progress = Observer(|cycle: &Cycle<'_>| on_frame(cycle.index + 1, frames));
    let mut timed = TimedPilot {
        controller: &mut controller,
        times_us: Vec::with_capacity(frames as usize),
    };
    let setup_s = setup.elapsed().as_secs_f64();
    let cpu_start = thread_cpu_ns();
    let wall = Instant::now();
    {
        let mut meters: Vec<&mut dyn Meter> = vec![&mut timing, &mut comparison];
        if let Some(r) = recording.as_mut() {
            meters.push(r);
        }
        meters.push(&mut progress);
        crate::run(&mut timed, &mut replay, &script, &mut meters)?;
    }
    let wall_s = wall.elapsed().as_secs_f64();
    let cpu_s = cpu_s_since(cpu_start);
    let steps = sorted(std::mem::take(&mut timed.times_us));
    let index = comparison.frames;
    let factor = |taken_s: f64| {
        if taken_s > 0.0 {
            duration_s / taken_s
        } else {
            f64::INFINITY
        }
    };
    Ok(ReplaySummary {
        frames: index as u64,
        duration_s,
        modes: comparison.modes.iter().map(|m| m.to_string()).collect(),
        max_command_diff: comparison.max_diff,
        bit_identical: comparison.identical && recorded_commands.len() == index,
        qp_time_median_us: timing.median_us(),
        qp_time_p99_us: timing.p99_us(),
        step_time_median_us: median(&steps),
        step_time_p99_us: percentile(&steps, 99.0),
        step_time_max_us: steps.last().copied().unwrap_or(0.0),
        realtime_factor: factor(wall_s),
        cpu_realtime_factor: cpu_s.map(factor),
        setup_s,
        config_source,
        damage: replay.damage().map(|d| d.to_string()),
    })
}
