//! The impact search's candidates against clarabel, and the search's choice
//! against an independent exhaustive evaluation, on tilted states.

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSettings, ClarabelSolver, MpcProblem, MpcState,
    ProblemKind, QpSolver, Reference, TiltState,
};
use omnimpc_supervisor::{ImpactSearch, RecoveryStrategy, SendSolver, SupervisorSettings};

fn tilted_state(model: &RobotModel, lifted_wheel: usize, angle: f64, rate: f64) -> MpcState {
    let mut s = MpcState::at_rest(model, model.base_mass_position_m(), 0.0);
    s.tilt = Some(TiltState {
        lifted_wheel,
        angle_rad: angle,
        rate_rad_s: rate,
    });
    s
}

fn recovery_config() -> MpcSettings {
    SupervisorSettings::default().recovery_config(&MpcSettings::default())
}

/// Full cost of every impact sample, solved cold by clarabel (the reference).
fn clarabel_costs(model: &RobotModel, config: &MpcSettings, state: &MpcState) -> Vec<f64> {
    let lifted_wheel = state.tilt.unwrap().lifted_wheel;
    (1..=config.horizon.steps)
        .map(|impact_step| {
            let mut p = MpcProblem::new(
                model,
                config,
                ProblemKind::TiltRecovery {
                    lifted_wheel,
                    impact_step,
                },
                model.flat_gravity(),
            )
            .unwrap();
            p.update(state, &Reference::default()).unwrap();
            // polished: the recovery QPs weigh their physical slacks 1e4
            // times the tilt goals, and clarabel's interior point alone
            // stops about 1e-6 (relative) above the optimum there
            // (at 1e-9 clarabel may stop for insufficient progress with
            // residuals of 1e-16 and 1e-9; it then runs at 1e-8, and the
            // polish takes either point to the exact KKT point)
            let solve = |tolerance: f64| {
                let mut c = ClarabelSolver::new(ClarabelSettings {
                    polish: true,
                    tolerance,
                    ..ClarabelSettings::default()
                })
                .unwrap();
                c.prepare(p.qp()).unwrap();
                c.solve(p.qp())
            };
            let solved = solve(1e-9)
                .or_else(|_| solve(1e-8))
                .unwrap_or_else(|e| panic!("impact sample {impact_step}: {e}"));
            solved.objective + p.objective_constant()
        })
        .collect()
}

#[test]
fn the_exhaustive_search_picks_the_cheapest_impact_sample_by_full_cost() {
    let model = RobotModel::pepper().unwrap();
    let config = recovery_config();
    let mut make: Box<dyn FnMut() -> Result<SendSolver, omnimpc_qp_formulation::QpError>> =
        Box::new(|| {
            Ok(Box::new(ActiveSetSolver::new(ActiveSetSettings {
                max_iterations: 20_000,
                ..ActiveSetSettings::default()
            })?) as SendSolver)
        });
    let mut search = ImpactSearch::new(
        &model,
        &config,
        model.flat_gravity(),
        RecoveryStrategy::Unified,
        2,
        0.002,
        0.5,
        0.0,
        &mut *make,
    )
    .unwrap();
    for (wheel, angle, rate) in [(2, 0.026, 0.5), (0, 0.05, 0.2), (1, 0.03, -0.1)] {
        let state = tilted_state(&model, wheel, angle, rate);
        search.start_episode(wheel);
        let result = search.solve(&state);
        let reference = clarabel_costs(&model, &config, &state);
        for (i, &c) in reference.iter().enumerate() {
            let mine = search.outcome(wheel, i).unwrap().objective;
            // every full cost is a sum of squares and positive penalties
            assert!(c > -1e-9, "wheel {wheel}, k {}: full cost {c}", i + 1);
            assert!(
                (mine - c).abs() <= 1e-6 * c.abs().max(1.0),
                "wheel {wheel}, k {}: active set {mine}, clarabel {c}",
                i + 1
            );
        }
        let best = (0..reference.len())
            .min_by(|&a, &b| reference[a].total_cmp(&reference[b]))
            .unwrap();
        assert!(
            reference[result.index] <= reference[best] * (1.0 + 1e-6) + 1e-9,
            "wheel {wheel}: chose k {} (cost {}), clarabel's cheapest is k {} (cost {})",
            result.impact_step,
            reference[result.index],
            best + 1,
            reference[best]
        );
        assert_eq!(result.qp_count as usize, reference.len());
    }
}

#[test]
fn the_plans_do_not_depend_on_the_thread_count() {
    let model = RobotModel::pepper().unwrap();
    let config = recovery_config();
    let run = |threads: usize| {
        let mut make = || -> Result<SendSolver, omnimpc_qp_formulation::QpError> {
            Ok(Box::new(
                ActiveSetSolver::new(ActiveSetSettings::default())?,
            ))
        };
        let mut search = ImpactSearch::new(
            &model,
            &config,
            model.flat_gravity(),
            RecoveryStrategy::Unified,
            threads,
            0.002,
            0.5,
            0.05,
            &mut make,
        )
        .unwrap();
        let mut out = Vec::new();
        for k in 0..20 {
            let state = tilted_state(&model, 2, 0.03 - 0.001 * k as f64, -0.05);
            let r = search.solve(&state);
            let mut plan = MpcProblem::new(
                &model,
                &config,
                ProblemKind::TiltRecovery {
                    lifted_wheel: 2,
                    impact_step: 1,
                },
                model.flat_gravity(),
            )
            .unwrap()
            .new_plan();
            assert!(search.copy_plan(2, r.index, &mut plan));
            out.push((r.index, r.objective.to_bits(), plan.first_jerks_m_s3));
        }
        out
    };
    assert_eq!(run(1), run(3));
}
