//! Construction of a problem: the layout of the decision vector, the
//! objective and constraint rows of each kind, `H` and `C`.

use faer::Mat;
use omnimpc_model::RobotModel;

use crate::settings::{MpcSettings, WeightSettings};
use omnimpc_predictive_model::{
    CopPrediction, JerkIntegrator, JerkPrediction, TiltDiscretization, TiltPrediction,
};
use omnimpc_qp::DenseQp;

use super::super::types::{FormulationError, ProblemKind, Reference};
use super::{BoundRecipe, MpcProblem, Objective, ROW_GROUP, Row, Slacks, TiltPart};

impl MpcProblem {
    /// The problem `kind` for `model` and `config`, with the CoP map built for
    /// `gravity_m_s2` (ground frame; pass `model.flat_gravity()` on flat ground).
    /// Builds the prediction matrices, `H` and `C` (for a constant-yaw plan;
    /// the first [`update`](Self::update) may rebuild `C`).
    pub fn new(
        model: &RobotModel,
        config: &MpcSettings,
        kind: ProblemKind,
        gravity_m_s2: [f64; 3],
    ) -> Result<Self, FormulationError> {
        config.validate()?;
        check_gravity(gravity_m_s2)?;
        let steps = config.horizon.steps;
        let period_s = config.horizon.sampling_period_s;
        let masses = model.reduced.len();
        let jerk = JerkPrediction::new(period_s, steps)?;
        let coefficients = model.reduced.cop_coefficients(gravity_m_s2);
        let cop = CopPrediction::new(&jerk, &coefficients)?;
        let triangle = model.support_triangle();
        let edge_rows = [0, 1, 2].map(|e| triangle.edges()[e].inside_row());
        let tilt = tilt_part(model, config, kind, gravity_m_s2)?;
        let sides = config.limits.polygon_sides;
        let apothem = (std::f64::consts::PI / sides as f64).cos();
        let jerk_variables = 2 * masses * steps;
        let balanced = (kind == ProblemKind::Balanced).then_some(&config.limits);
        let (slacks, n) = slack_layout(jerk_variables, steps, &tilt, balanced);
        // 0-based sample of the impact (tilt recovery), past the horizon otherwise
        let impact = match kind {
            ProblemKind::TiltRecovery { impact_step, .. } => impact_step - 1,
            _ => usize::MAX,
        };
        let (objectives, objective_weights) =
            objective_list(kind, &config.weights, steps, masses, impact, tilt.is_some());
        let mut rows = row_list(steps, masses, sides, impact, lifted_of(&tilt));
        let traction = traction_part(model, config, &mut rows, slacks.traction, gravity_m_s2)?;
        let m = rows.len();
        let (cop_markov, markov) = first_columns(&cop, &jerk, steps);
        let turn_rows = &rows[..traction.as_ref().map_or(m, |t| t.first_row)];
        let turn = super::turn::TurnLayout::new(turn_rows, masses, steps, &cop_markov, &markov);
        let mut problem = Self {
            kind,
            steps,
            impact,
            period_s,
            control_period_s: config.horizon.control_period_s,
            masses,
            control_step: JerkIntegrator::new(config.horizon.control_period_s),
            sample_step: JerkIntegrator::new(period_s),
            markov,
            cop_markov,
            cop_position: coefficients.position.clone(),
            cop_acceleration: coefficients.acceleration.clone(),
            cop_offset_m: [0.0; 2],
            tilt,
            traction,
            mass_kg: model.reduced.masses.iter().map(|p| p.mass_kg).collect(),
            total_mass_kg: model.reduced.total_mass_kg(),
            sum_mass_height: model.reduced.sum_mass_height(),
            reference_offsets_m: model.reference_offsets_m(),
            edge_rows,
            incentre_m: triangle.incircle().0,
            wheel_rows: model.omniwheel.twist_to_wheels,
            omniwheel: model.omniwheel.clone(),
            base_mass_offset_m: model.base_mass_position_m(),
            weights: config.weights.clone(),
            limits: reach_limits(model, &config.limits)?,
            yaw_tolerance_rad: config.horizon.yaw_replan_tolerance_rad,
            polygon_normals: polygon_normals(sides),
            velocity_apothem_m_s: config.limits.base_velocity_m_s * apothem,
            acceleration_apothem_m_s2: config.limits.base_acceleration_m_s2 * apothem,
            jerk_variables,
            slacks,
            objective_rows: Mat::zeros(objectives.len(), n),
            tilt_objectives: tilt_objective_rows(&objectives),
            residual: vec![0.0; objectives.len()],
            raw_residual: vec![0.0; objectives.len()],
            adjoint: vec![[0.0; 3]; jerk_variables],
            target_velocity: vec![[0.0; 2]; steps],
            target_position: vec![[0.0; 2]; steps],
            gradient_terms: super::gradient::terms(&objectives, steps, masses),
            objectives,
            objective_weights,
            turn,
            rows,
            row_normal: vec![[0.0; 2]; m],
            bound_recipes: vec![BoundRecipe::default(); m],
            free_all: vec![0.0; (3 * 2 * masses + 4) * steps],
            qp: DenseQp::zeros(n, m),
            plan_rate: vec![0.0; steps],
            plan_yaw: vec![0.0; steps],
            plan_cos: vec![1.0; steps],
            plan_sin: vec![0.0; steps],
            candidate_rate: vec![0.0; steps],
            candidate_yaw: vec![0.0; steps],
            constraints_changed: true,
            pattern_changed: true,
            updated_once: false,
            origin_m: [0.0; 2],
            yaw0_rad: 0.0,
            yaw_rate0_rad_s: 0.0,
            yaw_acceleration0_rad_s2: 0.0,
            x0: vec![[0.0; 3]; 2 * masses],
            free: vec![0.0; 3 * 2 * masses * steps],
            cop_free: vec![0.0; 2 * steps],
            gravity_h: gravity_m_s2,
            lean_m: [0.0; 2],
            tilt_body_shift_m: [0.0; 2],
            scratch: vec![0.0; n],
            row_scratch: vec![0.0; ROW_GROUP * n],
            references: vec![Reference::default(); steps],
            arm_offsets_m: vec![[0.0; 2]; steps],
            arm_active: false,
            arm_cop_m: vec![[0.0; 2]; steps],
        };
        problem.tilt_body_shift_m = problem.body_shift_from_edge();
        problem.build_objective();
        problem.build_constraints();
        problem.tabulate_turn();
        Ok(problem)
    }
}

/// A gravity vector the CoP map can use: finite, pointing down.
fn check_gravity(gravity_m_s2: [f64; 3]) -> Result<(), FormulationError> {
    if gravity_m_s2.iter().all(|g| g.is_finite()) && gravity_m_s2[2] < 0.0 {
        Ok(())
    } else {
        Err(FormulationError::InvalidInput {
            field: "gravity_m_s2",
            detail: format!("{gravity_m_s2:?}: must be finite with gz < 0"),
        })
    }
}

/// The indices of the tilt objectives (angle, rate) among `objectives`.
fn tilt_objective_rows(objectives: &[Objective]) -> Vec<usize> {
    objectives
        .iter()
        .enumerate()
        .filter(|(_, o)| matches!(o, Objective::TiltAngle(_) | Objective::TiltRate(_)))
        .map(|(r, _)| r)
        .collect()
}

/// `limits` with the body offset's half widths those of the box the leg
/// reaches ([`RobotModel::leg_reach`]): the planned `c - b` stays where the
/// leg IK solves it, in every mode.
fn reach_limits(
    model: &RobotModel,
    limits: &crate::settings::LimitSettings,
) -> Result<crate::settings::LimitSettings, FormulationError> {
    let reach = model.leg_reach([limits.body_offset_x_m, limits.body_offset_y_m])?;
    let [x, y] = reach.half_widths_m();
    Ok(crate::settings::LimitSettings {
        body_offset_x_m: x,
        body_offset_y_m: y,
        ..limits.clone()
    })
}

/// The tilt part of a tilt-recovery problem `kind` (`None` for the others).
fn tilt_part(
    model: &RobotModel,
    config: &MpcSettings,
    kind: ProblemKind,
    gravity_m_s2: [f64; 3],
) -> Result<Option<TiltPart>, FormulationError> {
    let steps = config.horizon.steps;
    let period_s = config.horizon.sampling_period_s;
    let triangle = model.support_triangle();
    let tilt = match kind {
        ProblemKind::TiltRecovery {
            lifted_wheel,
            impact_step,
        } => {
            if impact_step == 0 || impact_step > steps {
                return Err(FormulationError::ImpactStep { impact_step, steps });
            }
            let edge = *triangle
                .edge_lifting(lifted_wheel)
                .ok_or(FormulationError::UnknownEdge(lifted_wheel))?;
            let margin = config.limits.edge_cop_margin_m;
            if 2.0 * margin >= edge.length_m {
                return Err(FormulationError::Setting {
                    key: "limits.edge_cop_margin_m".into(),
                    value: margin.to_string(),
                    problem: format!(
                        "leaves nothing of the {:.3} m edge lifting wheel {lifted_wheel}",
                        edge.length_m
                    ),
                });
            }
            let tilt_model = model
                .tilt_model(lifted_wheel, gravity_m_s2)
                .ok_or(FormulationError::UnknownEdge(lifted_wheel))?;
            let prediction = TiltPrediction::new(&tilt_model, period_s, steps)?;
            let control_step =
                TiltDiscretization::new(&tilt_model, config.horizon.control_period_s)?;
            let s = control_step.state_dimension();
            Some(TiltPart {
                delta_m: edge.normal[0] * edge.start_m[0] + edge.normal[1] * edge.start_m[1],
                edge_cop_rows: edge_cop_rows(&edge, config.limits.edge_cop_margin_m),
                lifted_wheel,
                model: tilt_model,
                prediction,
                control_step,
                x0: vec![0.0; s],
                angle_free: vec![0.0; steps],
                rate_free: vec![0.0; steps],
                constant: 0.0,
                disturbance: Default::default(),
            })
        }
        _ => None,
    };
    Ok(tilt)
}

/// The traction rows appended to `rows` and their part, with the traction
/// `slack` (`None`: no traction rows).
fn traction_part(
    model: &RobotModel,
    config: &MpcSettings,
    rows: &mut Vec<Row>,
    slack: Option<usize>,
    gravity_m_s2: [f64; 3],
) -> Result<Option<super::traction::TractionPart>, FormulationError> {
    let Some(slack) = slack else {
        return Ok(None);
    };
    let first_row = rows.len();
    let samples = config.limits.traction_samples.min(config.horizon.steps);
    rows.extend(super::traction::traction_rows(samples));
    Ok(Some(super::traction::TractionPart::new(
        &model.traction()?,
        &config.limits,
        first_row,
        slack,
        -gravity_m_s2[2],
        samples,
    )))
}

/// The lifted wheel of a tilt part.
fn lifted_of(tilt: &Option<TiltPart>) -> Option<usize> {
    tilt.as_ref().map(|t| t.lifted_wheel)
}

/// The rows of the CoP along `edge` (relative to the base mass, base yaw
/// frame): with the tangent `t` from the start vertex `s` to the end `e`,
/// `t . x <= t . e - margin` and `-t . x <= -t . s - margin` (docs/math.md
/// §7.2, the CoP on the edge).
fn edge_cop_rows(edge: &omnimpc_model::TriangleEdge, margin_m: f64) -> [([f64; 2], f64); 2] {
    let d = [
        edge.end_m[0] - edge.start_m[0],
        edge.end_m[1] - edge.start_m[1],
    ];
    let length = (d[0] * d[0] + d[1] * d[1]).sqrt().max(f64::MIN_POSITIVE);
    let t = [d[0] / length, d[1] / length];
    let dot = |v: [f64; 2]| t[0] * v[0] + t[1] * v[1];
    [
        (t, dot(edge.end_m) - margin_m),
        ([-t[0], -t[1]], -dot(edge.start_m) - margin_m),
    ]
}

/// The outward normals of the velocity and acceleration polygons' sides.
fn polygon_normals(sides: usize) -> Vec<[f64; 2]> {
    // With an even number of sides, side `i + sides / 2` is side `i`
    // negated exactly (not through cos/sin of `a + pi`), so the two rows
    // of an opposite pair are exact negatives and the active-set solver
    // merges them into one two-sided row (`ActiveSetSettings::eliminate_slacks`).
    let mut polygon_normals: Vec<[f64; 2]> = Vec::with_capacity(sides);
    for i in 0..sides {
        if sides.is_multiple_of(2) && i >= sides / 2 {
            let [x, y] = polygon_normals[i - sides / 2];
            polygon_normals.push([-x, -y]);
        } else {
            let a = 2.0 * std::f64::consts::PI * (i as f64 + 0.5) / sides as f64;
            polygon_normals.push([a.cos(), a.sin()]);
        }
    }
    polygon_normals
}

/// The slack variables after the `jerk_variables` jerks, and the number of
/// variables.
/// `traction`: the balanced problem's limits (traction rows when
/// [`traction_rows`](crate::settings::LimitSettings::traction_rows)).
fn slack_layout(
    jerk_variables: usize,
    steps: usize,
    tilt: &Option<TiltPart>,
    traction: Option<&crate::settings::LimitSettings>,
) -> (Slacks, usize) {
    let (tilt, traction) = (tilt.is_some(), traction.is_some_and(|l| l.traction_rows()));
    let mut count = jerk_variables;
    let support = count;
    count += steps;
    let (velocity, acceleration, wheel, body) = (count, count + 1, count + 2, count + 3);
    count += 4;
    let (terminal, edge_cop) = if tilt {
        count += 2;
        (Some(count - 2), Some(count - 1))
    } else {
        (None, None)
    };
    let traction = traction.then(|| {
        count += 1;
        count - 1
    });
    let slacks = Slacks {
        support,
        velocity,
        acceleration,
        wheel,
        body,
        terminal,
        edge_cop,
        traction,
    };
    let n = count;
    (slacks, n)
}

/// The objective rows of `kind` and their weights (rows of weight 0 left
/// out); `impact` is the 0-based impact sample of a tilt recovery.
fn objective_list(
    kind: ProblemKind,
    w: &WeightSettings,
    steps: usize,
    masses: usize,
    impact: usize,
    tilt: bool,
) -> (Vec<Objective>, Vec<f64>) {
    let mut objectives = Vec::new();
    let mut objective_weights = Vec::new();
    let mut push = |o: Objective, weight: f64| {
        if weight > 0.0 {
            objectives.push(o);
            objective_weights.push(weight);
        }
    };
    for k in 0..steps {
        for a in 0..2 {
            match kind {
                ProblemKind::Balanced | ProblemKind::Landing => {
                    let velocity_weight = if kind == ProblemKind::Balanced {
                        w.velocity_tracking
                    } else {
                        w.landing_velocity
                    };
                    push(Objective::BaseVelocity(a, k), velocity_weight);
                    if kind == ProblemKind::Balanced {
                        push(Objective::BasePosition(a, k), w.position_tracking);
                    }
                    push(Objective::CopCentering(a, k), w.cop_centering);
                    for j in 1..masses {
                        push(Objective::Posture(j, a, k), w.posture);
                    }
                }
                ProblemKind::TiltRecovery { .. } if k > impact => {
                    // three wheels again: the landing objectives
                    push(Objective::BaseVelocity(a, k), w.landing_velocity);
                    push(Objective::CopCentering(a, k), w.cop_centering);
                    for j in 1..masses {
                        push(Objective::Posture(j, a, k), w.posture);
                    }
                }
                ProblemKind::TiltRecovery { .. } => {
                    // tilted: the base velocity weighted as after the
                    // impact, so that every impact sample's plan pays for
                    // the same motion (a late impact would otherwise save
                    // the landing's cost by hovering on the edge)
                    push(Objective::BaseVelocity(a, k), w.landing_velocity);
                    for j in 1..masses {
                        push(Objective::Posture(j, a, k), w.tilt_body_shift);
                    }
                }
            }
        }
        if tilt && k <= impact {
            push(Objective::TiltAngle(k), w.tilt_angle);
            push(Objective::TiltRate(k), w.tilt_rate);
        }
    }
    (objectives, objective_weights)
}

/// The first columns of the CoP's forced response per mass and of the jerk
/// integrator's position, velocity and acceleration ones (`steps` each).
fn first_columns(
    cop: &CopPrediction,
    jerk: &JerkPrediction,
    steps: usize,
) -> (Vec<Vec<f64>>, [Vec<f64>; 3]) {
    let cop_markov = cop
        .forced
        .iter()
        .map(|u| (0..steps).map(|m| u[(m, 0)]).collect())
        .collect();
    let markov = [&jerk.position, &jerk.velocity, &jerk.acceleration]
        .map(|c| (0..steps).map(|m| c.forced[0][(m, 0)]).collect());
    (cop_markov, markov)
}

/// The constraint rows of the problem, sample after sample; `impact` is the
/// 0-based impact sample of a tilt recovery and `lifted` the wheel it lifts
/// (`None` for the other problems). Up to the impact the CoP rows are those
/// along the edge, and the lifted wheel has no speed rows (it is in the air:
/// the actuation commands it for its landing, docs/math.md §7.2).
fn row_list(
    steps: usize,
    masses: usize,
    sides: usize,
    impact: usize,
    lifted: Option<usize>,
) -> Vec<Row> {
    let body_rows = masses > 1;
    let mut rows = Vec::new();
    for k in 0..steps {
        let tilted = lifted.is_some() && k <= impact;
        if tilted {
            rows.push(Row::EdgeCop(0, k));
            rows.push(Row::EdgeCop(1, k));
            // psi >= 0 up to the impact sample and psi <= 0 at it: psi = 0
            // there. An impact at the first sample (k = 0) keeps only
            // psi <= 0: the robot may land anywhere within that first
            // interval (an impact closer than one sample), which no
            // sampled impact time fits exactly.
            if k < impact || impact > 0 {
                rows.push(Row::TiltNonNegative(k));
            }
            if k == impact {
                rows.push(Row::TiltTerminal);
            }
        } else {
            for e in 0..3 {
                rows.push(Row::Cop(e, k));
            }
        }
        for i in 0..sides {
            rows.push(Row::Velocity(i, k));
        }
        for i in 0..sides {
            rows.push(Row::Acceleration(i, k));
        }
        for wheel_index in 0..3 {
            if tilted && lifted == Some(wheel_index) {
                continue;
            }
            for sign in 0..2 {
                rows.push(Row::Wheel(wheel_index, sign, k));
            }
        }
        if body_rows {
            for j in 1..masses {
                for a in 0..2 {
                    for sign in 0..2 {
                        rows.push(Row::Body(j, a, sign, k));
                    }
                }
            }
        }
    }
    rows
}
