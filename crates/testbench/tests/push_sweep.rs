//! The push sweep's machinery on a tiny grid (issue 19): shards merged give
//! the table of one run, the limit column is `RecoveryLimit`'s, and a case's
//! record is what running that push alone gives.
//! `cargo test --release -p omnimpc-testbench --test push_sweep`

use omnimpc_model::{RecoveryLimit, RecoveryLimitSettings, RobotModel};
use omnimpc_supervisor::RecoveryStrategy;
use omnimpc_testbench::experiments::merge_records;
use omnimpc_testbench::push::{PushRun, PushSummary, run_push};
use omnimpc_testbench::push_sweep::{SweepGrid, run_sweep, sweep_table};

fn tiny() -> SweepGrid {
    SweepGrid {
        variants: vec!["nominal".into()],
        directions_deg: vec![0.0, 90.0],
        impulses_n_s: vec![6.0, 13.5],
        durations_s: vec![0.15],
        strategies: vec!["none".into(), "balanced_only".into()],
    }
}

#[test]
fn shards_limits_and_single_pushes_agree() {
    let grid = tiny();
    assert_eq!(grid.cases().len(), 8);
    let whole = run_sweep(&grid, None, 2, |_| {}).expect("whole run");
    assert_eq!(whole.len(), 8);
    let a = run_sweep(&grid, Some((1, 3)), 1, |_| {}).expect("shard 1/3");
    let b = run_sweep(&grid, Some((2, 3)), 1, |_| {}).expect("shard 2/3");
    let c = run_sweep(&grid, Some((3, 3)), 1, |_| {}).expect("shard 3/3");
    assert_eq!((a.len(), b.len(), c.len()), (3, 3, 2));
    let merged = merge_records(vec![c, a, b]);
    let table = sweep_table(&whole).expect("table");
    assert_eq!(sweep_table(&merged).expect("merged table"), table);

    // The limit column: RecoveryLimit of the nominal robot at its defaults
    // (0.15 s at 0.9 m, 3.25 N·m, the simulator's wheel speed limit).
    let limit = RecoveryLimit::new(
        &RobotModel::pepper().unwrap(),
        &RecoveryLimitSettings::default(),
    )
    .unwrap();
    let reference = limit.table().unwrap();
    assert_eq!(table.rows.len(), 2);
    for row in &table.rows {
        let l = reference
            .iter()
            .find(|d| d.direction_deg == row.direction_deg)
            .expect("direction in RecoveryLimit's table");
        assert_eq!(row.limit_n_s, l.base_and_leg_n_s, "{}°", row.direction_deg);
        assert_eq!(row.limit_base_only_n_s, l.base_motion_n_s);
        assert!(
            row.default_over_limit.is_none(),
            "unified is not in the grid"
        );
    }

    // One case against the same push run alone, and the table's cells
    // against the records.
    let record = whole
        .iter()
        .find(|r| r.case.contains("090deg_13.50Ns_balanced_only"))
        .expect("the 90°, 13.5 N s balanced_only case");
    let alone = run_push(&PushRun::new(
        13.5 / 0.15,
        0.15,
        90.0,
        0.0,
        Some(RecoveryStrategy::BalancedOnly),
    ))
    .unwrap();
    let from_record: PushSummary = record.get().unwrap();
    assert_eq!(from_record, alone);
    for row in &table.rows {
        for (strategy, cell) in &row.strategies {
            let outcomes: Vec<bool> = [6.0, 13.5]
                .iter()
                .map(|j| {
                    let id = format!("_{:03.0}deg_{:05.2}Ns_{strategy}", row.direction_deg, j);
                    let r = whole.iter().find(|r| r.case.ends_with(&id)).expect(&id);
                    r.get::<PushSummary>().unwrap().recovered
                })
                .collect();
            let expected = match outcomes.as_slice() {
                [true, true] => 13.5,
                [true, false] => 6.0,
                _ => 0.0,
            };
            assert_eq!(
                cell.largest_n_s, expected,
                "{strategy} {}°",
                row.direction_deg
            );
            assert_eq!(cell.recovered, outcomes.iter().filter(|&&o| o).count());
            // the IK failures of the cell are those of its pushes' summaries
            let ik: u64 = whole
                .iter()
                .filter(|r| {
                    r.case.contains(&format!("_{:03.0}deg_", row.direction_deg))
                        && r.case.ends_with(&format!("Ns_{strategy}"))
                })
                .map(|r| r.get::<PushSummary>().unwrap().leg_ik_failures)
                .sum();
            assert_eq!(
                cell.leg_ik_failures, ik,
                "{strategy} {}°",
                row.direction_deg
            );
        }
    }
    let listed: u64 = table.leg_ik_failures.iter().map(|f| f.cycles).sum();
    let total: u64 = table
        .rows
        .iter()
        .flat_map(|r| r.strategies.values())
        .map(|c| c.leg_ik_failures)
        .sum();
    assert_eq!(listed, total);
    assert!(table.markdown().contains("| IK failures |"));
}
