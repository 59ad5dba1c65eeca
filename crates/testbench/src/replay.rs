//! Replay a recorded MCAP log through the full controller pipeline.

use std::path::Path;
use std::time::Instant;

use omnimpc_controller::{Config, Controller, DIAGNOSTICS_SCHEMA_NAME, diagnostics_json_schema};
use omnimpc_hw_interface::RobotDriver;
use omnimpc_hw_interface::log::{McapLogWriter, McapReplay};
use serde::Serialize;

use crate::closed_loop::{CONFIG_METADATA_NAME, REFERENCE_TOPIC, ReferenceMessage, RunError};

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
    /// Log duration divided by the wall time of the replay loop (reading
    /// each frame, stepping the controller, comparing and writing); the
    /// set-up before it is [`setup_s`](Self::setup_s).
    pub realtime_factor: f64,
    /// Wall time before the replay loop, s: reading and checking the log,
    /// building the controller (its solvers, the tilt-recovery candidates and
    /// their first solves). Not in [`realtime_factor`](Self::realtime_factor).
    pub setup_s: f64,
    /// Where the configuration came from.
    pub config_source: String,
    /// Damage found in the log (replay stopped before it), if any.
    pub damage: Option<String>,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[rank.min(sorted.len() - 1)]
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
    let recorded_log = replay.log().clone();
    let (config, config_source) = match config {
        Some(c) => (c, "--config".to_string()),
        None => match recorded_log
            .metadata
            .get(CONFIG_METADATA_NAME)
            .and_then(|m| m.get("toml"))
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
    };
    let mut references: Vec<ReferenceMessage> = Vec::new();
    for message in recorded_log.messages_on(REFERENCE_TOPIC) {
        let r: ReferenceMessage =
            serde_json::from_slice(&message.data).map_err(|source| RunError::Message {
                log: log.to_path_buf(),
                topic: REFERENCE_TOPIC,
                sequence: message.sequence,
                offset: message.offset,
                source,
            })?;
        references.push(r);
    }
    references.sort_by_key(|r| r.timestamp_ns);
    let mut controller = Controller::new(config)?;
    let start = Instant::now();
    controller.set_clock(Box::new(move || start.elapsed().as_nanos() as u64));
    let mut writer = match out {
        Some(path) => {
            let mut w = McapLogWriter::create(path, Some(replay.cycle_period_ns()))?;
            let channel = w.register_channel(
                "/diagnostics",
                DIAGNOSTICS_SCHEMA_NAME,
                &diagnostics_json_schema(),
            )?;
            Some((w, channel))
        }
        None => None,
    };
    let frames = recorded_log.sensor_frames.len() as u64;
    let mut qp_times = Vec::with_capacity(frames as usize);
    let mut modes: Vec<String> = Vec::new();
    let mut max_diff: Option<f64> = None;
    let mut identical = true;
    let mut next_reference = 0;
    let mut index = 0usize;
    let setup_s = setup.elapsed().as_secs_f64();
    let wall = Instant::now();
    loop {
        let frame = match replay.read_sensors() {
            Ok(f) => f,
            Err(omnimpc_hw_interface::HwError::EndOfData(_)) => break,
            Err(e) => return Err(e.into()),
        };
        while next_reference < references.len()
            && references[next_reference].timestamp_ns <= frame.timestamp_ns
        {
            let r = references[next_reference];
            controller.set_velocity_reference(r.vx_m_s, r.vy_m_s, r.wz_rad_s)?;
            next_reference += 1;
        }
        let commands = controller.step(&frame);
        replay.write_commands(&commands)?;
        let diagnostics = *controller.diagnostics();
        qp_times.push(diagnostics.qp_time_us);
        if !modes.iter().any(|m| m == diagnostics.mode) {
            modes.push(diagnostics.mode.to_string());
        }
        if let Some(recorded) = recorded_log.command_frames.get(index) {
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
                identical &= a.to_bits() == b.to_bits();
                let d = (a - b).abs();
                max_diff = Some(max_diff.map_or(d, |m: f64| m.max(d)));
            }
            identical &= commands.timestamp_ns == recorded.timestamp_ns;
        } else {
            identical = false;
        }
        if let Some((w, channel)) = writer.as_mut() {
            w.write_sensor_frame(&frame)?;
            w.write_command_frame(&commands)?;
            w.write_message(*channel, frame.timestamp_ns, &diagnostics)?;
        }
        index += 1;
        on_frame(index as u64, frames);
    }
    let wall_s = wall.elapsed().as_secs_f64();
    if let Some((w, _)) = writer {
        w.finish()?;
    }
    let sensor = &recorded_log.sensor_frames;
    let duration_s = match (sensor.first(), sensor.last()) {
        (Some(a), Some(b)) => {
            (b.timestamp_ns - a.timestamp_ns) as f64 * 1e-9 + replay.cycle_period_ns() as f64 * 1e-9
        }
        _ => 0.0,
    };
    qp_times.sort_by(f64::total_cmp);
    Ok(ReplaySummary {
        frames: index as u64,
        duration_s,
        modes,
        max_command_diff: max_diff,
        bit_identical: identical && recorded_log.command_frames.len() == index,
        qp_time_median_us: percentile(&qp_times, 0.5),
        qp_time_p99_us: percentile(&qp_times, 0.99),
        realtime_factor: if wall_s > 0.0 {
            duration_s / wall_s
        } else {
            f64::INFINITY
        },
        setup_s,
        config_source,
        damage: replay.damage().map(|d| d.to_string()),
    })
}
