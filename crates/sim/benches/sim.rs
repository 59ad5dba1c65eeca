//! Cost of simulating Pepper: one simulated second (100 control cycles of
//! 10 ms, 1 ms physics steps). Real-time factor = 1 s / measured time.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use omnimpc_hw_interface::CommandFrame;
use omnimpc_sim::scenario::pepper_wheel_speeds_rad_s;
use omnimpc_sim::{PepperSim, SimSettings};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

fn one_second(c: &mut Criterion, name: &str, settings: SimSettings, wheels: [f64; 3]) {
    let command = CommandFrame {
        wheel_speed_targets_rad_s: wheels,
        ..CommandFrame::default()
    };
    c.bench_function(name, |b| {
        b.iter_batched(
            || PepperSim::from_urdf_file(URDF, settings.clone()).expect("URDF loads"),
            |mut sim| {
                for _ in 0..100 {
                    sim.step(black_box(&command)).expect("sim steps");
                }
                sim
            },
            criterion::BatchSize::LargeInput,
        )
    });
}

fn benches(c: &mut Criterion) {
    one_second(c, "stand_1s_step1ms", SimSettings::default(), [0.0; 3]);
    one_second(
        c,
        "drive_0.3m_s_1s_step1ms",
        SimSettings::default(),
        pepper_wheel_speeds_rad_s(0.3, 0.0, 0.0),
    );
    one_second(
        c,
        "stand_1s_step2ms",
        SimSettings {
            physics_step_ns: 2_000_000,
            ..SimSettings::default()
        },
        [0.0; 3],
    );
}

criterion_group! {
    name = sim;
    config = Criterion::default().sample_size(10);
    targets = benches
}
criterion_main!(sim);
