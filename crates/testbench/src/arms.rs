//! The arm-gesture experiment: the simulated robot gestures while it
//! drives (both arms forward and back, then side to side), with the
//! controller told of the gesture ahead ([`ArmOffsets::Planned`]: the
//! upper body's CoM offset over the horizon) and without (the gesture is an
//! unknown disturbance). Judged on the simulator's true CoP margin, the
//! velocity tracking and the wheels lifted.

use std::path::Path;

use omnimpc_controller::{Controller, Course};
use omnimpc_sim::{ArmGesture, PepperSim};
use serde::Serialize;

use crate::TestbenchError;
use crate::arm_offsets::ArmOffsets;
use crate::closed_loop::{CourseRun, CourseSummary, run_script_on_plant};
use crate::courses::leg;
use crate::meters::true_cop_margin;
use crate::script::Script;

/// Stand 0.5 s, 0.4 m/s forward, turn left at 0.5 rad/s from 4 s to 6 s
/// while driving, straight again, stop at 8 s, stand to 10 s.
pub fn gesture_course() -> Course {
    Course {
        legs: vec![
            leg(0.0, 0.0, 0.0),
            leg(0.5, 0.4, 0.0),
            leg(4.0, 0.4, 0.5),
            leg(6.0, 0.4, 0.0),
            leg(8.0, 0.0, 0.0),
        ],
        duration_s: 10.0,
    }
}

/// The gestures of the experiment: both arms 0.3 m forward and back twice
/// (1.6 s each) while accelerating and driving, 0.2 m to the left and back,
/// then to the right and back (1.2 s each) in the turn, and 0.3 m forward
/// once more as the robot brakes to its stop.
pub fn gestures() -> Vec<ArmGesture> {
    let g = |start_s: f64, period_s: f64, cycles: u32, amplitude_m: [f64; 2]| ArmGesture {
        start_s,
        period_s,
        cycles,
        amplitude_m,
    };
    vec![
        g(0.6, 1.6, 2, [0.3, 0.0]),
        g(4.0, 1.2, 1, [0.0, 0.2]),
        g(5.2, 1.2, 1, [0.0, -0.2]),
        g(7.4, 1.6, 1, [0.3, 0.0]),
    ]
}

/// The arms' part of the upper body's mass, `m_arms / m_c`: the plant's
/// arm links over the controller's upper-body mass.
pub fn arm_share(run: &CourseRun) -> Result<f64, TestbenchError> {
    let sim = PepperSim::from_urdf_str(
        omnimpc_model::PEPPER_URDF,
        omnimpc_model::BUILTIN_SOURCE,
        run.sim.clone(),
    )?;
    let controller = Controller::new(run.config.clone())?;
    let upper = controller.model().reduced.masses[1].mass_kg;
    Ok(sim.arm_mass_kg().unwrap_or(0.0) / upper)
}

/// The CoP shift the forward gesture ([`gestures`]' first) causes at its
/// peak when nothing compensates it, m, and the upper body's CoM offset
/// `share A` it comes from, m: the two-mass CoP of docs/math.md §4 with the
/// upper body offset by `share A` and accelerated by `share A w² / 2` at
/// mid-period (`w = 2 pi / period`).
pub fn forward_gesture_cop_shift(run: &CourseRun) -> Result<(f64, f64), TestbenchError> {
    let controller = Controller::new(run.config.clone())?;
    let reduced = &controller.model().reduced;
    let upper = &reduced.masses[1];
    let forward = &gestures()[0];
    let w = 2.0 * std::f64::consts::PI / forward.period_s;
    let d = arm_share(run)? * forward.amplitude_m[0];
    let g = controller.model().gravity_m_s2;
    let shift =
        upper.mass_kg / reduced.total_mass_kg() * (d + upper.height_m / g * 0.5 * d * w * w);
    Ok((shift, d))
}

/// One run of the experiment.
#[derive(Clone, Debug, Serialize)]
pub struct ArmsRun {
    /// `"none"` (no gesture), `"unknown"` (gesture, not told) or `"told"`.
    pub case: &'static str,
    /// The course meter's summary.
    pub summary: CourseSummary,
    /// RMS of the true CoP margin over the run, m.
    pub cop_margin_rms_m: f64,
    /// Mean of the true CoP margin over the run, m.
    pub cop_margin_mean_m: f64,
    /// Largest planned upper-body offset told to the controller, m.
    pub max_told_offset_m: f64,
    /// When the true CoP margin was smallest, s from the start.
    pub min_margin_time_s: f64,
}

/// Run the gesture course: `gesture` on the plant or not, `told` the
/// controller or not; recorded to `record` if given.
pub fn run_arms_case(
    base: &CourseRun,
    gesture: bool,
    told: bool,
    record: Option<&Path>,
) -> Result<ArmsRun, TestbenchError> {
    let mut run = CourseRun {
        course: gesture_course(),
        ..base.clone()
    };
    let gestures = gestures();
    if gesture {
        run.sim.arm_gestures.extend(gestures.iter().cloned());
    }
    let share = arm_share(&run)?;
    let script = Script {
        arm_offsets: if told {
            ArmOffsets::Planned { gestures, share }
        } else {
            ArmOffsets::None
        },
        ..Script::course(&run.course)
    };
    let (mut sum, mut sum2, mut count, mut told_max) = (0.0, 0.0, 0usize, 0.0f64);
    let (mut min, mut min_at) = (f64::INFINITY, 0.0);
    let summary = run_script_on_plant(
        &run,
        &script,
        omnimpc_model::PEPPER_URDF,
        omnimpc_model::BUILTIN_SOURCE,
        record,
        |t, c, truth| {
            let m = true_cop_margin(truth);
            if m < min {
                (min, min_at) = (m, t);
            }
            if m.is_finite() {
                sum += m;
                sum2 += m * m;
                count += 1;
            }
            for d in c.arm_offsets() {
                told_max = told_max.max(d[0].hypot(d[1]));
            }
        },
    )?;
    let n = count.max(1) as f64;
    Ok(ArmsRun {
        case: match (gesture, told) {
            (false, _) => "none",
            (true, false) => "unknown",
            (true, true) => "told",
        },
        summary,
        cop_margin_rms_m: (sum2 / n).sqrt(),
        cop_margin_mean_m: sum / n,
        max_told_offset_m: told_max,
        min_margin_time_s: min_at,
    })
}

/// The three runs: no gesture, the gesture unknown, the gesture told.
pub fn arms_experiment(base: &CourseRun) -> Result<Vec<ArmsRun>, TestbenchError> {
    Ok(vec![
        run_arms_case(base, false, false, None)?,
        run_arms_case(base, true, false, None)?,
        run_arms_case(base, true, true, None)?,
    ])
}

/// The runs as a markdown table.
pub fn arms_table(runs: &[ArmsRun]) -> String {
    let mut s = String::from(
        "| gesture | min true CoP margin (cm) | mean (cm) | RMS (cm) | tracking RMS (m/s) | raw RMS (m/s) | wheels lifted | max tilt (°) | largest offset told (cm) | smallest margin at (s) |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in runs {
        let m = &r.summary;
        s.push_str(&format!(
            "| {} | {:.2} | {:.2} | {:.2} | {:.4} | {:.4} | {} | {:.2} | {:.1} | {:.2} |\n",
            match r.case {
                "none" => "none",
                "unknown" => "gesture, not told",
                _ => "gesture, told ahead",
            },
            100.0 * m.min_cop_margin_m,
            100.0 * r.cop_margin_mean_m,
            100.0 * r.cop_margin_rms_m,
            m.tracking_rms_m_s,
            m.raw_tracking_rms_m_s,
            m.cycles_with_a_wheel_lifted,
            m.max_tilt_deg,
            100.0 * r.max_told_offset_m,
            r.min_margin_time_s,
        ));
    }
    s
}
