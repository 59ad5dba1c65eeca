//! `Observer::update` allocates nothing after construction (counting global allocator).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::Ordering;

use common::{PERIOD_NS, frame, pepper, wheel_speeds};
use omnimpc_model::BaseTwist;
use omnimpc_observer::{AppliedCommand, Observer, ObserverSettings};

struct Counting;

thread_local! {
    static THREAD_ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// Count an allocation for the calling thread only: the test harness's own
/// threads must not make a measurement flaky.
fn count_one() {
    let _ = THREAD_ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

/// The calling thread's allocation count, read and reset like an atomic.
struct ThreadAllocations;

impl ThreadAllocations {
    fn load(&self, _: Ordering) -> usize {
        THREAD_ALLOCATIONS.with(std::cell::Cell::get)
    }
    #[allow(dead_code)]
    fn store(&self, value: usize, _: Ordering) {
        THREAD_ALLOCATIONS.with(|c| c.set(value));
    }
}

static ALLOCATIONS: ThreadAllocations = ThreadAllocations;

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `alloc` above with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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

    // The counter is live: an allocation in the window would be seen.
    let probe = ALLOCATIONS.load(Ordering::SeqCst);
    drop(std::hint::black_box(Box::new(1u64)));
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > probe);

    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut accepted = 0usize;
    let mut rejected = 0usize;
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
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(
        after - before,
        0,
        "update allocated {} times",
        after - before
    );
    assert_eq!((accepted, rejected), (600, 2));
}
