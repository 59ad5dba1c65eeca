//! Closed-loop scripted runs of the balanced (and landing) problems on the
//! reduced model: CoP inside the shrunk triangle, velocity tracking within
//! the limits, graceful degradation for an unreachable reference, slope lean.

mod common;

use common::balanced_with;
use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{ActiveSetSolver, MpcState, Plan, PlanSample, QpSolver, Reference};
use omnimpc_supervisor::SendSolver;
use omnimpc_supervisor::scenario::{Cycle, Scenario, run_scenario};

fn active_set() -> SendSolver {
    Box::new(ActiveSetSolver::default())
}

/// Every sample's CoP, recomputed with the model's own CoP formula from the
/// planned masses, expressed in the planned base yaw frame relative to the
/// planned base mass, must satisfy the shrunk triangle's rows.
fn assert_cop_inside(model: &RobotModel, cycle: &Cycle<'_>, tolerance_m: f64) -> f64 {
    cop_margin(
        model,
        cycle.plan,
        cycle.state.gravity_m_s2,
        cycle.index,
        tolerance_m,
    )
}

fn cop_margin(
    model: &RobotModel,
    plan: &Plan,
    gravity: [f64; 3],
    index: usize,
    tolerance_m: f64,
) -> f64 {
    let triangle = model.support_triangle();
    let mut worst = f64::INFINITY;
    for (k, s) in plan.samples.iter().enumerate() {
        let d = cop_of(model, s, gravity);
        let b = s.masses[0].position_m;
        let (sn, cs) = s.yaw_rad.sin_cos();
        let rel = [
            cs * (d[0] - b[0]) + sn * (d[1] - b[1]),
            -sn * (d[0] - b[0]) + cs * (d[1] - b[1]),
        ];
        assert!(
            triangle.contains(rel, tolerance_m),
            "cycle {index} sample {k}: CoP {rel:?} outside the shrunk triangle"
        );
        for e in triangle.edges() {
            let (n, bound) = e.inside_row();
            worst = worst.min(bound - (n[0] * rel[0] + n[1] * rel[1]));
        }
    }
    worst
}

/// The planned wheel speeds (model's omniwheel map of the base frame
/// origin's twist) stay within the limit at every sample.
fn assert_wheel_speeds(model: &RobotModel, config: &MpcSettings, cycle: &Cycle<'_>) {
    wheel_speeds_within(model, config, cycle.plan, cycle.index);
}

fn wheel_speeds_within(model: &RobotModel, config: &MpcSettings, plan: &Plan, index: usize) {
    let r = model.base_mass_position_m();
    for (k, s) in plan.samples.iter().enumerate() {
        let v = s.masses[0].velocity_m_s;
        let (sn, cs) = s.yaw_rad.sin_cos();
        let vb = [cs * v[0] + sn * v[1], -sn * v[0] + cs * v[1]];
        let wz = s.yaw_rate_rad_s;
        let twist = omnimpc_model::BaseTwist {
            vx_m_s: vb[0] + wz * r[1],
            vy_m_s: vb[1] - wz * r[0],
            wz_rad_s: wz,
        };
        for w in model.omniwheel.wheel_speeds(&twist) {
            assert!(
                w.abs() <= config.limits.wheel_speed_rad_s + 1e-6,
                "cycle {index} sample {k}: wheel speed {w} rad/s"
            );
        }
    }
}

fn cop_of(model: &RobotModel, s: &PlanSample, gravity: [f64; 3]) -> [f64; 2] {
    let p: Vec<[f64; 2]> = s.masses.iter().map(|m| m.position_m).collect();
    let a: Vec<[f64; 2]> = s.masses.iter().map(|m| m.acceleration_m_s2).collect();
    model.reduced.cop(&p, &a, gravity).unwrap()
}

#[test]
fn ramp_reaches_half_a_metre_per_second_with_the_cop_inside() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let mut reached_at = None;
    let mut final_speed = f64::NAN;
    let mut max_speed: f64 = 0.0;
    let mut min_margin = f64::INFINITY;
    let cycles = run_scenario(Scenario::Ramp, &model, &config, &mut active_set, &mut |c| {
        min_margin = min_margin.min(assert_cop_inside(&model, c, 1e-6));
        assert_wheel_speeds(&model, &config, c);
        let v = c.plan.next_state.masses[0].velocity_m_s;
        max_speed = max_speed.max(v[0]);
        if reached_at.is_none() && v[0] >= 0.4995 {
            reached_at = Some(c.time_s + 0.01);
        }
        final_speed = v[0].hypot(v[1]);
        assert!(
            c.plan.slacks.max() < 1e-7,
            "cycle {}: slacks {:?}",
            c.index,
            c.plan.slacks
        );
    })
    .unwrap();
    println!(
        "ramp: {cycles} cycles, 0.4995 m/s at {reached_at:?} s, max {max_speed:.5}, final {final_speed:.5}, min CoP margin {min_margin:.4} m"
    );
    let t = reached_at.expect("the base never reached 0.5 m/s");
    assert!(t <= 2.0, "0.5 m/s reached only at {t} s");
    // the wheel-speed limit caps vx at 6.28319 / 12.5667 = 0.49999 m/s at the
    // samples; between samples the executed velocity may overshoot slightly
    assert!(max_speed <= 0.5 * 1.01, "executed speed {max_speed}");
    assert!(final_speed < 0.01, "not stopped: {final_speed} m/s");
}

#[test]
fn unreachable_velocity_step_degrades_gracefully_at_the_acceleration_limit() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let a_max = config.limits.base_acceleration_m_s2;
    let mut speeds = Vec::new();
    let mut max_accel: f64 = 0.0;
    run_scenario(
        Scenario::Infeasible,
        &model,
        &config,
        &mut active_set,
        &mut |c| {
            assert_cop_inside(&model, c, 1e-6);
            assert!(
                c.plan.slacks.support < 1e-7,
                "cycle {}: CoP slack {}",
                c.index,
                c.plan.slacks.support
            );
            let m = c.plan.next_state.masses[0];
            max_accel = max_accel.max(m.acceleration_m_s2[0].hypot(m.acceleration_m_s2[1]));
            speeds.push(m.velocity_m_s[0]);
        },
    )
    .expect("every cycle must return a plan");
    let time_to = |v: f64| {
        speeds
            .iter()
            .position(|&s| s >= v)
            .map(|i| (i + 1) as f64 * 0.01)
    };
    let t_half = time_to(0.45).expect("never reached 0.45 m/s");
    println!(
        "infeasible: max |a| {max_accel:.4} m/s², 0.45 m/s at {t_half:.2} s, final {:.4} m/s",
        speeds.last().unwrap()
    );
    assert!(
        max_accel <= a_max + 1e-6,
        "acceleration {max_accel} above the limit"
    );
    // never faster than the acceleration limit allows, and not much slower:
    // the jerk limit (5 m/s³) costs 0.11 s to reach the acceleration limit
    assert!(
        t_half >= 0.45 / a_max,
        "0.45 m/s at {t_half} s: faster than the acceleration limit"
    );
    assert!(t_half <= 0.45 / a_max + 0.35, "0.45 m/s only at {t_half} s");
    assert!(*speeds.last().unwrap() <= 0.5 + 1e-6);
    assert!(*speeds.last().unwrap() >= 0.49);
}

#[test]
fn five_degree_slope_leans_the_upper_body_uphill() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let reference_offset = model.reference_offsets_m()[1];
    let mut lean_at_rest = f64::NAN;
    let mut last_cop_x = f64::NAN;
    run_scenario(
        Scenario::Slope,
        &model,
        &config,
        &mut active_set,
        &mut |c| {
            assert_cop_inside(&model, c, 1e-6);
            assert!(
                c.plan.slacks.max() < 1e-7,
                "cycle {}: slacks {:?}",
                c.index,
                c.plan.slacks
            );
            if (c.time_s - 1.4).abs() < 1e-9 {
                let s = &c.plan.next_state;
                lean_at_rest =
                    s.masses[1].position_m[0] - s.masses[0].position_m[0] - reference_offset[0];
                let d = cop_of(&model, &c.plan.samples[0], c.state.gravity_m_s2);
                last_cop_x = d[0] - c.plan.samples[0].masses[0].position_m[0];
            }
        },
    )
    .unwrap();
    // downhill is +x: the static CoP moves downhill by (S/M) tan 5°; the upper
    // body must lean uphill (-x) by that times M / m_c to cancel it
    let r = &model.reduced;
    let shift = r.sum_mass_height() / r.total_mass_kg() * 5f64.to_radians().tan();
    let expected = -shift * r.total_mass_kg() / r.masses[1].mass_kg;
    println!(
        "slope: lean {lean_at_rest:.4} m (cancelling lean {expected:.4} m), CoP - b {last_cop_x:.4} m"
    );
    assert!(
        lean_at_rest < -0.02,
        "upper body not leaning uphill: {lean_at_rest} m"
    );
    assert!(
        (lean_at_rest - expected).abs() < 0.2 * expected.abs(),
        "lean {lean_at_rest} vs {expected}"
    );
}

#[test]
fn clarabel_and_active_set_agree_on_the_ramp_qps() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let mut clarabel = omnimpc_qp_formulation::ClarabelSolver::new(Default::default()).unwrap();
    let mut compared = 0;
    run_scenario(Scenario::Ramp, &model, &config, &mut active_set, &mut |c| {
        if c.index % 25 == 0 {
            clarabel.prepare(c.qp).unwrap();
            let b = clarabel.solve(c.qp).unwrap().objective;
            let a = c.info.objective;
            assert!(
                (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0),
                "cycle {}: {a} vs {b}",
                c.index
            );
            compared += 1;
        }
    })
    .unwrap();
    assert_eq!(compared, 20);
}

#[test]
fn turning_rotates_the_rows_with_the_planned_yaw() {
    let config = MpcSettings::default();
    let (model, mut problem, mut solver, mut plan) = balanced_with(&config);
    let mut state = MpcState::at_rest(&model, [1.0, 2.0], 0.7);
    let reference = Reference {
        velocity_m_s: [0.3, 0.0],
        yaw_rate_rad_s: 0.8,
        position_m: None,
    };
    let mut rebuilds = Vec::new();
    let mut max_yaw_acceleration: f64 = 0.0;
    for cycle in 0..300 {
        problem.update(&state, &reference).unwrap();
        if problem.constraints_changed() {
            solver.prepare(problem.qp()).unwrap();
            rebuilds.push(cycle);
        }
        solver.solve(problem.qp()).unwrap();
        problem
            .decode(solver.solution(), &state, &mut plan)
            .unwrap();
        cop_margin(&model, &plan, state.gravity_m_s2, cycle, 1e-6);
        wheel_speeds_within(&model, &config, &plan, cycle);
        assert!(plan.slacks.max() < 1e-7, "cycle {cycle}: {:?}", plan.slacks);
        let previous_rate = state.yaw_rate_rad_s;
        state.clone_from(&plan.next_state);
        max_yaw_acceleration =
            max_yaw_acceleration.max((state.yaw_rate_rad_s - previous_rate).abs() / 0.01);
    }
    // forward velocity in the base frame tracks 0.3 m/s while turning
    let v = state.masses[0].velocity_m_s;
    let (s, c) = state.yaw_rad.sin_cos();
    let forward = c * v[0] + s * v[1];
    println!(
        "turning: yaw rate {:.3} rad/s, forward {forward:.3} m/s, C rebuilt at cycles {rebuilds:?}",
        state.yaw_rate_rad_s
    );
    assert!((state.yaw_rate_rad_s - 0.8).abs() < 1e-9);
    assert!(max_yaw_acceleration <= config.limits.yaw_acceleration_rad_s2 + 1e-9);
    assert!((forward - 0.3).abs() < 0.02, "forward velocity {forward}");
    // C changes while the yaw rate ramps up, then stays constant at the
    // constant rate (no rebuild in the last 2 s)
    let last = *rebuilds.last().unwrap();
    assert!(
        rebuilds.len() >= 2 && last < 100,
        "rebuilds at {rebuilds:?}"
    );
}

#[test]
fn position_tracking_brings_the_base_to_the_target() {
    let mut config = MpcSettings::default();
    config.weights.position_tracking = 1.0;
    let (model, mut problem, mut solver, mut plan) = balanced_with(&config);
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.5);
    let target = [0.5, 0.2];
    let reference = Reference {
        velocity_m_s: [0.0, 0.0],
        yaw_rate_rad_s: 0.0,
        position_m: Some(target),
    };
    for cycle in 0..600 {
        common::solve_cycle(&mut problem, &mut solver, &state, &reference, &mut plan);
        cop_margin(&model, &plan, state.gravity_m_s2, cycle, 1e-6);
        state.clone_from(&plan.next_state);
    }
    let b = state.masses[0].position_m;
    let error = (b[0] - target[0]).hypot(b[1] - target[1]);
    println!("position tracking: base at {b:?}, error {error:.4} m");
    assert!(error < 0.02, "base at {b:?}, target {target:?}");
}
