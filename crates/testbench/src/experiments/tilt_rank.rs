//! The tilt mode's controllability (II.3.3): the Kalman rank of the tilt
//! model's linearisation about each edge, per mass count and horizon,
//! computed by the code's model ([`TiltDiscretization`]) next to the ranks
//! derived by hand from the model's structure (docs/math.md §6.2, derived
//! in full in `crates/predictive-model/tests/tilt_controllability.rs`). No
//! simulator. The text is in `templates/experiments/tilt_rank.md`.

use faer::Mat;
use omnimpc_controller::Config;
use omnimpc_model::{MassModel, RobotModel, RobotSettings};
use omnimpc_predictive_model::TiltDiscretization;
use omnimpc_predictive_model::controllability::{numerical_rank, reachability_matrix};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};

fn text() -> Template {
    Template::parse(
        "tilt_rank.md",
        include_str!("../../templates/experiments/tilt_rank.md"),
    )
}

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "tilt-rank",
        thesis: "II.3.3",
        title: "Tilt-mode controllability: Kalman ranks per edge and horizon",
        cases,
        run,
        summarise,
    }
}

/// The horizons `N` of the table.
const HORIZONS: [usize; 8] = [1, 2, 3, 4, 5, 8, 16, 24];
/// The powers `k` of the continuous Kalman matrix.
const POWERS: [usize; 6] = [1, 2, 3, 4, 5, 6];

#[derive(Clone, Debug, Serialize, Deserialize)]
struct RankCase {
    masses: usize,
}

/// One case per mass count, the same in both grids (milliseconds each).
fn cases(_quick: bool) -> Vec<Case> {
    [1, 2, 3]
        .map(|masses| Case::new(format!("masses-{masses}"), RankCase { masses }))
        .to_vec()
}

/// The ranks of one edge.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct EdgeRanks {
    /// The wheel the edge lifts.
    wheel: usize,
    /// `rank [B, A B, .., A^(k-1) B]` of the continuous system per [`POWERS`].
    continuous: Vec<usize>,
    /// Rank of the `N`-sample reachability matrix per [`HORIZONS`].
    horizon: Vec<usize>,
    /// Rank of its `psi`, `psi'` rows per [`HORIZONS`].
    tilt_rows: Vec<usize>,
    /// With one jerk alone (two masses only): the base's, the upper body's,
    /// continuous with `k = 8`.
    single_input: Vec<usize>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct RankRecord {
    masses: usize,
    state_dimension: usize,
    period_s: f64,
    edges: Vec<EdgeRanks>,
}

fn settings(masses: usize) -> Result<RobotSettings, ExpError> {
    Ok(match masses {
        1 => RobotSettings {
            mass_model: MassModel::One,
            ..RobotSettings::default()
        },
        2 => RobotSettings::default(),
        3 => RobotSettings::pepper_three_masses(),
        other => return Err(format!("tilt-rank: no model with {other} masses (1, 2, 3)").into()),
    })
}

fn run(params: &Value) -> Result<Value, ExpError> {
    let case: RankCase = serde_json::from_value(params.clone())?;
    let config = Config::default();
    let model = RobotModel::new(&settings(case.masses)?, &config.support)?;
    let n = model.reduced.len();
    let period_s = config.mpc.horizon.sampling_period_s;
    let rank =
        |a: &Mat<f64>, b: &Mat<f64>, inputs: &[usize], k: usize| -> Result<usize, ExpError> {
            let m = reachability_matrix(a.as_ref(), b.as_ref(), inputs, k)
                .ok_or("tilt-rank: mismatched system shapes")?;
            numerical_rank(m.as_ref()).ok_or_else(|| "tilt-rank: the SVD did not converge".into())
        };
    let all: Vec<usize> = (0..n).collect();
    let mut edges = Vec::new();
    let mut state_dimension = 0;
    for wheel in 0..3 {
        let tilt = model
            .tilt_model(wheel, model.flat_gravity())
            .ok_or_else(|| format!("tilt-rank: no tilt model about wheel {wheel}'s edge"))?;
        let cont = TiltDiscretization::continuous(&tilt)?;
        let disc = TiltDiscretization::new(&tilt, period_s)?;
        state_dimension = disc.state_dimension();
        let mut e = EdgeRanks {
            wheel,
            continuous: Vec::new(),
            horizon: Vec::new(),
            tilt_rows: Vec::new(),
            single_input: Vec::new(),
        };
        for k in POWERS {
            e.continuous.push(rank(&cont.a, &cont.b, &all, k)?);
        }
        for steps in HORIZONS {
            let reach = reachability_matrix(disc.a.as_ref(), disc.b.as_ref(), &all, steps)
                .ok_or("tilt-rank: mismatched system shapes")?;
            e.horizon
                .push(numerical_rank(reach.as_ref()).ok_or("tilt-rank: the SVD did not converge")?);
            let rows = reach.as_ref().subrows(disc.angle_index(), 2);
            e.tilt_rows
                .push(numerical_rank(rows).ok_or("tilt-rank: the SVD did not converge")?);
        }
        if n == 2 {
            for input in [0, 1] {
                e.single_input.push(rank(&cont.a, &cont.b, &[input], 8)?);
            }
        }
        edges.push(e);
    }
    Ok(serde_json::to_value(RankRecord {
        masses: n,
        state_dimension,
        period_s,
        edges,
    })?)
}

/// The hand-derived rank of the continuous `K_k` with `n` masses.
fn expected_continuous(n: usize, k: usize) -> usize {
    match k {
        0..=3 => n * k,
        4 => 3 * n + 1,
        _ => 3 * n + 2,
    }
}

/// The hand-derived rank of the `N`-sample reachability matrix.
fn expected_horizon(n: usize, steps: usize) -> usize {
    let m = steps.min(5);
    n * m - (n - 1) * m.saturating_sub(3)
}

/// The ranks of the three edges as `a / b / c`, or the one value if they agree.
fn per_edge(values: impl Iterator<Item = usize>) -> String {
    let v: Vec<usize> = values.collect();
    if v.windows(2).all(|w| w[0] == w[1]) {
        v.first().map_or("—".into(), |x| x.to_string())
    } else {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(" / ")
    }
}

fn summarise(_ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let t = text();
    let mut runs: Vec<RankRecord> = records
        .iter()
        .map(|r| r.get::<RankRecord>())
        .collect::<Result<_, _>>()?;
    runs.sort_by_key(|r| r.masses);
    let mut out = Section::with_intro(t.get("intro")?);
    let mut horizon_rows = Vec::new();
    let mut continuous_rows = Vec::new();
    for r in &runs {
        let n = r.masses;
        for (i, &steps) in HORIZONS.iter().enumerate() {
            horizon_rows.push(vec![
                n.to_string(),
                r.state_dimension.to_string(),
                steps.to_string(),
                per_edge(r.edges.iter().map(|e| e.horizon[i])),
                expected_horizon(n, steps).to_string(),
                per_edge(r.edges.iter().map(|e| e.tilt_rows[i])),
                (n * steps).min(2).to_string(),
            ]);
        }
        let got: Vec<String> = (0..POWERS.len())
            .map(|i| per_edge(r.edges.iter().map(|e| e.continuous[i])))
            .collect();
        let expected: Vec<String> = POWERS
            .iter()
            .map(|&k| expected_continuous(n, k).to_string())
            .collect();
        continuous_rows.push(vec![n.to_string(), got.join(", "), expected.join(", ")]);
        checks(&mut out, r);
    }
    out.table(t.get("horizon.table")?, &horizon_rows);
    out.table(t.get("continuous.table")?, &continuous_rows);
    if let Some(two) = runs.iter().find(|r| r.masses == 2) {
        let base = per_edge(
            two.edges
                .iter()
                .filter_map(|e| e.single_input.first().copied()),
        );
        let upper = per_edge(
            two.edges
                .iter()
                .filter_map(|e| e.single_input.get(1).copied()),
        );
        out.para(&t.fill("single", &[("base", &base), ("upper", &upper)])?);
    }
    out.para(t.get("agrees")?);
    Ok(out)
}

fn checks(out: &mut Section, r: &RankRecord) {
    let n = r.masses;
    let mut wrong = Vec::new();
    for e in &r.edges {
        for (i, &k) in POWERS.iter().enumerate() {
            if e.continuous[i] != expected_continuous(n, k) {
                wrong.push(format!("wheel {} K_{k}: {}", e.wheel, e.continuous[i]));
            }
        }
        for (i, &steps) in HORIZONS.iter().enumerate() {
            if e.horizon[i] != expected_horizon(n, steps) {
                wrong.push(format!("wheel {} N = {steps}: {}", e.wheel, e.horizon[i]));
            }
            if e.tilt_rows[i] != (n * steps).min(2) {
                wrong.push(format!(
                    "wheel {} tilt rows N = {steps}: {}",
                    e.wheel, e.tilt_rows[i]
                ));
            }
        }
        if n == 2 && e.single_input != [5, 5] {
            wrong.push(format!(
                "wheel {} one jerk alone: {:?}",
                e.wheel, e.single_input
            ));
        }
    }
    let edges = r.edges.len();
    out.check(Check::new(
        format!("{n} mass(es): every rank of the three edges is the hand-derived one"),
        wrong.is_empty() && edges == 3 && r.state_dimension == 3 * n + 2,
        if wrong.is_empty() {
            format!(
                "{edges} edges x ({} powers + {} horizons x 2), state dimension {}",
                POWERS.len(),
                HORIZONS.len(),
                r.state_dimension
            )
        } else {
            wrong.join("; ")
        },
    ));
    let at16 = HORIZONS.iter().position(|&s| s == 16);
    out.check(Check::new(
        format!("{n} mass(es): the recovery's 16 samples reach every state (rank = 3n + 2) about every edge"),
        at16.is_some_and(|i| r.edges.iter().all(|e| e.horizon[i] == 3 * n + 2)) && edges == 3,
        format!(
            "ranks at N = 16: {} of {}",
            at16.map_or("—".into(), |i| per_edge(r.edges.iter().map(|e| e.horizon[i]))),
            3 * n + 2
        ),
    ));
}
