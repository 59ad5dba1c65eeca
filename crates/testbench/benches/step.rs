//! Criterion benchmark of the whole `Controller::step` over recorded runs
//! (issue 21): the standard course on flat ground and on a 5° slope, and
//! the tilting pushes, recorded once (`omnimpc_testbench::step_bench`).
//! Each benchmark is one run and one kind of cycle (balanced, replan,
//! tilting); each criterion sample replays the run into a fresh
//! controller and counts the time of the steps of that kind only. The
//! median, p99 and max per kind over all samples are printed at the end.
//!
//! Run: `cargo bench -p omnimpc-testbench --bench step`

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use omnimpc_testbench::step_bench::{
    StepMode, TimedStep, markdown_kind_rows, record_runs, time_steps,
};

fn step(c: &mut Criterion) {
    let runs = record_runs().expect("recording the runs");
    let mut group = c.benchmark_group("step");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    let mut all: Vec<(String, Vec<TimedStep>)> = Vec::new();
    for run in &runs {
        let first = time_steps(run).expect("replay");
        for mode in StepMode::ALL {
            if !first.iter().any(|s| s.mode == mode) || mode == StepMode::Other {
                continue;
            }
            let mut kept = Vec::new();
            group.bench_function(format!("{}/{}", run.name, mode.name()), |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    let mut counted = 0u64;
                    while counted < iters {
                        let steps = time_steps(run).expect("replay");
                        for s in steps.iter().filter(|s| s.mode == mode) {
                            if counted < iters {
                                total += Duration::from_secs_f64(s.step_us * 1e-6);
                                counted += 1;
                            }
                        }
                        kept.extend(steps.into_iter().filter(|s| s.mode == mode));
                    }
                    total
                });
            });
            all.push((run.name.clone(), kept));
        }
    }
    group.finish();
    println!("| run | mode | steps | median µs | p99 µs | max µs |");
    println!("|---|---|---:|---:|---:|---:|");
    for (name, steps) in &all {
        print!("{}", markdown_kind_rows(name, steps));
    }
}

criterion_group!(benches, step);
criterion_main!(benches);
