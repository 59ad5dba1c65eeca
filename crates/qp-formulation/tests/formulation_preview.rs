//! The previewed reference: `update_previewed` tracks a per-sample reference,
//! holds the last sample of a shorter preview, is the constant reference for
//! one sample, refuses bad previews and allocates nothing.

mod common;

use common::balanced;
use omnimpc_alloc_counter::count_allocations;
use omnimpc_qp_formulation::{FormulationError, MpcState, QpSolver, Reference};

omnimpc_alloc_counter::install!();

fn forward(vx: f64) -> Reference {
    Reference {
        velocity_m_s: [vx, 0.0],
        ..Reference::default()
    }
}

/// The gradient of the QP after an update with `preview` from `state`.
fn gradient(preview: &[Reference], state: &MpcState) -> Vec<f64> {
    let (_, mut problem, _, _) = balanced();
    problem.update_previewed(state, preview).unwrap();
    problem.qp().gradient.clone()
}

#[test]
fn one_sample_and_a_held_preview_are_the_constant_reference() {
    let (model, mut problem, _, _) = balanced();
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.3);
    state.masses[0].velocity_m_s = [0.2, 0.05];
    let r = Reference {
        velocity_m_s: [0.4, 0.1],
        yaw_rate_rad_s: 0.3,
        position_m: None,
    };
    problem.update(&state, &r).unwrap();
    let constant = problem.qp().gradient.clone();
    let n = problem.steps();
    assert_eq!(gradient(&[r], &state), constant);
    assert_eq!(gradient(&vec![r; n], &state), constant);
    // a shorter preview holds its last sample
    let short = [forward(0.1), forward(0.3), r];
    let mut held = vec![r; n];
    held[..3].copy_from_slice(&short);
    assert_eq!(gradient(&short, &state), gradient(&held, &state));
    assert_ne!(gradient(&short, &state), constant);
}

/// A stop announced at sample 8 (0.9 s ahead): the plan slows down before it
/// and ends near rest, where the constant reference keeps going.
#[test]
fn an_announced_stop_is_planned_for() {
    let (model, mut problem, mut solver, mut plan) = balanced();
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    state
        .masses
        .iter_mut()
        .for_each(|m| m.velocity_m_s = [0.4, 0.0]);
    let n = problem.steps();
    let mut preview = vec![forward(0.4); n];
    preview[8..].iter_mut().for_each(|r| *r = forward(0.0));
    let mut last_velocity = |preview: &[Reference]| {
        problem.update_previewed(&state, preview).unwrap();
        solver.prepare(problem.qp()).unwrap();
        solver.solve(problem.qp()).unwrap();
        problem
            .decode(solver.solution(), &state, &mut plan)
            .unwrap();
        let v = |k: usize| plan.samples[k].masses[0].velocity_m_s[0];
        (v(4), v(n - 1))
    };
    let (previewed_mid, previewed_end) = last_velocity(&preview);
    let (constant_mid, constant_end) = last_velocity(&[forward(0.4)]);
    assert!(previewed_end.abs() < 0.05, "{previewed_end}");
    assert!((constant_end - 0.4).abs() < 0.02, "{constant_end}");
    // it starts braking before the stop's sample
    assert!(
        previewed_mid < constant_mid - 0.01,
        "{previewed_mid} {constant_mid}"
    );
}

#[test]
fn bad_previews_are_refused_with_the_field() {
    let (model, mut problem, _, _) = balanced();
    let state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    let n = problem.steps();
    for (preview, field) in [
        (vec![], "reference preview"),
        (vec![forward(0.1); n + 1], "reference preview"),
        (
            vec![forward(0.1), forward(f64::NAN)],
            "reference.velocity_m_s",
        ),
    ] {
        match problem.update_previewed(&state, &preview) {
            Err(FormulationError::InvalidInput { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{} samples: {other:?}", preview.len()),
        }
    }
}

#[test]
fn a_previewed_update_solve_decode_allocates_nothing() {
    let (model, mut problem, mut solver, mut plan) = balanced();
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.3);
    let n = problem.steps();
    let mut preview: Vec<Reference> = (0..n).map(|k| forward(0.04 * k as f64)).collect();
    problem.update_previewed(&state, &preview).unwrap();
    solver.prepare(problem.qp()).unwrap();
    let mut counted = 0;
    for cycle in 0..100 {
        // a new preview each cycle, shorter every other one
        preview.rotate_left(1);
        let len = if cycle % 2 == 0 { n } else { n / 2 };
        let ((), allocations) = count_allocations(|| {
            problem.update_previewed(&state, &preview[..len]).unwrap();
            solver.solve(problem.qp()).unwrap();
            problem
                .decode(solver.solution(), &state, &mut plan)
                .unwrap();
            state.masses.copy_from_slice(&plan.next_state.masses);
        });
        if cycle >= 5 {
            counted += allocations;
        }
    }
    assert_eq!(counted, 0);
    assert!(state.masses[0].velocity_m_s[0] > 0.05);
}
