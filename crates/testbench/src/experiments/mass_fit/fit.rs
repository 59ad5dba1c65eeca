//! Annex B's fit for one, two or three point masses.
//!
//! With `M` the total mass, `p_j` the masses' horizontal positions (`p_0 =
//! b` the base mass; the others from the forward kinematics of the true
//! joints through the model's URDF), `w_j = m_j / M` and a constant CoP
//! offset `r0` in the base frame (what a CoM the URDF misplaces leaves), the
//! CoP on flat ground is
//!
//! ```text
//! d - b = sum_{j>=1} w_j (p_j - b) - sum_j (w_j h_j) p_j''/g + R(yaw) r0
//! ```
//!
//! linear in `theta = (w_1..w_{n-1}, w_0 h_0 .. w_{n-1} h_{n-1}, r0)` with
//! `w_0 = 1 - sum_{j>=1} w_j`: ordinary least squares over the x and y rows
//! of every sample (`2n + 1` unknowns), then `h_j = theta / w_j`. The one-mass
//! model rigid with the base (`mass_model = "one"`) is the case `n = 1`: `d -
//! b = R r0 - h b''/g`.

use omnimpc_model::{LegKinematics, MassModel, RobotModel, RobotSettings, SupportSettings};
use serde::{Deserialize, Serialize};

use crate::experiments::ExpError;

const G: f64 = 9.81;

/// A candidate reduced model: the number of masses and where the URDF is split.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Split {
    /// The whole robot rigid with the base (`mass_model = "one"`).
    One,
    /// Base (below the knee) and upper body (the default).
    Two,
    /// Base, hip + thigh, torso (`RobotSettings::pepper_three_masses`).
    Three,
    /// Base with the hip and thigh, and the torso (split at the hip): a fit
    /// only, no controller model (the controller's base mass is rigid with
    /// the wheels).
    TwoAtHip,
}

impl Split {
    /// The candidates, fewest masses first; the fit-only split last.
    pub const ALL: [Split; 4] = [Split::One, Split::Two, Split::Three, Split::TwoAtHip];

    /// Number of point masses.
    pub fn masses(self) -> usize {
        match self {
            Split::One => 1,
            Split::Two | Split::TwoAtHip => 2,
            Split::Three => 3,
        }
    }

    /// Whether the controller runs this split (`Controller::with_model`).
    pub fn controller_model(self) -> bool {
        self != Split::TwoAtHip
    }

    /// Short label in the figure.
    pub fn label(self) -> &'static str {
        match self {
            Split::One => "1m",
            Split::Two => "2m knee",
            Split::Three => "3m",
            Split::TwoAtHip => "2m hip",
        }
    }

    /// Name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Split::One => "1 (robot)",
            Split::Two => "2 (base, upper body)",
            Split::Three => "3 (base, hip + thigh, torso)",
            Split::TwoAtHip => "2 (base + hip + thigh, torso; fit only)",
        }
    }

    /// The model's settings that give this split (of its groups for the
    /// fit-only split).
    pub fn settings(self) -> RobotSettings {
        match self {
            Split::One => RobotSettings {
                mass_model: MassModel::One,
                ..RobotSettings::default()
            },
            Split::Two => RobotSettings::default(),
            Split::Three | Split::TwoAtHip => RobotSettings::pepper_three_masses(),
        }
    }

    /// The model of the built-in URDF with this split.
    pub fn urdf_model(self) -> Result<RobotModel, ExpError> {
        Ok(RobotModel::new(
            &self.settings(),
            &SupportSettings::default(),
        )?)
    }
}

/// One recorded motion of a plant: per control cycle, ground frame.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Motion {
    /// Control period, s.
    pub dt: f64,
    /// Base yaw, rad.
    pub yaw: Vec<f64>,
    /// Position of the base frame's origin, m.
    pub base: Vec<[f64; 2]>,
    /// True leg joint angles, rad.
    pub joints: Vec<[f64; 3]>,
    /// True CoP from the contact forces, m (NaN without support).
    pub cop: Vec<[f64; 2]>,
    /// Whether all three wheels touch.
    pub three_wheels: Vec<bool>,
}

/// One sample: the x and y rows of the least-squares problem.
#[derive(Clone, Debug)]
pub struct Sample {
    yaw: f64,
    /// The masses' positions, base first, m.
    p: Vec<[f64; 2]>,
    /// Their accelerations (central differences), m/s².
    a: Vec<[f64; 2]>,
    cop: [f64; 2],
}

fn rotate(v: [f64; 2], yaw: f64) -> [f64; 2] {
    let (s, c) = yaw.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// The masses' positions of `split` (model `leg`) over `m`: `[cycle][mass]`.
fn positions(m: &Motion, split: Split, leg: &LegKinematics) -> Vec<Vec<[f64; 2]>> {
    let n = split.masses();
    let mut coms = vec![[0.0; 3]; leg.group_masses_kg().len()];
    let base = leg.base_com();
    let kg = leg.group_masses_kg();
    (0..m.base.len())
        .map(|k| {
            leg.group_coms(&m.joints[k], &mut coms);
            if split == Split::TwoAtHip {
                // The base and the hip + thigh lumped (URDF masses), the torso.
                let (a, b) = (kg[0], kg[1]);
                coms[0] = std::array::from_fn(|i| (a * base[i] + b * coms[1][i]) / (a + b));
                coms[1] = coms[2];
            } else {
                coms[0] = base;
            }
            (0..n)
                .map(|j| {
                    let g = coms[j];
                    let r = rotate([g[0], g[1]], m.yaw[k]);
                    [m.base[k][0] + r[0], m.base[k][1] + r[1]]
                })
                .collect()
        })
        .collect()
}

/// The samples of `m` for `split` (`leg`: the URDF model's kinematics of
/// that split); cycles next to one with a wheel off the ground or without a
/// CoP are dropped.
pub fn samples(m: &Motion, split: Split, leg: &LegKinematics) -> Vec<Sample> {
    let p = positions(m, split, leg);
    let dt2 = m.dt * m.dt;
    let mut out = Vec::new();
    for k in 1..p.len().saturating_sub(1) {
        if !(m.three_wheels[k - 1] && m.three_wheels[k] && m.three_wheels[k + 1]) {
            continue;
        }
        if !(m.cop[k][0].is_finite() && m.cop[k][1].is_finite()) {
            continue;
        }
        let a = (0..p[k].len())
            .map(|j| {
                let d = |i: usize| (p[k + 1][j][i] - 2.0 * p[k][j][i] + p[k - 1][j][i]) / dt2;
                [d(0), d(1)]
            })
            .collect();
        out.push(Sample {
            yaw: m.yaw[k],
            p: p[k].clone(),
            a,
            cop: m.cop[k],
        });
    }
    out
}

/// Ordinary least squares `min |A x - y|` through the normal equations
/// (Gaussian elimination with partial pivoting); `None` if singular.
pub fn least_squares(rows: &[Vec<f64>], y: &[f64]) -> Option<Vec<f64>> {
    let n = rows.first()?.len();
    let mut a = vec![vec![0.0; n + 1]; n];
    for (row, &yi) in rows.iter().zip(y) {
        for i in 0..n {
            for j in 0..n {
                a[i][j] += row[i] * row[j];
            }
            a[i][n] += row[i] * yi;
        }
    }
    for col in 0..n {
        let pivot = (col..n).max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))?;
        if a[pivot][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, pivot);
        for r in 0..n {
            if r != col {
                let factor = a[r][col] / a[col][col];
                for k in col..=n {
                    a[r][k] -= factor * a[col][k];
                }
            }
        }
    }
    Some((0..n).map(|i| a[i][n] / a[i][i]).collect())
}

/// A reduced model's CoP predictor: shares, heights and offset.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Fit {
    /// The candidate.
    pub split: Split,
    /// `m_j / M`, base first.
    pub shares: Vec<f64>,
    /// `h_j`, m, base first.
    pub heights: Vec<f64>,
    /// Constant CoP offset in the base frame, m.
    pub offset_m: [f64; 2],
}

impl Fit {
    /// The values of the built-in URDF for `split` (no offset but the one
    /// mass's, which sits at the robot's CoM, off the base mass).
    pub fn urdf(split: Split) -> Result<Self, ExpError> {
        let model = split.urdf_model()?;
        let total = model.reduced.total_mass_kg();
        let masses = &model.reduced.masses;
        let offset_m = if split == Split::One {
            let (r, b) = (masses[0].reference_position_m, model.leg.base_com());
            [r[0] - b[0], r[1] - b[1]]
        } else {
            [0.0; 2]
        };
        Ok(Self {
            split,
            shares: masses.iter().map(|m| m.mass_kg / total).collect(),
            heights: masses.iter().map(|m| m.height_m).collect(),
            offset_m,
        })
    }

    /// Whether every share and height is positive (a model of point masses).
    pub fn physical(&self) -> bool {
        self.shares.iter().chain(&self.heights).all(|&v| v > 0.0)
    }

    /// The model's CoP at sample `s`.
    pub fn predict(&self, s: &Sample) -> [f64; 2] {
        let b = s.p[0];
        let r = rotate(self.offset_m, s.yaw);
        let mut d = [b[0] + r[0], b[1] + r[1]];
        for (j, (p, a)) in s.p.iter().zip(&s.a).enumerate() {
            let (w, h) = (self.shares[j], self.heights[j]);
            for i in 0..2 {
                if j > 0 {
                    d[i] += w * (p[i] - b[i]);
                }
                d[i] -= w * h * a[i] / G;
            }
        }
        d
    }

    /// RMS distance between the model's and the true CoP over `samples`, m
    /// (NaN for none).
    pub fn rms(&self, samples: &[Sample]) -> f64 {
        if samples.is_empty() {
            return f64::NAN;
        }
        let sq: f64 = samples
            .iter()
            .map(|s| {
                let d = self.predict(s);
                (d[0] - s.cop[0]).powi(2) + (d[1] - s.cop[1]).powi(2)
            })
            .sum();
        (sq / samples.len() as f64).sqrt()
    }
}

/// The least-squares fit of `split` on `train` (samples of that split).
pub fn fit(split: Split, train: &[Sample]) -> Result<Fit, ExpError> {
    let n = split.masses();
    let (mut rows, mut y) = (Vec::new(), Vec::new());
    for s in train {
        let (sn, co) = s.yaw.sin_cos();
        for i in 0..2 {
            let mut row = Vec::with_capacity(2 * n + 1);
            row.extend(s.p[1..].iter().map(|p| p[i] - s.p[0][i]));
            row.extend(s.a.iter().map(|a| -a[i] / G));
            row.extend(if i == 0 { [co, -sn] } else { [sn, co] });
            rows.push(row);
            y.push(s.cop[i] - s.p[0][i]);
        }
    }
    let th = least_squares(&rows, &y)
        .ok_or_else(|| format!("{} fit: singular normal equations", split.name()))?;
    let upper: f64 = th[..n - 1].iter().sum();
    let mut shares = vec![1.0 - upper];
    shares.extend_from_slice(&th[..n - 1]);
    let heights = shares
        .iter()
        .zip(&th[n - 1..2 * n - 1])
        .map(|(w, wh)| wh / w)
        .collect();
    Ok(Fit {
        split,
        shares,
        heights,
        offset_m: [th[2 * n - 1], th[2 * n]],
    })
}

/// The parsimony rule: the model with the fewest masses whose held-out CoP
/// RMS is within this fraction of the best candidate's.
pub const PARSIMONY: f64 = 0.10;

/// The candidate [`PARSIMONY`] chooses from `(split, held-out RMS)`, fewest
/// masses first, among the controller's models
/// ([`Split::controller_model`]); `None` if no error is finite.
pub fn choose(errors: &[(Split, f64)]) -> Option<Split> {
    let mut sorted: Vec<_> = errors
        .iter()
        .copied()
        .filter(|e| e.0.controller_model())
        .collect();
    let best = sorted
        .iter()
        .map(|e| e.1)
        .filter(|e| e.is_finite())
        .fold(f64::INFINITY, f64::min);
    sorted.sort_by_key(|e| e.0.masses());
    sorted
        .into_iter()
        .find(|e| e.1.is_finite() && e.1 <= best * (1.0 + PARSIMONY))
        .map(|e| e.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_squares_recovers_an_exact_linear_model() {
        let theta = [0.43, 0.05, 0.34];
        let mut rows = Vec::new();
        let mut y = Vec::new();
        for k in 0..50 {
            let x = k as f64;
            let row = vec![(0.3 * x).sin(), (0.7 * x).cos(), 0.01 * x];
            y.push(row.iter().zip(theta).map(|(a, t)| a * t).sum());
            rows.push(row);
        }
        let fit = least_squares(&rows, &y).expect("regular");
        for (a, b) in fit.iter().zip(theta) {
            assert!((a - b).abs() < 1e-10, "{a} vs {b}");
        }
    }

    #[test]
    fn singular_problems_are_reported() {
        let rows = vec![vec![1.0, 2.0], vec![2.0, 4.0]];
        assert!(least_squares(&rows, &[1.0, 2.0]).is_none());
    }

    /// A synthetic motion of the three-mass URDF model whose CoP is the
    /// model's own with known shares, heights and offset: the fit returns
    /// them.
    #[test]
    fn the_three_mass_fit_recovers_known_parameters() {
        let split = Split::Three;
        let model = split.urdf_model().unwrap();
        let truth = Fit {
            split,
            shares: vec![0.5, 0.15, 0.35],
            heights: vec![0.1, 0.55, 0.9],
            offset_m: [0.012, -0.004],
        };
        let mut m = Motion {
            dt: 0.01,
            ..Motion::default()
        };
        for k in 0..600 {
            let t = k as f64 * 0.01;
            m.yaw.push(0.4 * t);
            m.base
                .push([0.3 * t + 0.05 * (2.0 * t).sin(), 0.1 * (1.3 * t).sin()]);
            m.joints.push([
                0.08 * (1.7 * t).sin(),
                0.1 * (0.9 * t).sin(),
                0.06 * (2.3 * t).cos(),
            ]);
            m.three_wheels.push(true);
            m.cop.push([0.0; 2]);
        }
        // The CoP of each sample from the true parameters.
        let s = samples(&m, split, &model.leg);
        for (k, sample) in (1..).zip(&s) {
            m.cop[k] = truth.predict(sample);
        }
        let s = samples(&m, split, &model.leg);
        let fitted = fit(split, &s).unwrap();
        for (a, b) in fitted.shares.iter().zip(&truth.shares) {
            assert!((a - b).abs() < 1e-6, "{fitted:?}");
        }
        for (a, b) in fitted.heights.iter().zip(&truth.heights) {
            assert!((a - b).abs() < 1e-5, "{fitted:?}");
        }
        for (a, b) in fitted.offset_m.iter().zip(&truth.offset_m) {
            assert!((a - b).abs() < 1e-7, "{fitted:?}");
        }
        assert!(fitted.rms(&s) < 1e-8);
    }

    #[test]
    fn the_urdf_values_are_the_models_partition() {
        let two = Fit::urdf(Split::Two).unwrap();
        assert!((two.shares[1] - 12.339 / 28.681).abs() < 1e-3, "{two:?}");
        assert!((two.heights[0] - 0.1256).abs() < 1e-3, "{two:?}");
        let three = Fit::urdf(Split::Three).unwrap();
        assert!((three.shares[2] - 8.856 / 28.681).abs() < 1e-3, "{three:?}");
        assert!((three.heights[1] - 0.5393).abs() < 1e-3, "{three:?}");
        let one = Fit::urdf(Split::One).unwrap();
        assert!((one.heights[0] - 0.4145).abs() < 1e-3, "{one:?}");
    }

    #[test]
    fn the_rule_takes_the_fewest_masses_within_the_margin() {
        use Split::*;
        assert_eq!(choose(&[(One, 1.5), (Two, 0.60), (Three, 0.58)]), Some(Two));
        assert_eq!(
            choose(&[(One, 1.5), (Two, 0.70), (Three, 0.58)]),
            Some(Three)
        );
        assert_eq!(choose(&[(Three, 0.58), (One, 0.6), (Two, 0.59)]), Some(One));
        assert_eq!(choose(&[(One, f64::NAN)]), None);
        // The fit-only split is never chosen.
        assert_eq!(choose(&[(TwoAtHip, 0.1), (Two, 0.6)]), Some(Two));
    }
}
