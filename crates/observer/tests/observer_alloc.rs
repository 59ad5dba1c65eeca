//! `Observer::update` allocates nothing after construction (counting global allocator).

mod common;

use common::{PERIOD_NS, frame, pepper, wheel_speeds};
use omnimpc_alloc_counter::count_allocations;
use omnimpc_model::BaseTwist;
use omnimpc_observer::{AppliedCommand, Observer, ObserverSettings};

omnimpc_alloc_counter::install!();

#[test]
fn update_allocates_nothing() {
    let model = pepper();
    let settings = ObserverSettings {
        sensor_latency_s: 0.02,
        ..ObserverSettings::default()
    };
    let mut observer = Observer::new(&model, settings).unwrap();
    let twist = BaseTwist {
        vx_m_s: 0.2,
        vy_m_s: 0.1,
        wz_rad_s: 0.3,
    };
    let applied = AppliedCommand {
        base_jerk_m_s3: [0.2, -0.1],
        upper_body_jerk_m_s3: [0.1, 0.3],
        base_twist: twist,
    };
    // Build every frame first (the test's own allocations), including bad ones,
    // a gap and a stale timestamp, so that every branch of `update` runs.
    let mut frames = Vec::new();
    for k in 0..600u64 {
        let phase = k as f64 * 0.05;
        let mut f = frame(
            k,
            wheel_speeds(&model, twist),
            [0.05 * phase.sin(), -0.1, 0.02 * phase.cos()],
            [0.3 * phase.sin(), 0.2, 9.8],
            [0.1 * phase.cos(), 0.3 * phase.sin(), 0.3],
        );
        match k % 97 {
            10 => f.wheel_speeds_rad_s[0] = f64::NAN,
            20 => f.leg_joint_positions_rad[1] = f64::INFINITY,
            30 => f.imu_accelerometer_m_s2[2] = f64::NAN,
            40 => f.imu_gyroscope_rad_s[0] = 1e9,
            _ => {}
        }
        if k >= 300 {
            f.timestamp_ns += 50 * PERIOD_NS; // one gap at k = 300
        }
        frames.push(f);
    }
    let mut stale = frames[5];
    stale.timestamp_ns = 0;
    let mut bad_command = applied;
    bad_command.base_jerk_m_s3[0] = f64::NAN;

    // (`count_allocations` checks that the counter is live: a probe
    // allocation must be seen, so the test cannot pass vacuously.)
    let mut accepted = 0usize;
    let mut rejected = 0usize;
    let ((), allocations) = count_allocations(|| {
        for (k, f) in frames.iter().enumerate() {
            match observer.update(f, &applied) {
                Ok(s) => accepted += usize::from(s.base.position_m[0].is_finite()),
                Err(_) => rejected += 1,
            }
            if k == 100 {
                rejected += usize::from(observer.update(&stale, &applied).is_err());
                rejected += usize::from(observer.update(f, &bad_command).is_err());
            }
        }
    });
    assert_eq!(allocations, 0, "update allocated {allocations} times");
    assert_eq!((accepted, rejected), (600, 2));
}
