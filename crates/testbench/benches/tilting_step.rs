//! Criterion benchmark of the whole `Controller::step` in tilting cycles,
//! every strategy with a search, one thread and two (issue 19, bounded
//! time): `cargo bench -p omnimpc-testbench --bench tilting_step`. Each
//! criterion sample replays the frames of the pushes of
//! `omnimpc_testbench::tilting_bench` into fresh controllers and counts the
//! time of the tilting steps only; the p99 and the largest `qp_time_us` over
//! all of them are printed at the end (and are what docs/supervisor.md
//! reports, from `cargo xtask bench --tilting`).

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use omnimpc_testbench::tilting_bench::{
    TiltingStep, cases, markdown, record_pushes, summarize, time_tilting_steps,
};

fn tilting_step(c: &mut Criterion) {
    let pushes = record_pushes().expect("recording the pushes");
    let mut group = c.benchmark_group("tilting_step");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    let mut rows = Vec::new();
    for case in cases() {
        let mut all: Vec<TiltingStep> = Vec::new();
        let name = format!(
            "{}/{}{}",
            case.strategy.name(),
            case.threads,
            if case.budgeted { "" } else { "/no-budget" }
        );
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                let mut counted = 0u64;
                while counted < iters {
                    let steps = time_tilting_steps(case, &pushes).expect("replay");
                    for s in &steps {
                        if counted < iters {
                            total += Duration::from_secs_f64(s.step_us * 1e-6);
                            counted += 1;
                        }
                    }
                    if steps.is_empty() {
                        break;
                    }
                    all.extend(steps);
                }
                total
            });
        });
        rows.push(summarize(case, &all));
    }
    group.finish();
    let budget = omnimpc_controller::Config::default()
        .supervisor
        .tilting_budget_us;
    println!("{}", markdown(&rows, budget));
}

criterion_group!(benches, tilting_step);
criterion_main!(benches);
