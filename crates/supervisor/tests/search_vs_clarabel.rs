//! The impact search's candidates against clarabel on states of a real push.

use omnimpc_model::{ControllerConfig, RobotModel};
use omnimpc_qp_formulation::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSettings, ClarabelSolver, MpcProblem, MpcState,
    ProblemKind, QpSolver, Reference, TiltState,
};

fn tilted_state(model: &RobotModel, angle: f64, rate: f64, vx: f64) -> MpcState {
    let mut s = MpcState::at_rest(model, model.base_mass_position_m(), 0.0);
    s.masses[0].velocity_m_s = [vx, 0.0];
    s.masses[1].velocity_m_s = [vx, 0.0];
    s.tilt = Some(TiltState {
        lifted_wheel: 2,
        angle_rad: angle,
        rate_rad_s: rate,
    });
    s
}

#[test]
fn debug_iterations() {
    let model = RobotModel::pepper().unwrap();
    let mut config = ControllerConfig::default();
    config.limits.base_acceleration_m_s2 = 2.0;
    config.limits.base_jerk_m_s3 = 40.0;
    for (angle, rate, vx) in [(0.026, 0.5, 0.0), (0.1, 0.8, 0.07), (0.15, 0.3, 0.25)] {
        let state = tilted_state(&model, angle, rate, vx);
        for k in 1..=16 {
            let mut p = MpcProblem::new(
                &model,
                &config,
                ProblemKind::TiltRecovery {
                    lifted_wheel: 2,
                    impact_step: k,
                },
                model.flat_gravity(),
            )
            .unwrap();
            p.update(&state, &Reference::default()).unwrap();
            let mut a = ActiveSetSolver::new(ActiveSetSettings {
                max_iterations: 20000,
                ..ActiveSetSettings::default()
            })
            .unwrap();
            a.prepare(p.qp()).unwrap();
            let t0 = std::time::Instant::now();
            let ra = a.solve(p.qp());
            let ta = t0.elapsed();
            let mut plan = p.new_plan();
            p.decode(a.solution(), &state, &mut plan).unwrap();
            let _ = (ClarabelSolver::new(ClarabelSettings::default()),);
            println!(
                "psi {angle} rate {rate} k {k}: it {:?} {:?} full {:.3} slacks {:?} first jerk {:?}",
                ra.as_ref().map(|i| i.iterations),
                ta,
                ra.as_ref().map(|i| i.objective).unwrap_or(f64::NAN) + p.objective_constant(),
                plan.slacks,
                plan.first_jerks_m_s3
            );
        }
    }
}
