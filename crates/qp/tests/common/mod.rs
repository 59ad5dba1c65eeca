//! Random instances shared by the solver tests (each test crate uses a part of it).

#![allow(dead_code)]

use faer::Mat;
use omnimpc_qp::{ActiveSetSettings, ActiveSetSolver};

/// splitmix64: a small deterministic generator for the instance data.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    pub fn sym(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn below(&mut self, k: usize) -> usize {
        (self.next() % k as u64) as usize
    }
}

/// A random symmetric positive definite `n x n` matrix `A'A + shift I`
/// (`A` uniform in [-1, 1), drawn column after column from `rng`).
pub fn random_spd(rng: &mut Rng, n: usize, shift: f64) -> Mat<f64> {
    let a = Mat::from_fn(n, n, |_, _| rng.sym());
    Mat::from_fn(n, n, |i, j| {
        let v: f64 = (0..n).map(|k| a[(k, i)] * a[(k, j)]).sum();
        v + if i == j { shift } else { 0.0 }
    })
}

/// The default active-set solver with the slack elimination on or off.
pub fn slack_solver(eliminate_slacks: bool) -> ActiveSetSolver {
    ActiveSetSolver::new(ActiveSetSettings {
        eliminate_slacks,
        ..ActiveSetSettings::default()
    })
    .unwrap()
}

/// `max_i |a_i - b_i|` over the common length.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |w, (x, y)| w.max((x - y).abs()))
}
