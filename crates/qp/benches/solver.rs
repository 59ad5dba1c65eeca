//! Warm-started solves of a closed-loop MPC-like QP sequence (the synthetic
//! balanced-mode problem of `tests/solver_mpc_like.rs`: n = 4N jerks, 9N
//! two-sided/one-sided rows, jerk bounds) at N = 16, 20, 30 (n = 64, 80, 120),
//! for both backends.
//!
//! Each benchmark iteration solves the next QP of a fixed 300-cycle sequence
//! (recorded once with the active-set solver), so the active-set solver is
//! warm-started from the previous cycle as in the controller. Besides
//! criterion's statistics, the binary prints per-solve percentiles of the
//! active-set solver (median, p99, max over 5 passes of the sequence) timed
//! one solve at a time.
//!
//! Run: `cargo bench -p omnimpc-qp --bench solver -- --measurement-time 3 --warm-up-time 1`

#[path = "../tests/solver_mpc_like.rs"]
#[allow(clippy::duplicate_mod)]
mod mpc_like;

use std::hint::black_box;
use std::time::Instant;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use omnimpc_qp::{ActiveSetSolver, ClarabelSolver, DenseQp, QpSolver};

const CYCLES: usize = 300;

fn sequence(steps: usize) -> (DenseQp, Vec<mpc_like::CycleData>) {
    match mpc_like::closed_loop(steps, CYCLES) {
        Ok(s) => s,
        Err(e) => panic!("benchmark sequence N = {steps} failed: {e}"),
    }
}

fn percentiles(steps: usize, qp: &mut DenseQp, data: &[mpc_like::CycleData]) {
    let mut solver = ActiveSetSolver::default();
    if let Err(e) = solver.prepare(qp) {
        panic!("prepare: {e}");
    }
    let mut times = Vec::with_capacity(5 * data.len());
    let mut iterations = Vec::with_capacity(5 * data.len());
    let mut active = 0usize;
    for _ in 0..5 {
        for cycle in data {
            mpc_like::load(qp, cycle);
            let start = Instant::now();
            let r = solver.solve(black_box(qp));
            times.push(start.elapsed().as_secs_f64() * 1e6);
            match r {
                Ok(info) => iterations.push(info.iterations),
                Err(e) => panic!("solve: {e}"),
            }
            active = active.max(solver.active_set_size());
        }
    }
    times.sort_by(f64::total_cmp);
    iterations.sort_unstable();
    let pick = |v: &[f64], q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    println!(
        "active-set N = {steps} (n = {}, m = {}): per solve median {:.1} us, p99 {:.1} us, max {:.1} us; \
         iterations median {}, max {}; largest working set {active}",
        qp.n(),
        qp.m(),
        pick(&times, 0.5),
        pick(&times, 0.99),
        pick(&times, 1.0),
        iterations[iterations.len() / 2],
        iterations[iterations.len() - 1],
    );
}

fn bench(c: &mut Criterion) {
    for steps in [16usize, 20, 30] {
        let (mut qp, data) = sequence(steps);
        percentiles(steps, &mut qp, &data);
        let n = qp.n();
        let mut group = c.benchmark_group("warm_solve");
        let mut active = ActiveSetSolver::default();
        if let Err(e) = active.prepare(&qp) {
            panic!("prepare: {e}");
        }
        let mut k = 0usize;
        group.bench_function(BenchmarkId::new("active-set", n), |b| {
            b.iter(|| {
                mpc_like::load(&mut qp, &data[k % CYCLES]);
                k += 1;
                black_box(active.solve(black_box(&qp)).is_ok())
            })
        });
        group.sample_size(10);
        let mut clarabel = ClarabelSolver::default();
        if let Err(e) = clarabel.prepare(&qp) {
            panic!("prepare: {e}");
        }
        let mut k = 0usize;
        group.bench_function(BenchmarkId::new("clarabel", n), |b| {
            b.iter(|| {
                mpc_like::load(&mut qp, &data[k % CYCLES]);
                k += 1;
                black_box(clarabel.solve(black_box(&qp)).is_ok())
            })
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
