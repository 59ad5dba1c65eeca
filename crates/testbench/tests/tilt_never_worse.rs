//! Issue 19's acceptance on a CI-sized part of the push sweep: on every plant
//! of `sweep_variants` (the model's and the ones unlike it), 0°, 90°, 180°
//! and 225° × 10, 14 and 18 N·s for 0.15 s, the default strategy never lets
//! the robot fall or stay unsettled where `balanced_only` recovers,
//! recovers strictly more pushes in every plant, and the leg IK fails in no
//! cycle of any push (docs/supervisor.md, "Used or declined").
//! `cargo test --release -p omnimpc-testbench --test tilt_never_worse`
//! (384 pushes).

use std::collections::BTreeMap;

use omnimpc_controller::Config;
use omnimpc_testbench::plant_variant::sweep_variants;
use omnimpc_testbench::push::PushSummary;
use omnimpc_testbench::push_sweep::{SweepCase, SweepGrid, run_sweep, sweep_table};

fn variants() -> Vec<String> {
    sweep_variants()
        .iter()
        .map(|v| v.name.to_string())
        .collect()
}

fn grid() -> SweepGrid {
    SweepGrid {
        variants: variants(),
        directions_deg: vec![0.0, 90.0, 180.0, 225.0],
        impulses_n_s: vec![10.0, 14.0, 18.0],
        durations_s: vec![0.15],
        strategies: vec!["balanced_only".into(), "unified".into()],
    }
}

#[test]
fn the_default_strategy_is_never_worse_and_recovers_more_in_every_plant() {
    assert_eq!(Config::default().supervisor.strategy.name(), "unified");
    let grid = grid();
    let records = run_sweep(&grid, None, 2, |_| {}).expect("sweep");
    assert_eq!(records.len(), grid.cases().len());
    // Each push's outcome, by (variant, direction, impulse) and strategy,
    // read from the records themselves.
    let mut outcome: BTreeMap<(String, i64, i64), BTreeMap<String, bool>> = BTreeMap::new();
    let mut ik_failures = Vec::new();
    for r in &records {
        let case: SweepCase = serde_json::from_value(r.params.clone()).expect("case");
        let summary: PushSummary = r.get().expect("summary");
        if summary.leg_ik_failures > 0 {
            ik_failures.push(format!(
                "{} ({} cycles)",
                case.id(),
                summary.leg_ik_failures
            ));
        }
        outcome
            .entry((
                case.variant.clone(),
                case.direction_deg.round() as i64,
                (case.impulse_n_s * 10.0).round() as i64,
            ))
            .or_default()
            .insert(case.strategy.clone(), summary.recovered);
    }
    let mut worse = Vec::new();
    let mut totals: BTreeMap<(String, String), usize> = BTreeMap::new();
    for ((variant, direction, impulse), by_strategy) in &outcome {
        let balanced = by_strategy["balanced_only"];
        let unified = by_strategy["unified"];
        if balanced && !unified {
            worse.push(format!(
                "{variant} {direction}° {:.1} N·s",
                *impulse as f64 / 10.0
            ));
        }
        for (strategy, recovered) in by_strategy {
            *totals
                .entry((variant.clone(), strategy.clone()))
                .or_default() += usize::from(*recovered);
        }
    }
    assert!(
        worse.is_empty(),
        "unified does not recover where balanced_only does: {worse:?}"
    );
    assert!(ik_failures.is_empty(), "leg IK failures: {ik_failures:?}");
    let mut not_more = Vec::new();
    for variant in variants() {
        let total = |s: &str| {
            totals
                .get(&(variant.to_string(), s.to_string()))
                .copied()
                .unwrap_or(0)
        };
        if total("unified") <= total("balanced_only") {
            not_more.push(format!(
                "{variant}: unified recovers {}, balanced_only {}",
                total("unified"),
                total("balanced_only")
            ));
        }
    }
    assert!(not_more.is_empty(), "{not_more:?}");
    // The sweep's own table reports the same.
    let table = sweep_table(&records).expect("table");
    assert!(table.regressions.is_empty(), "{:?}", table.regressions);
    assert!(
        table.leg_ik_failures.is_empty(),
        "{:?}",
        table.leg_ik_failures
    );
    for variant in variants() {
        let t = &table.recovered_totals[&variant];
        assert_eq!(
            t["unified"],
            totals[&(variant.clone(), "unified".to_string())]
        );
    }
}
