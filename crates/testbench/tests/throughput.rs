//! The timed closed loop (`throughput`) runs the same loop as the course
//! runner: the same summary, every cycle, and factors that are the simulated
//! time over the measured times.

use omnimpc_controller::{Config, Course};
use omnimpc_sim::SimSettings;
use omnimpc_testbench::closed_loop::{CourseRun, run_course};
use omnimpc_testbench::throughput::{closed_loop_bench, closed_loop_realtime_factor};

#[test]
fn the_timed_loop_is_the_course_runners_loop() {
    let run = CourseRun {
        config: Config::default(),
        sim: SimSettings::default(),
        course: Course {
            duration_s: 3.0,
            ..Course::standard()
        },
    };
    let timed = closed_loop_realtime_factor(&run).expect("timed run");
    let plain = run_course(&run, None).expect("plain run");
    assert_eq!(timed.summary, plain);
    assert_eq!(timed.cycles, 300);
    assert_eq!(timed.simulated_s, 3.0);
    assert!(timed.loop_wall_s > 0.0 && timed.setup_s > 0.0);
    let expected = timed.simulated_s / timed.loop_wall_s;
    assert!((timed.realtime_factor - expected).abs() <= 1e-12 * expected);
    // Linux has the thread clock; the loop's CPU time cannot exceed its wall time
    let cpu_s = timed.loop_cpu_s.expect("thread CPU clock");
    assert!(cpu_s > 0.0 && cpu_s <= timed.loop_wall_s * 1.001 + 1e-3);
    let cpu = timed.cpu_realtime_factor.expect("CPU factor");
    assert!((cpu - timed.simulated_s / cpu_s).abs() <= 1e-12 * cpu);

    let bench = closed_loop_bench(&run, 3).expect("bench");
    assert_eq!(bench.runs.len(), 3);
    let mut factors: Vec<f64> = bench.runs.iter().map(|r| r.realtime_factor).collect();
    factors.sort_by(f64::total_cmp);
    assert_eq!(bench.median_realtime_factor, factors[1]);
    for r in &bench.runs {
        assert_eq!(r.summary, plain, "every run is the same deterministic run");
    }
}
