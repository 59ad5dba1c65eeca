//! `cargo xtask qp-export`: run a scripted scenario of MPC cycles on the
//! reduced model and write every exported cycle's QP and solution as JSON
//! (format: docs/qp-export.md).

use std::path::PathBuf;

use omnimpc_controller::Config;
use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::{ActiveSetSolver, ClarabelSolver, QpRecord, QpSolver};
use omnimpc_supervisor::scenario::{Scenario, run_scenario};

use crate::TaskError;

/// Arguments of `qp-export`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario: ramp, infeasible, slope, tilt or all.
    #[arg(long, default_value = "all")]
    scenario: String,
    /// Output directory (one sub-directory per scenario).
    #[arg(long)]
    out: PathBuf,
    /// Export every K-th control cycle (1 = all; a QP is about 0.6 MB of JSON).
    #[arg(long, default_value_t = 10)]
    every: usize,
    /// Solver: active-set or clarabel.
    #[arg(long, default_value = "active-set")]
    solver: String,
    /// Controller configuration (TOML); default: Pepper's defaults.
    #[arg(long)]
    config: Option<PathBuf>,
}

/// Run the export.
pub fn run(args: &Args) -> Result<(), TaskError> {
    let config = match &args.config {
        Some(path) => Config::from_toml_file(path)?,
        None => Config::default(),
    };
    let model = RobotModel::new(&config.robot, &config.support)?;
    let scenarios: Vec<Scenario> = if args.scenario == "all" {
        Scenario::ALL.to_vec()
    } else {
        vec![Scenario::from_name(&args.scenario).ok_or_else(|| {
            format!(
                "unknown scenario {:?}: expected ramp, infeasible, slope, tilt or all",
                args.scenario
            )
        })?]
    };
    if args.every == 0 {
        return Err("--every must be at least 1".into());
    }
    let solver_name = args.solver.clone();
    let mut make_solver = || -> Box<dyn QpSolver + Send> {
        match solver_name.as_str() {
            "clarabel" => match ClarabelSolver::new(Default::default()) {
                Ok(s) => Box::new(s),
                Err(_) => Box::new(ActiveSetSolver::default()),
            },
            _ => Box::new(ActiveSetSolver::default()),
        }
    };
    if !matches!(args.solver.as_str(), "active-set" | "clarabel") {
        return Err(format!(
            "unknown solver {:?}: expected active-set or clarabel",
            args.solver
        )
        .into());
    }
    for scenario in scenarios {
        let dir = args.out.join(scenario.name());
        std::fs::create_dir_all(&dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
        let mut written = 0usize;
        let mut failure: Option<TaskError> = None;
        let mut sizes = (0usize, 0usize);
        let cycles = run_scenario(scenario, &model, &config.mpc, &mut make_solver, &mut |c| {
            if failure.is_some() || c.index % args.every != 0 {
                return;
            }
            sizes = (c.qp.n(), c.qp.m());
            let path = dir.join(format!("cycle_{:04}.json", c.index));
            let result = QpRecord::to_json_string(c.qp, c.solution, c.kind.name())
                .map_err(TaskError::from)
                .and_then(|text| {
                    std::fs::write(&path, text)
                        .map_err(|e| TaskError::from(format!("writing {}: {e}", path.display())))
                });
            match result {
                Ok(()) => written += 1,
                Err(e) => failure = Some(e),
            }
        })?;
        if let Some(e) = failure {
            return Err(e);
        }
        println!(
            "{:<10} {cycles:>4} cycles, {written:>3} QPs written to {} (last: n = {}, m = {} general rows before folding the bounds)",
            scenario.name(),
            dir.display(),
            sizes.0,
            sizes.1
        );
    }
    Ok(())
}
