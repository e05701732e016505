//! The Saltelli design for Sobol' sensitivity indices, as a pure function of (seed, keys,
//! replicate): N base rows of a 2k-dimensional Owen-scrambled Sobol' sequence (A = the first k
//! dimensions, B = the last k), expanded by tether-stats' `saltelli_layout` to N·(k+2) rows in
//! SALib's `calc_second_order=False` order — row j(k+2) is A_j, row j(k+2)+1+i is A_j with
//! column i from B_j, row j(k+2)+k+1 is B_j. A row's values are the keys' inverse CDFs at its
//! unit coordinates, so any distribution of `[sample]` can be used.
//!
//! Dimension d (0-based) of the base uses the Joe–Kuo direction numbers of dimension d and the
//! Owen scramble seeded by `key_seed("saltelli-A" or "saltelli-B", seed, key)`; at most 16
//! random keys (2k ≤ 32 dimensions). N should be a power of two (the Sobol' balance holds
//! there); the caller validates that.

use super::design::{key_seed, owen_scramble, sobol_bits, sobol_directions, Dist, SOBOL_MAX_DIMS};
use tether_stats::sensitivity::saltelli_layout;

/// Largest number of random keys of a Saltelli design (2k Sobol' dimensions).
pub const MAX_KEYS: usize = SOBOL_MAX_DIMS / 2;

/// Precomputed directions and scramble seeds of a Saltelli design over k random keys.
#[derive(Debug, Clone)]
pub struct Saltelli {
    /// Per base dimension (2k): directions and scramble seed.
    dims: Vec<([u32; 32], u32)>,
    keys: Vec<Dist>,
}

impl Saltelli {
    /// The design over `keys` (random keys only, in sorted key order); None if more than
    /// [`MAX_KEYS`] or none.
    pub fn new(seed: u64, keys: &[(String, Dist)]) -> Option<Saltelli> {
        let k = keys.len();
        if k == 0 || k > MAX_KEYS {
            return None;
        }
        let dims = (0..2 * k)
            .map(|d| {
                let (tag, key) = if d < k {
                    ("saltelli-A", &keys[d].0)
                } else {
                    ("saltelli-B", &keys[d - k].0)
                };
                (sobol_directions(d), key_seed(tag, seed, key))
            })
            .collect();
        Some(Saltelli {
            dims,
            keys: keys.iter().map(|(_, d)| d.clone()).collect(),
        })
    }

    /// Number of random keys k.
    pub fn k(&self) -> usize {
        self.keys.len()
    }

    /// Rows per base point (k + 2).
    pub fn rows_per_base(&self) -> u64 {
        self.keys.len() as u64 + 2
    }

    /// The unit coordinates of row `r` (0 ≤ r < N·(k+2)).
    pub fn unit_row(&self, r: u64) -> Vec<f64> {
        let k = self.k();
        let (j, pos) = (
            r / self.rows_per_base(),
            (r % self.rows_per_base()) as usize,
        );
        let base: Vec<f64> = self
            .dims
            .iter()
            .map(|(dirs, s)| {
                (f64::from(owen_scramble(sobol_bits(j as u32, dirs), *s)) + 0.5) / 4_294_967_296.0
            })
            .collect();
        // One base row gives k + 2 layout rows of k values each.
        match saltelli_layout(&base, 1, k) {
            Ok(rows) => rows[pos * k..(pos + 1) * k].to_vec(),
            Err(_) => vec![0.5; k],
        }
    }

    /// The values of row `r`: each key's inverse CDF at its coordinate.
    pub fn values(&self, r: u64) -> Vec<toml::Value> {
        self.unit_row(r)
            .iter()
            .zip(&self.keys)
            .map(|(u, d)| d.quantile(*u))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;
    use tether_stats::sensitivity::sobol_indices;

    fn uniform_keys(k: usize, lo: f64, hi: f64) -> Vec<(String, Dist)> {
        (0..k)
            .map(|i| (format!("x{i}"), Dist::Uniform { lo, hi }))
            .collect()
    }

    #[test]
    fn rows_follow_the_layout() {
        let s = Saltelli::new(3, &uniform_keys(3, 0.0, 1.0)).unwrap();
        for j in 0..8u64 {
            let a = s.unit_row(j * 5);
            let b = s.unit_row(j * 5 + 4);
            for i in 0..3 {
                let ab = s.unit_row(j * 5 + 1 + i as u64);
                for c in 0..3 {
                    assert_eq!(
                        ab[c],
                        if c == i { b[c] } else { a[c] },
                        "base {j}, AB_{i}, column {c}"
                    );
                }
            }
        }
        // Each base dimension of the first 2^m points is balanced: one point per 1/2^m stratum.
        let m = 64u64;
        for c in 0..3 {
            let mut seen = vec![false; m as usize];
            for j in 0..m {
                let u = s.unit_row(j * 5)[c];
                let cell = (u * m as f64) as usize;
                assert!(!seen[cell], "column {c}: two points in stratum {cell}");
                seen[cell] = true;
            }
        }
        assert!(Saltelli::new(1, &uniform_keys(17, 0.0, 1.0)).is_none());
    }

    #[test]
    fn ishigami_indices_through_the_design() {
        // Ishigami (a = 7, b = 0.1) on U(−π, π)³, analytic indices (Saltelli et al. 2008,
        // "Global Sensitivity Analysis: The Primer", §4.9): V = a²/8 + bπ⁴/5 + b²π⁸/18 + 1/2,
        // V₁ = (1 + bπ⁴/5)²/2, V₂ = a²/8, V₃ = 0, V₁₃ = 8b²π⁸/225 (so S_T3 = V₁₃/V).
        let (a, b) = (7.0, 0.1);
        let v = a * a / 8.0 + b * PI.powi(4) / 5.0 + b * b * PI.powi(8) / 18.0 + 0.5;
        let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
        let v13 = 8.0 * b * b * PI.powi(8) / 225.0;
        let s1 = [v1 / v, a * a / 8.0 / v, 0.0];
        let st = [(v1 + v13) / v, a * a / 8.0 / v, v13 / v];
        let s = Saltelli::new(11, &uniform_keys(3, -PI, PI)).unwrap();
        let n = 4096u64;
        let y: Vec<f64> = (0..n * 5)
            .map(|r| {
                let x: Vec<f64> = s.values(r).iter().map(|v| v.as_float().unwrap()).collect();
                x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
            })
            .collect();
        let idx = sobol_indices(&y, 3, 0.95, 200, 5).unwrap();
        for i in 0..3 {
            let (f, t) = (idx[i].first_order, idx[i].total);
            assert!(
                (f.estimate - s1[i]).abs() < 0.03,
                "S1[{i}] = {f:?}, analytic {}",
                s1[i]
            );
            assert!(
                (t.estimate - st[i]).abs() < 0.03,
                "ST[{i}] = {t:?}, analytic {}",
                st[i]
            );
        }
    }
}
