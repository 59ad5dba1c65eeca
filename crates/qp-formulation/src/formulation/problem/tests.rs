//! Unit tests of the problems (layout, inputs, tilt rows, bound recipes).

use super::*;
use crate::formulation::types::{MpcState, TiltDisturbance, TiltState};
use omnimpc_model::RobotModel;

use crate::settings::MpcSettings;
use objective::PHYSICAL_SLACK_FACTOR;

fn setup(kind: ProblemKind) -> (RobotModel, MpcProblem) {
    let model = RobotModel::pepper().unwrap();
    let problem =
        MpcProblem::new(&model, &MpcSettings::default(), kind, model.flat_gravity()).unwrap();
    (model, problem)
}

#[test]
fn dimensions_follow_the_layout() {
    let (_, p) = setup(ProblemKind::Balanced);
    let n = 16;
    assert_eq!(p.jerk_variables(), 4 * n);
    // 4N jerks + N support slacks + 4 shared slacks
    assert_eq!(p.qp().n(), 4 * n + n + 4);
    // per sample: 3 CoP + 8 + 8 polygon sides + 6 wheel + 4 body rows
    assert_eq!(p.qp().m(), n * (3 + 8 + 8 + 6 + 4));
    assert_eq!(p.jerk_index(1, 1, 3), 3 * n + 3);
    let h = &p.qp().hessian;
    for i in 0..h.nrows() {
        assert!(h[(i, i)] > 0.0);
        for j in 0..i {
            assert_eq!(h[(i, j)], h[(j, i)]);
        }
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let (model, mut p) = setup(ProblemKind::Balanced);
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    let reference = Reference::default();
    state.masses[1].velocity_m_s[0] = f64::NAN;
    assert!(matches!(
        p.update(&state, &reference),
        Err(FormulationError::InvalidInput { .. })
    ));
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    state.gravity_m_s2 = [0.0, 0.0, 9.81];
    assert!(matches!(
        p.update(&state, &reference),
        Err(FormulationError::InvalidInput { .. })
    ));
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    state.masses.pop();
    assert!(matches!(
        p.update(&state, &reference),
        Err(FormulationError::InvalidInput { .. })
    ));
    let state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    p.update(&state, &reference).unwrap();
    let mut plan = p.new_plan();
    assert!(matches!(
        p.decode(&[0.0; 3], &state, &mut plan),
        Err(FormulationError::SolutionLength { .. })
    ));
}

#[test]
fn tilt_problems_check_edge_impact_and_state() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let g = model.flat_gravity();
    let kind = |lifted_wheel, impact_step| ProblemKind::TiltRecovery {
        lifted_wheel,
        impact_step,
    };
    assert!(matches!(
        MpcProblem::new(&model, &config, kind(0, 0), g),
        Err(FormulationError::ImpactStep { .. })
    ));
    assert!(matches!(
        MpcProblem::new(&model, &config, kind(0, 17), g),
        Err(FormulationError::ImpactStep { .. })
    ));
    assert!(matches!(
        MpcProblem::new(&model, &config, kind(5, 3), g),
        Err(FormulationError::UnknownEdge(5))
    ));
    let mut p = MpcProblem::new(&model, &config, kind(1, 4), g).unwrap();
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    assert!(matches!(
        p.update(&state, &Reference::default()),
        Err(FormulationError::TiltStateMismatch {
            expected: 1,
            got: None
        })
    ));
    state.tilt = Some(TiltState {
        lifted_wheel: 2,
        angle_rad: 0.01,
        rate_rad_s: 0.0,
    });
    assert!(matches!(
        p.update(&state, &Reference::default()),
        Err(FormulationError::TiltStateMismatch { .. })
    ));
    state.tilt = Some(TiltState {
        lifted_wheel: 1,
        angle_rad: 0.01,
        rate_rad_s: 0.0,
    });
    p.update(&state, &Reference::default()).unwrap();
    // rows: 4 x (psi >= 0) + 1 terminal + 4 x 2 along the edge + 12 x 3
    // CoP, plus the limits, less the lifted wheel's 2 rows in 4 samples
    let per_sample_limits = 8 + 8 + 6 + 4;
    assert_eq!(
        p.qp().m(),
        4 + 1 + 4 * 2 + 12 * 3 + 16 * per_sample_limits - 4 * 2
    );
}

/// A moving, accelerating, turning state on a slope (the problems' rows and
/// objective rows all have nonzero free responses).
pub(super) fn moving_on_a_slope(model: &RobotModel) -> MpcState {
    let mut state = MpcState::at_rest(model, [0.3, -0.1], 0.4);
    state.masses[0].velocity_m_s = [0.3, 0.1];
    state.masses[1].acceleration_m_s2 = [0.5, -0.3];
    state.yaw_rate_rad_s = 0.3;
    state.gravity_m_s2 = [0.4, -0.2, -9.78];
    state
}

#[test]
fn bound_recipes_give_the_rows_right_hand_sides() {
    // every row kind (balanced, landing, tilt recovery), a moving and
    // turning state on a slope, a yaw plan that rotates the rows
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let mut state = moving_on_a_slope(&model);
    let reference = Reference {
        velocity_m_s: [0.4, -0.1],
        yaw_rate_rad_s: 0.6,
        position_m: None,
    };
    let kinds = [
        ProblemKind::Balanced,
        ProblemKind::Landing,
        ProblemKind::TiltRecovery {
            lifted_wheel: 1,
            impact_step: 5,
        },
    ];
    for kind in kinds {
        let mut p = MpcProblem::new(&model, &config, kind, state.gravity_m_s2).unwrap();
        state.tilt = matches!(kind, ProblemKind::TiltRecovery { .. }).then_some(TiltState {
            lifted_wheel: 1,
            angle_rad: 0.05,
            rate_rad_s: 0.4,
        });
        for _ in 0..3 {
            p.update(&state, &reference).unwrap();
            if kind == ProblemKind::Balanced {
                assert!(p.plan_rate.iter().any(|&w| w != 0.0));
            }
            for (r, row) in p.rows.iter().enumerate() {
                let expect = p.row_upper(*row, p.row_normal[r]);
                let got = p.qp.upper[r];
                assert!(
                    (got - expect).abs() <= 1e-12 * expect.abs().max(1.0),
                    "{kind:?} row {r} {row:?}: {got} vs {expect}"
                );
            }
            state.yaw_rad += 0.2;
            state.masses[0].velocity_m_s[1] += 0.05;
        }
    }
}

/// The tilt rows, evaluated at an arbitrary decision vector, are the
/// decoded plan's tilt: `-psi_k - s_k` for `psi_k >= 0` (bound 0) and
/// `psi_k* - s_term` at the impact sample (bound 0), for every impact sample.
#[test]
fn tilt_rows_are_the_decoded_tilt_at_their_samples() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let steps = config.horizon.steps;
    let mut state = MpcState::at_rest(&model, [0.3, -0.1], 0.4);
    state.masses[0].velocity_m_s = [0.2, 0.1];
    state.masses[1].acceleration_m_s2 = [0.5, -0.3];
    for impact_step in [1, 3, 8, steps - 1, steps] {
        let kind = ProblemKind::TiltRecovery {
            lifted_wheel: 0,
            impact_step,
        };
        let mut p = MpcProblem::new(&model, &config, kind, model.flat_gravity()).unwrap();
        state.tilt = Some(TiltState {
            lifted_wheel: 0,
            angle_rad: 0.05,
            rate_rad_s: 0.4,
        });
        p.update(&state, &Reference::default()).unwrap();
        let n = p.qp().n();
        let x: Vec<f64> = (0..n)
            .map(|i| {
                if i < p.jerk_variables() {
                    ((i * 7 % 11) as f64 - 5.0) * 0.3
                } else {
                    0.0
                }
            })
            .collect();
        let mut plan = p.new_plan();
        p.decode(&x, &state, &mut plan).unwrap();
        let value = |r: usize| -> f64 {
            (0..n)
                .map(|i| p.qp().constraints[(r, i)] * x[i])
                .sum::<f64>()
                - p.qp().upper[r]
        };
        let mut checked = 0;
        for (r, row) in p.rows.iter().enumerate() {
            let expected = match *row {
                Row::TiltNonNegative(k) => -plan.samples[k].tilt_angle_rad,
                Row::TiltTerminal => plan.samples[impact_step - 1].tilt_angle_rad,
                _ => continue,
            };
            let got = value(r);
            assert!(
                (got - expected).abs() <= 1e-9 * expected.abs().max(1.0),
                "impact {impact_step}, {row:?}: row value {got}, decoded tilt {expected}"
            );
            checked += 1;
        }
        // psi >= 0 before the impact sample and at it, psi <= 0 at it; an
        // impact at the first sample keeps only psi <= 0.
        let expected_rows = if impact_step == 1 { 1 } else { impact_step + 1 };
        assert_eq!(checked, expected_rows);
    }
}

/// Up to the impact the lifted wheel has no speed rows and the CoP rows are
/// the two along the edge; evaluated at an arbitrary decision vector they
/// are the decoded plan's CoP along the edge (ground frame, turned by the
/// yaw) against the segment between the two grounded wheels shrunk by
/// `limits.edge_cop_margin_m`.
#[test]
fn tilting_rows_put_the_cop_on_the_edge_and_drop_the_lifted_wheel() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let margin = config.limits.edge_cop_margin_m;
    let steps = config.horizon.steps;
    let yaw = 0.4;
    let mut state = MpcState::at_rest(&model, [0.3, -0.1], yaw);
    state.masses[0].velocity_m_s = [0.2, 0.1];
    for lifted_wheel in 0..3 {
        let edge = *model.support_triangle().edge_lifting(lifted_wheel).unwrap();
        let impact_step = 6;
        let kind = ProblemKind::TiltRecovery {
            lifted_wheel,
            impact_step,
        };
        let mut p = MpcProblem::new(&model, &config, kind, model.flat_gravity()).unwrap();
        state.tilt = Some(TiltState {
            lifted_wheel,
            angle_rad: 0.05,
            rate_rad_s: 0.4,
        });
        p.update(&state, &Reference::default()).unwrap();
        for k in 0..steps {
            let tilted = k < impact_step;
            let lifted_rows = p
                .rows
                .iter()
                .filter(|r| matches!(r, Row::Wheel(w, _, kk) if *w == lifted_wheel && *kk == k))
                .count();
            let edge_rows = p
                .rows
                .iter()
                .filter(|r| matches!(r, Row::EdgeCop(_, kk) if *kk == k))
                .count();
            assert_eq!(
                (lifted_rows, edge_rows),
                if tilted { (0, 2) } else { (2, 0) },
                "wheel {lifted_wheel}, sample {k}"
            );
        }
        let n = p.qp().n();
        let x: Vec<f64> = (0..n)
            .map(|i| {
                if i < p.jerk_variables() {
                    ((i * 5 % 13) as f64 - 6.0) * 0.2
                } else {
                    0.0
                }
            })
            .collect();
        let mut plan = p.new_plan();
        p.decode(&x, &state, &mut plan).unwrap();
        let (s, c) = yaw.sin_cos();
        let length = edge.length_m;
        let t = [
            (edge.end_m[0] - edge.start_m[0]) / length,
            (edge.end_m[1] - edge.start_m[1]) / length,
        ];
        let t_ground = [c * t[0] - s * t[1], s * t[0] + c * t[1]];
        let along = |v: [f64; 2]| t[0] * v[0] + t[1] * v[1];
        let mut checked = 0;
        for (r, row) in p.rows.iter().enumerate() {
            let Row::EdgeCop(sign, k) = *row else {
                continue;
            };
            let sample = &plan.samples[k];
            let b = sample.masses[0].position_m;
            let rel = [sample.cop_m[0] - b[0], sample.cop_m[1] - b[1]];
            let cop_along = t_ground[0] * rel[0] + t_ground[1] * rel[1];
            let expected = if sign == 0 {
                cop_along - (along(edge.end_m) - margin)
            } else {
                (along(edge.start_m) + margin) - cop_along
            };
            let got: f64 = (0..n)
                .map(|i| p.qp().constraints[(r, i)] * x[i])
                .sum::<f64>()
                - p.qp().upper[r];
            assert!(
                (got - expected).abs() <= 1e-9 * expected.abs().max(1.0),
                "wheel {lifted_wheel}, {row:?}: row value {got}, decoded {expected}"
            );
            checked += 1;
        }
        assert_eq!(checked, 2 * impact_step);
    }
}

/// A margin that leaves nothing of an edge is a typed error naming the key.
#[test]
fn an_edge_cop_margin_wider_than_the_edge_is_rejected() {
    let model = RobotModel::pepper().unwrap();
    let mut config = MpcSettings::default();
    config.limits.edge_cop_margin_m = 0.5;
    let kind = ProblemKind::TiltRecovery {
        lifted_wheel: 0,
        impact_step: 3,
    };
    match MpcProblem::new(&model, &config, kind, model.flat_gravity()) {
        Err(FormulationError::Setting { key, .. }) => assert_eq!(key, "limits.edge_cop_margin_m"),
        other => panic!("expected a setting error, got {other:?}"),
    }
}

/// In a tilt-recovery problem the slacks of the physical limits (reach box,
/// wheel speed) weigh `PHYSICAL_SLACK_FACTOR` times the others, the tilt
/// goals' among them; in the balanced problem every slack weighs the same.
#[test]
fn tilt_recovery_weighs_the_physical_slacks_above_the_tilt_goals() {
    let config = MpcSettings::default();
    let (w, wl) = (config.weights.slack, config.weights.slack_linear);
    let (_, balanced) = setup(ProblemKind::Balanced);
    let (_, tilt) = setup(ProblemKind::TiltRecovery {
        lifted_wheel: 1,
        impact_step: 4,
    });
    let weight = |p: &MpcProblem, i: usize| (p.qp().hessian[(i, i)], p.qp().gradient[i]);
    for i in [
        balanced.slacks.body,
        balanced.slacks.wheel,
        balanced.slacks.velocity,
    ] {
        assert_eq!(weight(&balanced, i), (w, wl));
    }
    let f = PHYSICAL_SLACK_FACTOR;
    for i in [tilt.slacks.body, tilt.slacks.wheel] {
        assert_eq!(weight(&tilt, i), (f * w, f * wl));
    }
    let terminal = tilt.slacks.terminal.expect("a terminal slack");
    for i in [terminal, tilt.slacks.support, tilt.slacks.velocity] {
        assert_eq!(weight(&tilt, i), (w, wl));
    }
}

/// The disturbance's part of the tilt's free response equals the exact
/// one-period discretization stepped from rest with each sample's constant
/// the disturbance's mean over that sample (an independent recurrence).
#[test]
fn a_tilt_disturbance_enters_the_free_response_as_its_sample_means() {
    let model = RobotModel::pepper().unwrap();
    let config = MpcSettings::default();
    let kind = ProblemKind::TiltRecovery {
        lifted_wheel: 2,
        impact_step: 6,
    };
    let mut p = MpcProblem::new(&model, &config, kind, model.flat_gravity()).unwrap();
    let mut state = MpcState::at_rest(&model, model.base_mass_position_m(), 0.0);
    state.tilt = Some(TiltState {
        lifted_wheel: 2,
        angle_rad: 0.02,
        rate_rad_s: 0.5,
    });
    p.update(&state, &Reference::default()).unwrap();
    let (angle0, rate0) = {
        let t = p.tilt.as_ref().unwrap();
        (t.angle_free.clone(), t.rate_free.clone())
    };
    let disturbance = TiltDisturbance {
        acceleration_rad_s2: 8.0,
        persistence_s: 0.05,
    };
    state.tilt_disturbance = disturbance;
    p.update(&state, &Reference::default()).unwrap();
    let t = p.tilt.as_ref().unwrap();
    let d = &t.prediction.discretization;
    let period = config.horizon.sampling_period_s;
    let mut x = vec![0.0; d.state_dimension()];
    let mut next = x.clone();
    let jerks = vec![0.0; d.masses];
    let mut total_angle = 0.0;
    for k in 0..p.steps {
        let mean = disturbance.mean_over(k as f64 * period, period);
        d.step(&x, &jerks, mean, &mut next).unwrap();
        x.copy_from_slice(&next);
        let angle = t.angle_free[k] - angle0[k];
        let rate = t.rate_free[k] - rate0[k];
        assert!(
            (angle - x[d.angle_index()]).abs() < 1e-9,
            "sample {k}: angle {angle}"
        );
        assert!(
            (rate - x[d.rate_index()]).abs() < 1e-9,
            "sample {k}: rate {rate}"
        );
        total_angle += angle;
    }
    // it tilts further, and switched off it is gone
    assert!(t.angle_free[0] > angle0[0] && total_angle > 0.0);
    state.tilt_disturbance.persistence_s = 0.0;
    p.update(&state, &Reference::default()).unwrap();
    assert_eq!(p.tilt.as_ref().unwrap().angle_free, angle0);
}
