//! Tilt recovery: the planned tilt returns to 0 within the horizon without
//! going negative; a horizon too short to recover is reported; the closed
//! loop lands and hands over to the landing problem.

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{
    ActiveSetSolver, ClarabelSolver, FormulationError, MpcProblem, MpcState, Plan, ProblemKind,
    QpError, TiltState,
};
use omnimpc_supervisor::scenario::{
    RECOVERY_TOLERANCE_RAD, Scenario, TILT_LIFTED_WHEEL, run_scenario,
};
use omnimpc_supervisor::{ImpactSearch, RecoveryStrategy, SearchResult, SendSolver};

fn tilted_state(model: &RobotModel, angle_deg: f64, rate: f64) -> MpcState {
    let mut state = MpcState::at_rest(model, [0.3, -0.2], 0.4);
    state.tilt = Some(TiltState {
        lifted_wheel: TILT_LIFTED_WHEEL,
        angle_rad: angle_deg.to_radians(),
        rate_rad_s: rate,
    });
    state
}

fn active_set() -> SendSolver {
    Box::new(ActiveSetSolver::default())
}

fn clarabel() -> SendSolver {
    Box::new(ClarabelSolver::new(Default::default()).unwrap())
}

/// The exhaustive search (sequential, no hysteresis) with the scenario's
/// tolerance, as the tilt scenario runs it.
fn search(model: &RobotModel, config: &MpcSettings, make: fn() -> SendSolver) -> ImpactSearch {
    ImpactSearch::new(
        model,
        config,
        model.flat_gravity(),
        RecoveryStrategy::Unified,
        1,
        RECOVERY_TOLERANCE_RAD,
        0.1,
        0.0,
        &mut || Ok::<_, QpError>(make()),
    )
    .unwrap()
}

/// The chosen candidate's plan.
fn chosen_plan(search: &ImpactSearch, config: &MpcSettings, result: &SearchResult) -> Plan {
    let model = RobotModel::pepper().unwrap();
    let kind = ProblemKind::TiltRecovery {
        lifted_wheel: result.lifted_wheel,
        impact_step: result.impact_step,
    };
    let mut plan = MpcProblem::new(&model, config, kind, model.flat_gravity())
        .unwrap()
        .new_plan();
    assert!(search.copy_plan(result.lifted_wheel, result.index, &mut plan));
    plan
}

#[test]
fn recovery_from_three_degrees_returns_to_zero_without_going_negative() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let state = tilted_state(&model, 3.0, 0.2);
    let mut chosen_objectives = Vec::new();
    for (name, make) in [
        ("active-set", active_set as fn() -> SendSolver),
        ("clarabel", clarabel),
    ] {
        let mut search = search(&model, &config, make);
        let result = search.solve(&state);
        assert!(result.feasible, "{name}: {result:?}");
        assert_eq!(result.lifted_wheel, TILT_LIFTED_WHEEL);
        let chosen = result.index;
        let plan = chosen_plan(&search, &config, &result);
        let ProblemKind::TiltRecovery { impact_step, .. } = plan.kind else {
            panic!("not a tilt plan: {:?}", plan.kind)
        };
        assert_eq!(impact_step, chosen + 1);
        assert_eq!(impact_step, result.impact_step);
        let psi: Vec<f64> = plan.samples.iter().map(|s| s.tilt_angle_rad).collect();
        println!(
            "{name}: impact at sample {impact_step} ({:.1} s), psi (deg) {:?}, impact rate {:.3} rad/s",
            plan.samples[chosen].time_s,
            psi[..impact_step]
                .iter()
                .map(|p| (p.to_degrees() * 1e3).round() / 1e3)
                .collect::<Vec<_>>(),
            plan.samples[chosen].tilt_rate_rad_s
        );
        assert!(
            psi[..impact_step].iter().all(|&p| p >= -1e-7),
            "{name}: negative tilt {psi:?}"
        );
        assert!(
            psi[chosen].abs() <= 1e-6,
            "{name}: tilt at the impact {}",
            psi[chosen]
        );
        // the tilt first grows (psi' > 0, unstable) before it is caught
        assert!(psi[0] > 3f64.to_radians());
        assert!(
            plan.slacks.max() <= RECOVERY_TOLERANCE_RAD,
            "{name}: {:?}",
            plan.slacks
        );
        chosen_objectives.push(result.objective);
    }
    let (a, b) = (chosen_objectives[0], chosen_objectives[1]);
    assert!(
        (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0),
        "active set {a} vs clarabel {b}"
    );
}

#[test]
fn too_short_a_horizon_is_reported() {
    let model = RobotModel::pepper().unwrap();
    let state = tilted_state(&model, 6.0, 0.5);
    let mut outcome = Vec::new();
    for steps in [2usize, 4, 16] {
        let mut config = MpcSettings::default();
        config.horizon.steps = steps;
        let mut search = search(&model, &config, clarabel);
        let result = search.solve(&state);
        // the chosen (least violating when none recovers) plan, checked by
        // its problem
        let plan = chosen_plan(&search, &config, &result);
        let kind = ProblemKind::TiltRecovery {
            lifted_wheel: result.lifted_wheel,
            impact_step: result.impact_step,
        };
        let problem = MpcProblem::new(&model, &config, kind, model.flat_gravity()).unwrap();
        let check = problem.check_recovery(&plan, RECOVERY_TOLERANCE_RAD);
        println!("N = {steps}: {result:?}: {check:?}");
        assert_eq!(check.is_ok(), result.feasible, "N = {steps}");
        outcome.push((steps, check));
    }
    for (steps, result) in &outcome[..2] {
        assert!(
            matches!(result, Err(FormulationError::HorizonTooShort { steps: s, .. }) if s == steps),
            "N = {steps}: {result:?}"
        );
    }
    assert!(outcome[2].1.is_ok(), "N = 16: {:?}", outcome[2].1);
}

#[test]
fn closed_loop_tilt_lands_and_hands_over_to_landing() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let mut landed_at = None;
    let mut max_psi: f64 = 0.0;
    let mut last_kind = ProblemKind::Balanced;
    let mut max_body_slack: f64 = 0.0;
    let mut max_cop_slack: f64 = 0.0;
    let mut last_tilt_rate = 0.0;
    let mut final_speed = f64::NAN;
    run_scenario(Scenario::Tilt, &model, &config, &mut active_set, &mut |c| {
        if let Some(t) = c.state.tilt {
            max_psi = max_psi.max(t.angle_rad);
            // the QP handed over is the one the chosen candidate solved
            let full = c.qp.objective(c.solution) + c.problem.objective_constant();
            assert!(
                (full - c.info.objective).abs() <= 1e-9 * full.abs().max(1.0),
                "cycle {}: objective {full} of the QP handed over, {} solved",
                c.index,
                c.info.objective
            );
            let sl = c.plan.slacks;
            if c.recovery_feasible == Some(true) {
                assert!(
                    sl.terminal_tilt_rad.max(sl.negative_tilt_rad) <= RECOVERY_TOLERANCE_RAD,
                    "cycle {}: {sl:?}",
                    c.index
                );
            } else {
                // Before the first-sample impact kept only psi <= 0, the last
                // cycles before the impact (below 2°, moving down) had no
                // impact sample that fitted (the impact fell between samples):
                // 11 such cycles here, the least violating plan leaving the
                // body box by up to 8.5 cm. Now every cycle has one.
                panic!("cycle {}: no recovery found for {t:?}", c.index);
            }
            // the body box is enforced at the samples (the executed state may
            // leave it slightly between them); the CoP after the planned
            // impact may need its slack: both are softened and reported.
            max_body_slack = max_body_slack.max(sl.body_offset_m);
            max_cop_slack = max_cop_slack.max(sl.support);
        }
        if landed_at.is_none() && c.kind == ProblemKind::Landing {
            landed_at = Some(c.time_s);
        }
        if let Some(t) = c.state.tilt {
            last_tilt_rate = t.rate_rad_s;
        }
        if c.kind == ProblemKind::Landing {
            // landing keeps the CoP rows exactly (slack 0) at every sample,
            // from its first cycle (before the first-sample impact kept only
            // psi <= 0, the fallback plans left the body out of its box and
            // the landing needed up to 1.7 cm of CoP slack for 0.12 s)
            let since = c.time_s - landed_at.unwrap_or(c.time_s);
            let bound = 1e-7;
            assert!(
                c.plan.slacks.support < bound,
                "cycle {} ({since:.2} s after landing): {:?}",
                c.index,
                c.plan.slacks
            );
            let v = c.plan.next_state.masses[0].velocity_m_s;
            final_speed = v[0].hypot(v[1]);
        }
        last_kind = c.kind;
    })
    .unwrap();
    println!(
        "tilt: max psi {:.3} deg, landed at {landed_at:?} s with psi' {last_tilt_rate:.3} rad/s, body slack {max_body_slack:.4} m, post-impact CoP slack {max_cop_slack:.4} m",
        max_psi.to_degrees()
    );
    let landed = landed_at.expect("never landed");
    assert!(landed < 1.6, "landing only at {landed} s");
    assert_eq!(last_kind, ProblemKind::Landing);
    println!("landing: base speed {final_speed:.4} m/s at the end");
    assert!(
        final_speed < 0.02,
        "base still at {final_speed} m/s after landing"
    );
    assert!(
        max_body_slack < 0.005,
        "body box violated by {max_body_slack} m"
    );
    assert!(max_psi < 4f64.to_radians(), "tilt grew to {max_psi} rad");
}
