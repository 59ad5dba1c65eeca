//! Traction on a μ = 0.3 floor, flat and uphill up to 8°, with and without
//! the MPC's traction rows (`limits.traction_mu`): prints a markdown table of
//! the planned traction against its cap (over the rows' samples, from the
//! controller's plan and the model's traction maps) and the plant's measured
//! slip (commanded rim speed minus the ground speed under each touching
//! wheel, from the ground truth).
//!
//! `cargo run -p omnimpc-testbench --release --example slip`

use omnimpc_controller::{Config, Course, CourseLeg};
use omnimpc_model::gravity_on_slope;
use omnimpc_sim::SimSettings;
use omnimpc_testbench::closed_loop::{CourseRun, run_course_observed};

/// Floor friction of every run.
const MU: f64 = 0.3;

/// Stand 1 s, 0.5 m/s uphill from 1 s to 4 s, stop; 6 s.
fn course() -> Course {
    let leg = |start_s: f64, vx_m_s: f64| CourseLeg {
        start_s,
        vx_m_s,
        vy_m_s: 0.0,
        wz_rad_s: 0.0,
    };
    Course {
        legs: vec![leg(0.0, 0.0), leg(1.0, 0.5), leg(4.0, 0.0)],
        duration_s: 6.0,
    }
}

/// What one run measured.
#[derive(Default)]
struct Figures {
    /// Largest `|f_i| / N_i` the plan asked for over the rows' samples.
    planned_mu: f64,
    /// Largest traction slack of the plans (units of the normal load).
    slack: f64,
    /// RMS and largest measured slip of the touching wheels, m/s.
    slip_sq: f64,
    slip_n: f64,
    slip_max: f64,
    /// Cycles with a wheel's traction at 98 % of its friction cap.
    sliding_cycles: u64,
    travel_m: f64,
    fallen: bool,
    /// Controller cycles and the QP's active-set iterations over them.
    cycles: u64,
    qp_iterations: u64,
}

fn run(slope_deg: f64, rows: Option<usize>) -> Result<Figures, Box<dyn std::error::Error>> {
    let mut config = Config::default();
    if let Some(samples) = rows {
        config.mpc.limits.traction_mu = MU;
        config.mpc.limits.traction_samples = samples;
    }
    let samples = config.mpc.limits.traction_samples;
    let sim = SimSettings {
        wheel_friction_mu: MU,
        slope_pitch_deg: slope_deg,
        ..SimSettings::default()
    };
    let model = omnimpc_model::RobotModel::pepper()?;
    let traction = model.traction()?;
    let masses: Vec<f64> = model.reduced.masses.iter().map(|p| p.mass_kg).collect();
    // uphill ahead: the ground descends towards -x
    let gravity = gravity_on_slope(
        model.gravity_m_s2,
        slope_deg.to_radians(),
        std::f64::consts::PI,
    );
    let mut f = Figures::default();
    let run = CourseRun {
        config,
        sim,
        course: course(),
    };
    let summary = run_course_observed(&run, None, |_, controller, truth| {
        let d = controller.diagnostics();
        f.cycles += 1;
        f.qp_iterations += u64::from(d.qp_iterations);
        if let Some(plan) = controller.last_plan() {
            f.slack = f.slack.max(plan.slacks.traction);
            for s in plan.samples.iter().take(samples) {
                for w in s.wheel_forces(&traction, &masses, gravity) {
                    f.planned_mu = f.planned_mu.max(w.friction_needed());
                }
            }
        }
        let mut sliding = false;
        for w in 0..3 {
            if !truth.wheels_touching[w] {
                continue;
            }
            let slip = truth.wheel_slip_m_s[w];
            f.slip_sq += slip * slip;
            f.slip_n += 1.0;
            f.slip_max = f.slip_max.max(slip.abs());
            let cap = MU * truth.wheel_normal_forces_n[w];
            sliding |= truth.wheel_traction_forces_n[w].abs() >= 0.98 * cap;
        }
        f.sliding_cycles += u64::from(sliding);
    })?;
    f.travel_m = summary.travel_m;
    f.fallen = summary.fallen;
    Ok(f)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!(
        "| slope (°) | traction rows | planned max \\|f\\|/N | traction slack | slip RMS (mm/s) | slip max (mm/s) | cycles at μN | travel (m) | fallen | QP iterations/cycle |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    // the rows' samples (`limits.traction_samples`) as the first argument
    let samples: usize = match std::env::args().nth(1) {
        Some(a) => a.parse()?,
        None => omnimpc_qp_formulation::LimitSettings::default().traction_samples,
    };
    for slope in [0.0, 5.0, 8.0] {
        for rows in [None, Some(samples)] {
            let f = run(slope, rows)?;
            let cycles = f.cycles.max(1) as f64;
            println!(
                "| {slope:.0} | {} | {:.3} | {:.4} | {:.1} | {:.1} | {} | {:.3} | {} | {:.2} |",
                rows.map_or("off".to_string(), |k| format!("μ 0.3 − 0.05, {k} samples")),
                f.planned_mu,
                f.slack,
                1e3 * (f.slip_sq / f.slip_n.max(1.0)).sqrt(),
                1e3 * f.slip_max,
                f.sliding_cycles,
                f.travel_m,
                if f.fallen { "yes" } else { "no" },
                f.qp_iterations as f64 / cycles,
            );
        }
    }
    Ok(())
}
