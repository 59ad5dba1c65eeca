//! The rows' right-hand sides: one recipe per row (a linear function of the
//! cycle's free responses, built with `C`) and their evaluation each cycle.

use super::{MpcProblem, Quantity, Row};

/// A row's right-hand side as `constant - sum_t weight[t] * f[index[t]]`
/// over the free responses `f` of the cycle ([`MpcProblem::free_all`]:
/// positions, velocities, accelerations of the masses as in `free`, then the
/// CoP's free response per axis, the planned yaw rates and the tilt angle's
/// free response), at most four terms (unused ones have weight 0 at index
/// 0). Built with `C`, since the weights carry the rows' rotated directions.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct BoundRecipe {
    constant: f64,
    index: [u32; 4],
    weight: [f64; 4],
}

impl BoundRecipe {
    /// The weights for a new rotated direction `n`: weight `i` becomes
    /// `factors[i] n[i % 2]` where `factors[i]` (of [`direction_factors`])
    /// is nonzero, the others stay. Bit for bit the weights of
    /// [`MpcProblem::bound_recipe`] (a factor of 1 or -1 is exact).
    pub(super) fn turn(&mut self, factors: [f64; 4], n: [f64; 2]) {
        // (a select, not a branch: it vectorizes)
        let turned = [
            factors[0] * n[0],
            factors[1] * n[1],
            factors[2] * n[0],
            factors[3] * n[1],
        ];
        for ((w, &f), t) in self.weight.iter_mut().zip(&factors).zip(turned) {
            *w = if f != 0.0 { t } else { *w };
        }
    }
}

/// Per weight of row `r`'s [`BoundRecipe`], its factor on the rotated
/// direction's component `i % 2` (0: a weight that does not turn).
pub(super) fn direction_factors(r: Row) -> [f64; 4] {
    let s = |sign: usize| if sign == 0 { 1.0 } else { -1.0 };
    match r {
        Row::Cop(..) | Row::EdgeCop(..) => [1.0, 1.0, -1.0, -1.0],
        Row::Velocity(..) | Row::Acceleration(..) => [1.0, 1.0, 0.0, 0.0],
        Row::Wheel(_, sign, _) => [s(sign), s(sign), 0.0, 0.0],
        Row::Body(_, _, sign, _) => [s(sign), s(sign), -s(sign), -s(sign)],
        Row::TiltNonNegative(_) | Row::TiltTerminal | Row::Traction(..) => [0.0; 4],
    }
}

/// `upper[r] = constant - ((w0 f[i0] + w1 f[i1]) + (w2 f[i2] + w3 f[i3]))`
/// for each row's recipe: with AVX2 (detected at run time) the four terms
/// of a row are gathered, multiplied and summed in that order in vector
/// registers (the same operations, so the same bits as the plain loop).
fn evaluate_recipes(upper: &mut [f64], recipes: &[BoundRecipe], f: &[f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && !f.is_empty() {
        // SAFETY: AVX2 is present (checked on the line above).
        unsafe { evaluate_recipes_avx2(upper, recipes, f) };
        return;
    }
    evaluate_recipes_plain(upper, recipes, f);
}

/// [`evaluate_recipes`] without vector instructions.
fn evaluate_recipes_plain(upper: &mut [f64], recipes: &[BoundRecipe], f: &[f64]) {
    for (u, recipe) in upper.iter_mut().zip(recipes) {
        let [i0, i1, i2, i3] = recipe.index.map(|i| i as usize);
        let w = recipe.weight;
        *u = recipe.constant - ((w[0] * f[i0] + w[1] * f[i1]) + (w[2] * f[i2] + w[3] * f[i3]));
    }
}

/// [`evaluate_recipes`] with AVX2 gathers; `f` not empty. An index beyond
/// `f` (never made: the recipes index [`MpcProblem::free_all`]) is clamped
/// to its last entry, so no read leaves `f`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn evaluate_recipes_avx2(upper: &mut [f64], recipes: &[BoundRecipe], f: &[f64]) {
    use std::arch::x86_64::{
        __m128i, _mm_add_sd, _mm_cvtsd_f64, _mm_loadu_si128, _mm_min_epu32, _mm_set1_epi32,
        _mm_unpackhi_pd, _mm256_castpd256_pd128, _mm256_extractf128_pd, _mm256_i32gather_pd,
        _mm256_loadu_pd, _mm256_mul_pd,
    };
    let last = _mm_set1_epi32(i32::try_from(f.len() - 1).unwrap_or(i32::MAX));
    for (u, recipe) in upper.iter_mut().zip(recipes) {
        // SAFETY: `index` is four u32 and `weight` four f64 (unaligned
        // loads); the clamped indices are below `f.len()`, scale 8 bytes.
        let p = unsafe {
            let index = _mm_loadu_si128(recipe.index.as_ptr().cast::<__m128i>());
            let index = _mm_min_epu32(index, last);
            let values = _mm256_i32gather_pd::<8>(f.as_ptr(), index);
            _mm256_mul_pd(_mm256_loadu_pd(recipe.weight.as_ptr()), values)
        };
        let (lo, hi) = (_mm256_castpd256_pd128(p), _mm256_extractf128_pd::<1>(p));
        let sum = _mm_add_sd(
            _mm_add_sd(lo, _mm_unpackhi_pd(lo, lo)),
            _mm_add_sd(hi, _mm_unpackhi_pd(hi, hi)),
        );
        *u = recipe.constant - _mm_cvtsd_f64(sum);
    }
}

impl MpcProblem {
    /// The rows' right-hand sides from their recipes (`O(1)` per row).
    pub(super) fn update_bounds(&mut self) {
        let steps = self.steps;
        let (free, rest) = self.free_all.split_at_mut(self.free.len());
        let (cop, rest) = rest.split_at_mut(2 * steps);
        let (rate, angle) = rest.split_at_mut(steps);
        free.copy_from_slice(&self.free);
        cop.copy_from_slice(&self.cop_free);
        rate.copy_from_slice(&self.plan_rate);
        if let Some(t) = &self.tilt {
            angle.copy_from_slice(&t.angle_free);
        }
        evaluate_recipes(&mut self.qp.upper, &self.bound_recipes, &self.free_all);
    }

    /// The recipe of row `r` (rotated direction `n`): the terms of
    /// [`row_upper`](Self::row_upper) on the free responses, with the
    /// indices of [`free_all`](Self::free_all).
    pub(super) fn bound_recipe(&self, r: Row, n: [f64; 2]) -> BoundRecipe {
        let steps = self.steps;
        let fi = |q: Quantity, mass: usize, axis: usize, k: usize| {
            self.free_index(q, mass, axis, k) as u32
        };
        let cop = |axis: usize, k: usize| (self.free.len() + axis * steps + k) as u32;
        let rate = |k: usize| (self.free.len() + 2 * steps + k) as u32;
        let angle = |k: usize| (self.free.len() + 3 * steps + k) as u32;
        let pos = Quantity::Position;
        let (constant, index, weight) = match r {
            Row::Cop(e, k) => (
                self.edge_rows[e].1,
                [cop(0, k), cop(1, k), fi(pos, 0, 0, k), fi(pos, 0, 1, k)],
                [n[0], n[1], -n[0], -n[1]],
            ),
            Row::EdgeCop(sign, k) => (
                self.edge_cop_row(sign).1,
                [cop(0, k), cop(1, k), fi(pos, 0, 0, k), fi(pos, 0, 1, k)],
                [n[0], n[1], -n[0], -n[1]],
            ),
            Row::Velocity(_, k) | Row::Acceleration(_, k) => {
                let (q, limit) = match r {
                    Row::Velocity(..) => (Quantity::Velocity, self.velocity_apothem_m_s),
                    _ => (Quantity::Acceleration, self.acceleration_apothem_m_s2),
                };
                (
                    limit,
                    [fi(q, 0, 0, k), fi(q, 0, 1, k), 0, 0],
                    [n[0], n[1], 0.0, 0.0],
                )
            }
            Row::Wheel(w, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let row = self.wheel_rows[w];
                let r = self.base_mass_offset_m;
                let yaw = row[0] * r[1] - row[1] * r[0] + row[2];
                let vel = Quantity::Velocity;
                (
                    self.limits.wheel_speed_rad_s,
                    [fi(vel, 0, 0, k), fi(vel, 0, 1, k), rate(k), 0],
                    [s * n[0], s * n[1], s * yaw, 0.0],
                )
            }
            Row::Body(j, axis, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let limit = [self.limits.body_offset_x_m, self.limits.body_offset_y_m][axis];
                (
                    limit + s * self.reference_offsets_m[j][axis],
                    [
                        fi(pos, j, 0, k),
                        fi(pos, j, 1, k),
                        fi(pos, 0, 0, k),
                        fi(pos, 0, 1, k),
                    ],
                    [s * n[0], s * n[1], -s * n[0], -s * n[1]],
                )
            }
            Row::TiltNonNegative(k) => (0.0, [angle(k), 0, 0, 0], [-1.0, 0.0, 0.0, 0.0]),
            Row::TiltTerminal => (0.0, [angle(self.impact), 0, 0, 0], [1.0, 0.0, 0.0, 0.0]),
            // evaluated by `update_traction_bounds` (eight terms)
            Row::Traction(..) => (0.0, [0; 4], [0.0; 4]),
        };
        BoundRecipe {
            constant,
            index,
            weight,
        }
    }

    /// Right-hand side of row `r` (rotated direction `n`, see
    /// [`row_direction`](Self::row_direction)): its bound minus its free
    /// response. The reference for [`bound_recipe`](Self::bound_recipe)
    /// (a unit test compares them).
    #[cfg(test)]
    pub(super) fn row_upper(&self, r: Row, n: [f64; 2]) -> f64 {
        match r {
            Row::Cop(..) | Row::EdgeCop(..) => {
                let (bound, k) = match r {
                    Row::Cop(e, k) => (self.edge_rows[e].1, k),
                    Row::EdgeCop(sign, k) => (self.edge_cop_row(sign).1, k),
                    _ => (0.0, 0),
                };
                let mut free = 0.0;
                for a in 0..2 {
                    free += n[a]
                        * (self.cop_free[a * self.steps + k]
                            - self.free_of(Quantity::Position, 0, a, k));
                }
                bound - free
            }
            Row::Velocity(_, k) | Row::Acceleration(_, k) => {
                let (q, limit) = match r {
                    Row::Velocity(..) => (Quantity::Velocity, self.velocity_apothem_m_s),
                    _ => (Quantity::Acceleration, self.acceleration_apothem_m_s2),
                };
                limit - (0..2).map(|a| n[a] * self.free_of(q, 0, a, k)).sum::<f64>()
            }
            Row::Wheel(w, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let row = self.wheel_rows[w];
                let r = self.base_mass_offset_m;
                // wheel speed = K_xy . (v_b - wz z x r_b) + K_z wz
                let wz = self.plan_rate[k];
                let yaw_part = wz * (row[0] * r[1] - row[1] * r[0] + row[2]);
                let free: f64 = (0..2)
                    .map(|a| n[a] * self.free_of(Quantity::Velocity, 0, a, k))
                    .sum();
                self.limits.wheel_speed_rad_s - s * (free + yaw_part)
            }
            Row::Body(j, axis, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let limit = [self.limits.body_offset_x_m, self.limits.body_offset_y_m][axis];
                let free: f64 = (0..2)
                    .map(|a| {
                        n[a] * (self.free_of(Quantity::Position, j, a, k)
                            - self.free_of(Quantity::Position, 0, a, k))
                    })
                    .sum();
                limit + s * self.reference_offsets_m[j][axis] - s * free
            }
            Row::TiltNonNegative(k) => self.tilt.as_ref().map_or(0.0, |t| t.angle_free[k]),
            Row::TiltTerminal => self
                .tilt
                .as_ref()
                .map_or(0.0, |t| -t.angle_free[self.impact]),
            Row::Traction(..) => f64::NAN,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{BoundRecipe, evaluate_recipes, evaluate_recipes_plain};

    #[test]
    fn vector_recipes_give_the_bits_of_the_plain_loop() {
        let f: Vec<f64> = (0..97)
            .map(|i| (0.37 * i as f64).sin() * 1e3_f64.powf((i % 7) as f64 / 3.0 - 1.0))
            .collect();
        let recipes: Vec<BoundRecipe> = (0..300u32)
            .map(|r| BoundRecipe {
                constant: 0.1 * f64::from(r) - 3.0,
                index: [r % 97, (r * 7 + 3) % 97, (r * 13 + 5) % 97, (r * 31) % 97],
                weight: [
                    (0.11 * f64::from(r)).cos(),
                    -(0.07 * f64::from(r)).sin(),
                    if r % 3 == 0 {
                        0.0
                    } else {
                        1.0 / (1.0 + f64::from(r))
                    },
                    -1.5,
                ],
            })
            .collect();
        let (mut a, mut b) = (vec![0.0; 300], vec![0.0; 300]);
        evaluate_recipes(&mut a, &recipes, &f);
        evaluate_recipes_plain(&mut b, &recipes, &f);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
        // and the plain loop is the recipe's formula
        let r = recipes[17];
        let [i0, i1, i2, i3] = r.index.map(|i| i as usize);
        let w = r.weight;
        let expected = r.constant - ((w[0] * f[i0] + w[1] * f[i1]) + (w[2] * f[i2] + w[3] * f[i3]));
        assert_eq!(b[17].to_bits(), expected.to_bits());
    }
}
