//! The planned offset of the upper body's CoM (the arms): its CoP term is
//! the two-mass CoP of the offset mass (`m_c/M (d - h_c/g d'')`), the plan
//! leans the body against it, no offset is the nominal problem bit for bit,
//! bad offsets are refused, and setting them allocates nothing.

mod common;

use common::balanced;
use omnimpc_alloc_counter::count_allocations;
use omnimpc_qp_formulation::{FormulationError, MpcState, QpSolver, Reference};

omnimpc_alloc_counter::install!();

/// The plan's CoP (ground frame) per sample for an all-zero solution (the
/// free response) after an update from `state`.
fn free_cop(offsets: Option<&[[f64; 2]]>, state: &MpcState) -> Vec<[f64; 2]> {
    let (_, mut problem, _, mut plan) = balanced();
    if let Some(d) = offsets {
        problem.set_upper_body_offsets(d).unwrap();
    }
    problem.update(state, &Reference::default()).unwrap();
    let zeros = vec![0.0; problem.qp().n()];
    problem.decode(&zeros, state, &mut plan).unwrap();
    plan.samples.iter().map(|s| s.cop_m).collect()
}

#[test]
fn the_cop_term_is_the_offset_mass_s_zmp() {
    let (model, problem, _, _) = balanced();
    let n = problem.steps();
    let period = 0.1;
    let state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    let upper = &model.reduced.masses[1];
    let share = upper.mass_kg / model.reduced.total_mass_kg();
    let without = free_cop(None, &state);
    // a constant offset: the CoP moves by m_c/M d at every sample
    let held = free_cop(Some(&[[0.05, -0.02]]), &state);
    for k in 0..n {
        for a in 0..2 {
            let expected = share * [0.05, -0.02][a];
            let moved = held[k][a] - without[k][a];
            assert!(
                (moved - expected).abs() < 1e-12,
                "{k} {a}: {moved} {expected}"
            );
        }
    }
    // a gesture d(t) = A sin(w t): the CoP moves by m_c/M (d + h_c w^2/g d)
    let (amp, w) = (0.06, 2.0 * std::f64::consts::PI / 1.6);
    let d = |t: f64| amp * (w * t).sin();
    let gesture: Vec<[f64; 2]> = (0..n).map(|k| [d((k + 1) as f64 * period), 0.0]).collect();
    let moved = free_cop(Some(&gesture), &state);
    let factor = 1.0 + upper.height_m * w * w / 9.81;
    // the second difference of a sine: d'' (1 - (wT)^2/12) to first order;
    // the first sample takes the second's (one sample of phase)
    let discretisation = share * upper.height_m / 9.81 * amp * w * w * (w * period).powi(2) / 12.0;
    for k in 1..n - 1 {
        let t = (k + 1) as f64 * period;
        let expected = share * factor * d(t);
        let got = moved[k][0] - without[k][0];
        assert!(
            (got - expected).abs() <= 1.5 * discretisation + 1e-12,
            "{k}: {got} {expected} ({discretisation})"
        );
        assert!((moved[k][1] - without[k][1]).abs() < 1e-15);
    }
}

/// An offset growing to one that would put the CoP past the front edge: the CoP rows make
/// the legs take the body back, and the planned CoP (offset included) stays
/// inside the triangle.
#[test]
fn the_cop_rows_lean_the_body_against_a_forward_offset() {
    let (model, mut problem, mut solver, mut plan) = balanced();
    let state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    let triangle = model.support_triangle();
    let n = problem.steps();
    let mut lean = |offset: f64| {
        // out to `offset` smoothly over the first 1.2 s, then held
        let ramp: Vec<[f64; 2]> = (0..n)
            .map(|k| {
                let s = ((k + 1) as f64 / 12.0).min(1.0);
                [offset * 0.5 * (1.0 - (std::f64::consts::PI * s).cos()), 0.0]
            })
            .collect();
        problem.set_upper_body_offsets(&ramp).unwrap();
        problem.update(&state, &Reference::default()).unwrap();
        solver.prepare(problem.qp()).unwrap();
        solver.solve(problem.qp()).unwrap();
        problem
            .decode(solver.solution(), &state, &mut plan)
            .unwrap();
        let mut body: f64 = f64::INFINITY;
        let mut margin: f64 = f64::INFINITY;
        for s in &plan.samples {
            let b = s.masses[0].position_m;
            body = body.min(s.masses[1].position_m[0] - b[0]);
            margin = margin.min(triangle.margin_of([s.cop_m[0] - b[0], s.cop_m[1] - b[1]]));
        }
        (body, margin)
    };
    let (rest_body, rest_margin) = lean(0.0);
    let share = model.reduced.masses[1].mass_kg / model.reduced.total_mass_kg();
    // the offset alone would take this much of the margin
    let (body, margin) = lean(0.25);
    assert!(share * 0.25 > rest_margin, "{rest_margin}");
    assert!(margin > 0.0, "{margin}");
    assert!(body < rest_body - 0.02, "{body} {rest_body}");
}

#[test]
fn no_offset_is_the_nominal_problem_bit_for_bit() {
    let (model, mut problem, _, _) = balanced();
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.2);
    state.masses[0].velocity_m_s = [0.3, 0.1];
    let r = Reference {
        velocity_m_s: [0.4, 0.0],
        yaw_rate_rad_s: 0.3,
        position_m: None,
    };
    problem.update(&state, &r).unwrap();
    let (g, u) = (problem.qp().gradient.clone(), problem.qp().upper.clone());
    problem.set_upper_body_offsets(&[[0.1, 0.0]]).unwrap();
    problem.update(&state, &r).unwrap();
    assert_ne!(problem.qp().upper, u);
    problem.set_upper_body_offsets(&[]).unwrap();
    problem.update(&state, &r).unwrap();
    assert_eq!(problem.qp().gradient, g);
    assert_eq!(problem.qp().upper, u);
}

#[test]
fn bad_offsets_are_refused_and_the_old_ones_kept() {
    let (_, mut problem, _, _) = balanced();
    let n = problem.steps();
    problem.set_upper_body_offsets(&[[0.01, 0.02]]).unwrap();
    for bad in [vec![[0.0; 2]; n + 1], vec![[0.0, f64::NAN]]] {
        match problem.set_upper_body_offsets(&bad) {
            Err(FormulationError::InvalidInput { field, .. }) => {
                assert_eq!(field, "upper body offsets")
            }
            other => panic!("{other:?}"),
        }
        assert!(
            problem
                .upper_body_offsets()
                .iter()
                .all(|d| *d == [0.01, 0.02])
        );
    }
}

#[test]
fn setting_offsets_and_updating_allocates_nothing() {
    let (model, mut problem, mut solver, mut plan) = balanced();
    let state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    let n = problem.steps();
    let offsets: Vec<[f64; 2]> = (0..n).map(|k| [0.01 * k as f64, 0.0]).collect();
    problem.update(&state, &Reference::default()).unwrap();
    solver.prepare(problem.qp()).unwrap();
    let ((), allocations) = count_allocations(|| {
        for len in [n, 3, 0, n] {
            problem.set_upper_body_offsets(&offsets[..len]).unwrap();
            problem.update(&state, &Reference::default()).unwrap();
            solver.solve(problem.qp()).unwrap();
            problem
                .decode(solver.solution(), &state, &mut plan)
                .unwrap();
        }
    });
    assert_eq!(allocations, 0);
}
