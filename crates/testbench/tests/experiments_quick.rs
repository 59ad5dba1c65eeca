//! The regression checks of `cargo xtask experiments --quick`, as a test: the
//! quick grid of every experiment of chapter V runs on the simulated Pepper
//! (two worker threads) and every check of the report must pass. The same
//! checks as the command line's, built by the same summaries; the figures
//! are described but not drawn (drawing is the command line's business).

use omnimpc_testbench::experiments::{
    Ctx, Experiment, Record, build_report, plan_jobs, registry, run_jobs,
};

#[test]
fn the_quick_grid_passes_every_regression_check() {
    let all = registry();
    let selected: Vec<&Experiment> = all.iter().collect();
    let (jobs, total) = plan_jobs(&selected, true, None);
    assert_eq!(jobs.len(), total, "no shard: every case runs");
    let mut records: Vec<Record> = Vec::with_capacity(total);
    let mut failures = Vec::new();
    run_jobs(jobs, true, 2, |result| match result {
        Ok(record) => records.push(record),
        Err(e) => failures.push(e.to_string()),
    });
    assert!(failures.is_empty(), "cases failed: {failures:#?}");
    let ctx = Ctx {
        link_prefix: "plots/".into(),
        quick: true,
    };
    let report = build_report(&selected, &records, &ctx, "").expect("the report builds");
    for experiment in &selected {
        assert!(
            report
                .checks
                .iter()
                .any(|(name, _)| name == experiment.name),
            "{} has no check",
            experiment.name
        );
    }
    let failed: Vec<String> = report
        .checks
        .iter()
        .filter(|(_, c)| !c.passed)
        .map(|(experiment, c)| format!("{experiment}: {} ({})", c.name, c.detail))
        .collect();
    assert!(
        failed.is_empty(),
        "{} of {} checks failed:\n{}",
        failed.len(),
        report.checks.len(),
        failed.join("\n")
    );
    assert!(
        !report.figures.is_empty(),
        "the summaries describe their figures"
    );
}
