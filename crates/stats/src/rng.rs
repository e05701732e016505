//! The deterministic generator behind every resampling in this crate: SplitMix64 (Steele, Lea
//! & Flood 2014), 64 bits of state, fixed output for a given seed on every platform and version.
//!
//! Seed rule: a bootstrap with `seed = s` draws resample r's indices as the next n outputs of
//! one `SplitMix64::new(s)` stream, resamples in order r = 0, 1, …; an index in 0..n is
//! `(u64 × n) >> 64` (Lemire's multiply-shift, bias below n/2⁶⁴).

/// SplitMix64 generator.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A stream starting from `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform index in 0..n (n > 0).
    pub fn index(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }

    /// Uniform double in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal deviate (Box–Muller, the cosine branch only: one call, one deviate).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_matches_reference_output() {
        // Reference: Vigna's splitmix64.c with x = 1234567 prints 6457827717110365317,
        // 3203168211198807973, 9817491932198370423 as its first three outputs.
        let mut g = SplitMix64::new(1_234_567);
        assert_eq!(g.next_u64(), 6_457_827_717_110_365_317);
        assert_eq!(g.next_u64(), 3_203_168_211_198_807_973);
        assert_eq!(g.next_u64(), 9_817_491_932_198_370_423);
    }

    #[test]
    fn indices_are_in_range_and_uniform() {
        let mut g = SplitMix64::new(7);
        let mut counts = [0u32; 10];
        for _ in 0..100_000 {
            counts[g.index(10)] += 1;
        }
        // Each count is Binomial(1e5, 0.1): sd 95; 5 sd = 475.
        assert!(
            counts.iter().all(|&c| (c as i64 - 10_000).abs() < 475),
            "{counts:?}"
        );
    }
}
