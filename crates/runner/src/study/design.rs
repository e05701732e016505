//! Sampling designs and keyed random streams: every random number of a study is a pure function
//! of (study seed, replicate index, parameter key), so a case's inputs do not depend on the
//! thread count, the shard split, the resume history or on which other keys are dispersed.
//!
//! * **Keyed streams.** The stream of (seed, replicate, key) is a ChaCha20 generator whose 32-byte
//!   seed is SHA-256(`"tether/study/v1"` ‖ tag ‖ seed as u64 LE ‖ replicate as u64 LE ‖ key bytes),
//!   with tag `mc` (Monte Carlo draws, LHS jitter). Per-key 32-bit design seeds (LHS permutation,
//!   Sobol scramble) are the first 4 bytes (LE) of SHA-256(`"tether/study/v1"` ‖ tag ‖ seed ‖ key)
//!   with tag `lhs` or `sobol`.
//! * **Monte Carlo**: each key draws from its own stream with `rand_distr` (uniform, normal,
//!   lognormal, weighted choice); the truncated normal by inversion of one uniform.
//! * **Latin hypercube**: replicate r of key k falls in stratum π_k(r) of R equal-probability
//!   strata, π_k a pseudo-random permutation of 0..R computed for r alone (Kensler 2013,
//!   "Correlated Multi-Jittered Sampling", Pixar TM 13-01, `permute`), jittered uniformly within
//!   the stratum by the key's stream; the value is the inverse CDF of that probability.
//! * **Scrambled Sobol'**: point r (Gray-code order, as in Joe & Kuo's generator) of the Sobol'
//!   sequence with the direction numbers of Joe & Kuo, `new-joe-kuo-6.21201` (S. Joe and F. Y. Kuo,
//!   "Constructing Sobol sequences with better two-dimensional projections", SIAM J. Sci. Comput.
//!   30, 2635–2654, 2008), dimensions 1–32 embedded below; each dimension Owen-scrambled by the
//!   hash-based nested uniform scramble of Burley 2020 ("Practical Hash-based Owen Scrambling",
//!   JCGT 9(4)) seeded per key. Dimension d is the d-th sampled key in sorted key order.

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rand_distr::Distribution;
use sha2::{Digest, Sha256};

/// Design of the sampled inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Design {
    /// Independent draws (plain Monte Carlo).
    #[serde(alias = "mc")]
    MonteCarlo,
    /// Latin hypercube over the replicates.
    #[serde(alias = "lhs")]
    LatinHypercube,
    /// Owen-scrambled Sobol' sequence over the replicates.
    Sobol,
    /// Saltelli design for Sobol' indices: N·(k+2) replicates from a scrambled 2k-dimensional
    /// Sobol' base (see `saltelli.rs`).
    Saltelli,
    /// One case per row of a user's table of input values (`[table]`, see `spec/table_file.rs`);
    /// nothing is sampled.
    Table,
}

impl Design {
    /// Name as written in specs.
    pub fn as_str(self) -> &'static str {
        match self {
            Design::MonteCarlo => "monte_carlo",
            Design::LatinHypercube => "latin_hypercube",
            Design::Sobol => "sobol",
            Design::Saltelli => "saltelli",
            Design::Table => "table",
        }
    }
}

/// A validated distribution of one parameter (see `spec.rs` for the TOML form).
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// Always this value.
    Fixed(toml::Value),
    /// Uniform on [lo, hi), lo < hi.
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// Normal(mean, std), std > 0.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
        /// Draws outside the parameter's valid range.
        tail: Tail,
    },
    /// Normal(mean, std) restricted to [lo, hi].
    TruncatedNormal {
        /// Mean of the untruncated normal.
        mean: f64,
        /// Standard deviation of the untruncated normal.
        std: f64,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// exp(Normal(mu, sigma)): median e^mu.
    LogNormal {
        /// Mean of the logarithm.
        mu: f64,
        /// Standard deviation of the logarithm.
        sigma: f64,
        /// Draws outside the parameter's valid range.
        tail: Tail,
    },
    /// One of the values, with probabilities proportional to the weights.
    Choice {
        /// The values (any TOML scalar of the key's type).
        values: Vec<toml::Value>,
        /// Weights, same length, non-negative, positive sum.
        weights: Vec<f64>,
    },
}

/// What an unbounded distribution (normal, lognormal) does where the parameter's valid range
/// ends. Bounds are standardised: z = (x − mean)/std for the normal, (ln x − mu)/sigma for the
/// lognormal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tail {
    /// The valid range holds every draw but for a probability below `NEGLIGIBLE_OUTSIDE` (such a
    /// draw, were it ever made, runs as a failed case).
    Inside,
    /// `on_invalid = "fail"`: draws outside the range run as failed cases; `outside` is their
    /// probability.
    Fail {
        /// Probability of a draw outside the valid range.
        outside: f64,
    },
    /// `truncate = true`: the distribution restricted to z in [lo_z, hi_z] (both ends valid),
    /// sampled exactly by inverting its CDF on [Φ(lo_z), Φ(hi_z)].
    Truncate {
        /// Lower standardised bound.
        lo_z: f64,
        /// Upper standardised bound.
        hi_z: f64,
    },
}

/// Probability outside the valid range below which a distribution needs no `truncate` or
/// `on_invalid`: 1e-15 per draw, so a billion cases meet such a draw with probability 1e-6 (a
/// lognormal(0, 0.4) density scale exceeds its limit of 100 with probability 5.7e-31).
pub const NEGLIGIBLE_OUTSIDE: f64 = 1e-15;

/// Half-width of the standardised range scanned for validity: Φ(−40) underflows to 0 in double
/// precision, so a range valid on [−40, 40] holds every draw with probability 1 exactly as
/// computed.
pub const Z_SCAN: f64 = 40.0;

/// The standardised interval [lo_z, hi_z] around 0 on which `valid(z)` holds, found by bisection
/// from z = 0 outwards to ±`Z_SCAN` (the valid set is taken to be an interval; `valid(0)` is
/// true). Each end is the last valid z of its bisection (60 halvings: below 1e-16 relative).
pub fn valid_z_interval(valid: &mut dyn FnMut(f64) -> bool) -> (f64, f64) {
    let mut end = |dir: f64| {
        if valid(dir * Z_SCAN) {
            return dir * Z_SCAN;
        }
        let (mut good, mut bad) = (0.0, dir * Z_SCAN);
        for _ in 0..60 {
            let mid = 0.5 * (good + bad);
            if valid(mid) {
                good = mid;
            } else {
                bad = mid;
            }
        }
        good
    };
    let lo = end(-1.0);
    let hi = end(1.0);
    (lo, hi)
}

/// Probability that a standard normal falls outside [lo_z, hi_z]: (below, above).
pub fn outside_mass(lo_z: f64, hi_z: f64) -> (f64, f64) {
    (norm_cdf(lo_z), norm_cdf(-hi_z))
}

/// A standard normal quantile at u in (0, 1), restricted to [lo_z, hi_z] by the tail policy.
fn tail_z(tail: &Tail, u: f64) -> f64 {
    match tail {
        Tail::Truncate { lo_z, hi_z } => truncated_quantile(0.0, 1.0, *lo_z, *hi_z, u),
        Tail::Inside | Tail::Fail { .. } => norm_quantile(u),
    }
}

fn hash(tag: &str, seed: u64, replicate: Option<u64>, key: &str) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(b"tether/study/v1");
    h.update([0u8]);
    h.update(tag.as_bytes());
    h.update([0u8]);
    h.update(seed.to_le_bytes());
    if let Some(r) = replicate {
        h.update(r.to_le_bytes());
    }
    h.update(key.as_bytes());
    h.finalize().into()
}

/// The random stream of (seed, replicate, key).
pub fn stream(seed: u64, replicate: u64, key: &str) -> ChaCha20Rng {
    ChaCha20Rng::from_seed(hash("mc", seed, Some(replicate), key))
}

/// The 32-bit design seed of (seed, key) for a design tag (`lhs`, `sobol`).
pub fn key_seed(tag: &str, seed: u64, key: &str) -> u32 {
    let h = hash(tag, seed, None, key);
    u32::from_le_bytes([h[0], h[1], h[2], h[3]])
}

/// The Owen-scramble seeds of a Sobol' key, one per scrambling: scrambling 0 uses tag `sobol`
/// (so a study with one scrambling keeps its points), scrambling s > 0 tag `sobol/s`.
pub fn scramble_seeds(seed: u64, key: &str, scramblings: u32) -> Vec<u32> {
    (0..scramblings.max(1))
        .map(|s| match s {
            0 => key_seed("sobol", seed, key),
            s => key_seed(&format!("sobol/{s}"), seed, key),
        })
        .collect()
}

/// A uniform number in the open interval (0, 1) with 53 random bits.
pub fn open01(rng: &mut impl Rng) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// Kensler's pseudo-random permutation of 0..l (l ≥ 1, l ≤ 2³²) evaluated at i < l.
pub fn permute(mut i: u32, l: u64, p: u32) -> u32 {
    if l <= 1 {
        return 0;
    }
    let l32 = (l - 1) as u32; // largest index
    let mut w = l32;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        i ^= p;
        i = i.wrapping_mul(0xe170893d);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929eb3f);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dcb303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e501cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860a3df);
        i &= w;
        i ^= i >> 5;
        if u64::from(i) <= u64::from(l32) {
            break;
        }
    }
    ((u64::from(i) + u64::from(p)) % l) as u32
}

/// Number of Sobol' dimensions available (Joe–Kuo dimensions 1–32).
pub const SOBOL_MAX_DIMS: usize = 32;

/// Joe & Kuo `new-joe-kuo-6.21201`, dimensions 2–32: (degree s, coefficients a, initial m_i).
const JOE_KUO: [(u32, u32, &[u32]); SOBOL_MAX_DIMS - 1] = [
    (1, 0, &[1]),
    (2, 1, &[1, 3]),
    (3, 1, &[1, 3, 1]),
    (3, 2, &[1, 1, 1]),
    (4, 1, &[1, 1, 3, 3]),
    (4, 4, &[1, 3, 5, 13]),
    (5, 2, &[1, 1, 5, 5, 17]),
    (5, 4, &[1, 1, 5, 5, 5]),
    (5, 7, &[1, 1, 7, 11, 19]),
    (5, 11, &[1, 1, 5, 1, 1]),
    (5, 13, &[1, 1, 1, 3, 11]),
    (5, 14, &[1, 3, 5, 5, 31]),
    (6, 1, &[1, 3, 3, 9, 7, 49]),
    (6, 13, &[1, 1, 1, 15, 21, 21]),
    (6, 16, &[1, 3, 1, 13, 27, 49]),
    (6, 19, &[1, 1, 1, 15, 7, 5]),
    (6, 22, &[1, 3, 1, 15, 13, 25]),
    (6, 25, &[1, 1, 5, 5, 19, 61]),
    (7, 1, &[1, 3, 7, 11, 23, 15, 103]),
    (7, 4, &[1, 3, 7, 13, 13, 15, 69]),
    (7, 7, &[1, 1, 3, 13, 7, 35, 63]),
    (7, 8, &[1, 3, 5, 9, 1, 25, 53]),
    (7, 14, &[1, 3, 1, 13, 9, 35, 107]),
    (7, 19, &[1, 3, 1, 5, 27, 61, 31]),
    (7, 21, &[1, 1, 5, 11, 19, 41, 61]),
    (7, 28, &[1, 3, 5, 3, 3, 13, 69]),
    (7, 31, &[1, 1, 7, 13, 1, 19, 1]),
    (7, 32, &[1, 3, 7, 5, 13, 19, 59]),
    (7, 37, &[1, 1, 3, 9, 25, 29, 41]),
    (7, 41, &[1, 3, 5, 13, 23, 1, 55]),
    (7, 42, &[1, 3, 7, 3, 13, 59, 17]),
];

/// The 32 left-aligned direction numbers v_1..v_32 of dimension `dim` (0-based).
pub fn sobol_directions(dim: usize) -> [u32; 32] {
    let mut v = [0u32; 32];
    if dim == 0 {
        for (j, vj) in v.iter_mut().enumerate() {
            *vj = 1u32 << (31 - j);
        }
        return v;
    }
    let (s, a, m) = JOE_KUO[dim - 1];
    let s = s as usize;
    for j in 0..s.min(32) {
        v[j] = m[j] << (31 - j);
    }
    for j in s..32 {
        let mut x = v[j - s] ^ (v[j - s] >> s);
        for k in 1..s {
            if (a >> (s - 1 - k)) & 1 == 1 {
                x ^= v[j - k];
            }
        }
        v[j] = x;
    }
    v
}

/// Unscrambled Sobol' point `index` (Gray-code order) of a dimension, as 32 bits.
pub fn sobol_bits(index: u32, dirs: &[u32; 32]) -> u32 {
    let g = index ^ (index >> 1);
    let mut x = 0u32;
    for (j, d) in dirs.iter().enumerate() {
        if (g >> j) & 1 == 1 {
            x ^= d;
        }
    }
    x
}

/// Burley's hash-based nested uniform (Owen) scramble of 32 bits.
pub fn owen_scramble(x: u32, seed: u32) -> u32 {
    let mut x = x.reverse_bits();
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50b47c);
    x ^= x.wrapping_mul(0xb82f1e52);
    x ^= x.wrapping_mul(0xc7afe638);
    x ^= x.wrapping_mul(0x8d22f6e6);
    x.reverse_bits()
}

/// Standard normal CDF Φ(x), accurate in the lower tail.
pub fn norm_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// Standard normal quantile Φ⁻¹(p) for p in (0, 1): Abramowitz–Stegun 26.2.23 start, then
/// Halley steps on Φ (full double precision).
pub fn norm_quantile(p: f64) -> f64 {
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    let (q, upper) = if p < 0.5 { (p, false) } else { (1.0 - p, true) };
    if q == 0.5 {
        return 0.0;
    }
    let t = (-2.0 * q.ln()).sqrt();
    let mut x = -(t
        - (2.515517 + 0.802853 * t + 0.010328 * t * t)
            / (1.0 + 1.432788 * t + 0.189269 * t * t + 0.001308 * t * t * t));
    for _ in 0..4 {
        let e = norm_cdf(x) - q;
        let u = e * (2.0 * std::f64::consts::PI).sqrt() * (0.5 * x * x).exp();
        let dx = u / (1.0 + 0.5 * x * u);
        x -= dx;
        if dx.abs() <= 1e-15 * x.abs().max(1e-300) {
            break;
        }
    }
    if upper {
        -x
    } else {
        x
    }
}

/// Probability mass of the truncated normal's interval (lower-tail form).
pub fn truncated_mass(mean: f64, std: f64, lo: f64, hi: f64) -> f64 {
    let (a, b) = ((lo - mean) / std, (hi - mean) / std);
    if a > 0.0 {
        norm_cdf(-a) - norm_cdf(-b)
    } else {
        norm_cdf(b) - norm_cdf(a)
    }
}

fn truncated_quantile(mean: f64, std: f64, lo: f64, hi: f64, u: f64) -> f64 {
    let (a, b) = ((lo - mean) / std, (hi - mean) / std);
    // Work in the lower tail, where Φ is accurate.
    let (a2, b2, flip) = if a > 0.0 {
        (-b, -a, true)
    } else {
        (a, b, false)
    };
    let (pa, pb) = (norm_cdf(a2), norm_cdf(b2));
    let z = norm_quantile(pa + u * (pb - pa)).clamp(a2, b2);
    let z = if flip { -z } else { z };
    (mean + std * z).clamp(lo, hi)
}

impl Dist {
    /// True when the value is a draw (not fixed).
    pub fn is_random(&self) -> bool {
        !matches!(self, Dist::Fixed(_))
    }

    /// The value at probability u in (0, 1) (inverse CDF; LHS and Sobol').
    pub fn quantile(&self, u: f64) -> toml::Value {
        match self {
            Dist::Fixed(v) => v.clone(),
            Dist::Uniform { lo, hi } => toml::Value::Float((lo + u * (hi - lo)).min(*hi)),
            Dist::Normal { mean, std, tail } => toml::Value::Float(mean + std * tail_z(tail, u)),
            Dist::TruncatedNormal { mean, std, lo, hi } => {
                toml::Value::Float(truncated_quantile(*mean, *std, *lo, *hi, u))
            }
            Dist::LogNormal { mu, sigma, tail } => {
                toml::Value::Float((mu + sigma * tail_z(tail, u)).exp())
            }
            Dist::Choice { values, weights } => {
                let total: f64 = weights.iter().sum();
                let target = u * total;
                let mut acc = 0.0;
                for (v, w) in values.iter().zip(weights) {
                    acc += w;
                    if target < acc {
                        return v.clone();
                    }
                }
                // Rounding at u → 1: the last value of positive weight.
                let last = weights
                    .iter()
                    .rposition(|w| *w > 0.0)
                    .unwrap_or(values.len() - 1);
                values[last].clone()
            }
        }
    }

    /// A Monte Carlo draw from the key's stream.
    pub fn draw(&self, rng: &mut ChaCha20Rng) -> toml::Value {
        match self {
            Dist::Fixed(v) => v.clone(),
            Dist::Uniform { lo, hi } => toml::Value::Float(rng.random_range(*lo..*hi)),
            Dist::Normal {
                tail: Tail::Truncate { .. },
                ..
            }
            | Dist::LogNormal {
                tail: Tail::Truncate { .. },
                ..
            } => self.quantile(open01(rng)),
            Dist::Normal { mean, std, .. } => match rand_distr::Normal::new(*mean, *std) {
                Ok(d) => toml::Value::Float(d.sample(rng)),
                Err(_) => toml::Value::Float(f64::NAN),
            },
            Dist::LogNormal { mu, sigma, .. } => match rand_distr::LogNormal::new(*mu, *sigma) {
                Ok(d) => toml::Value::Float(d.sample(rng)),
                Err(_) => toml::Value::Float(f64::NAN),
            },
            Dist::TruncatedNormal { .. } => self.quantile(open01(rng)),
            Dist::Choice { values, weights } => {
                match rand_distr::weighted::WeightedIndex::new(weights) {
                    Ok(d) => values[d.sample(rng)].clone(),
                    Err(_) => values[0].clone(),
                }
            }
        }
    }
}

/// One sampled key: key, distribution, design seeds (LHS: one; Sobol': one per scrambling),
/// Sobol' directions.
type SampledKey = (String, Dist, Vec<u32>, Option<Box<[u32; 32]>>);

/// How the sampled keys of a study are drawn: the design plus its per-key precomputation.
#[derive(Debug, Clone)]
pub struct Sampler {
    design: Design,
    seed: u64,
    replicates: u64,
    /// Independent scramblings of a Sobol' design (1 otherwise).
    scramblings: u32,
    /// Per sampled key (sorted): key, distribution, design seeds, Sobol' directions.
    keys: Vec<SampledKey>,
    /// The Saltelli design over the random keys (design `saltelli` only).
    saltelli: Option<super::saltelli::Saltelli>,
}

impl Sampler {
    /// Builds the sampler; `keys` sorted by key. The caller has checked the Sobol' dimension
    /// count, that `replicates` ≤ 2³² for LHS and Sobol', and that `scramblings` (≥ 1, Sobol'
    /// only) divides the replicates.
    pub fn new(
        design: Design,
        seed: u64,
        replicates: u64,
        scramblings: u32,
        keys: &[(String, Dist)],
    ) -> Self {
        let mut out = Vec::new();
        let mut dim = 0;
        for (k, d) in keys {
            let (s, dirs) = match design {
                Design::MonteCarlo | Design::Saltelli | Design::Table => (Vec::new(), None),
                Design::LatinHypercube => (vec![key_seed("lhs", seed, k)], None),
                Design::Sobol => {
                    let dirs = if d.is_random() {
                        dim += 1;
                        Some(Box::new(sobol_directions(dim - 1)))
                    } else {
                        None
                    };
                    (scramble_seeds(seed, k, scramblings), dirs)
                }
            };
            out.push((k.clone(), d.clone(), s, dirs));
        }
        let random: Vec<(String, Dist)> = keys
            .iter()
            .filter(|(_, d)| d.is_random())
            .cloned()
            .collect();
        Sampler {
            design,
            seed,
            replicates,
            scramblings: scramblings.max(1),
            keys: out,
            saltelli: (design == Design::Saltelli)
                .then(|| super::saltelli::Saltelli::new(seed, &random))
                .flatten(),
        }
    }

    /// The values of every sampled key for replicate `r` (same order as the keys).
    pub fn values(&self, r: u64) -> Vec<toml::Value> {
        if let Some(sal) = &self.saltelli {
            let mut row = sal.values(r).into_iter();
            return self
                .keys
                .iter()
                .map(|(_, d, _, _)| match d.is_random() {
                    true => row.next().unwrap_or_else(|| d.quantile(0.5)),
                    false => d.quantile(0.5),
                })
                .collect();
        }
        self.keys
            .iter()
            .map(|(k, d, s, dirs)| {
                if !d.is_random() {
                    return d.quantile(0.5);
                }
                match self.design {
                    Design::MonteCarlo => d.draw(&mut stream(self.seed, r, k)),
                    Design::LatinHypercube => {
                        let stratum = permute(r as u32, self.replicates, s[0]);
                        let jitter = open01(&mut stream(self.seed, r, k));
                        let u = ((f64::from(stratum) + jitter) / self.replicates as f64)
                            .clamp(f64::MIN_POSITIVE, 1.0 - f64::EPSILON / 2.0);
                        d.quantile(u)
                    }
                    // Handled above (a Saltelli sampler always has its design); a table
                    // samples nothing.
                    Design::Saltelli | Design::Table => d.quantile(0.5),
                    Design::Sobol => {
                        let dirs = dirs
                            .as_deref()
                            .copied()
                            .unwrap_or_else(|| sobol_directions(0));
                        let k = u64::from(self.scramblings);
                        let (block, point) = ((r % k) as usize, (r / k) as u32);
                        let x = owen_scramble(sobol_bits(point, &dirs), s[block]);
                        d.quantile((f64::from(x) + 0.5) / 4_294_967_296.0)
                    }
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_bijection() {
        for l in [1u64, 2, 3, 7, 64, 100, 1000, 4097] {
            for p in [0u32, 1, 0xdead_beef, 12345] {
                let mut seen = vec![false; l as usize];
                for i in 0..l as u32 {
                    let j = permute(i, l, p) as usize;
                    assert!(!seen[j], "l={l} p={p}");
                    seen[j] = true;
                }
            }
        }
    }

    #[test]
    fn sobol_first_points_match_reference() {
        // The first points of Joe & Kuo's generator in 3 dimensions.
        let expect = [
            [0.0, 0.0, 0.0],
            [0.5, 0.5, 0.5],
            [0.75, 0.25, 0.25],
            [0.25, 0.75, 0.75],
            [0.375, 0.375, 0.625],
            [0.875, 0.875, 0.125],
            [0.625, 0.125, 0.875],
            [0.125, 0.625, 0.375],
            [0.1875, 0.3125, 0.9375],
            [0.6875, 0.8125, 0.4375],
        ];
        for (i, row) in expect.iter().enumerate() {
            for (d, want) in row.iter().enumerate() {
                let x = sobol_bits(i as u32, &sobol_directions(d)) as f64 / 4_294_967_296.0;
                assert_eq!(x, *want, "point {i} dim {d}");
            }
        }
    }

    #[test]
    fn scrambled_sobol_is_stratified() {
        // Any 2^m consecutive-from-0 points put one point in each of 2^m equal intervals per dim.
        for d in 0..SOBOL_MAX_DIMS {
            let dirs = sobol_directions(d);
            let mut seen = [false; 64];
            for i in 0..64u32 {
                let x = owen_scramble(sobol_bits(i, &dirs), 0x1234_5678 + d as u32);
                let b = (x >> 26) as usize;
                assert!(!seen[b], "dim {d}");
                seen[b] = true;
            }
        }
    }

    #[test]
    fn normal_quantile_inverts_cdf() {
        for &p in &[1e-300, 1e-12, 1e-6, 0.01, 0.2, 0.5, 0.7, 0.975, 1.0 - 1e-9] {
            let x = norm_quantile(p);
            let back = if p < 0.5 {
                norm_cdf(x)
            } else {
                1.0 - norm_cdf(-x)
            };
            assert!(
                ((back - p) / p.min(1.0 - p)).abs() < 1e-9 || (back - p).abs() < 1e-15,
                "p={p} x={x} back={back}"
            );
        }
        assert!((norm_quantile(0.975) - 1.959963984540054).abs() < 1e-12);
        assert!((norm_quantile(0.025) + 1.959963984540054).abs() < 1e-12);
    }

    #[test]
    fn lhs_one_point_per_stratum() {
        let d = Dist::Uniform { lo: 0.0, hi: 1.0 };
        let s = Sampler::new(
            Design::LatinHypercube,
            7,
            50,
            1,
            &[("a".into(), d.clone()), ("b".into(), d)],
        );
        for col in 0..2 {
            let mut seen = [false; 50];
            for r in 0..50 {
                let v = s.values(r)[col].as_float().unwrap();
                let k = (v * 50.0) as usize;
                assert!(!seen[k]);
                seen[k] = true;
            }
        }
    }

    #[test]
    fn adding_a_key_keeps_other_draws() {
        for design in [Design::MonteCarlo, Design::LatinHypercube] {
            let a = (
                "initial.alpha_rad".to_string(),
                Dist::Normal {
                    mean: 0.0,
                    std: 1.0,
                    tail: Tail::Inside,
                },
            );
            let b = (
                "initial.beta_rad".to_string(),
                Dist::Uniform { lo: 0.0, hi: 1.0 },
            );
            let one = Sampler::new(design, 3, 20, 1, std::slice::from_ref(&b));
            let two = Sampler::new(design, 3, 20, 1, &[a, b]);
            for r in 0..20 {
                assert_eq!(one.values(r)[0], two.values(r)[1]);
            }
        }
    }

    #[test]
    fn valid_interval_is_found_by_bisection_and_truncation_holds_it() {
        // Valid set z in [−1.5, 2.25) (exclusive top): both ends to 1e-15, on the valid side.
        let (lo, hi) = valid_z_interval(&mut |z| (-1.5..2.25).contains(&z));
        assert!((-1.5..-1.5 + 1e-14).contains(&lo), "{lo}");
        assert!(hi < 2.25 && hi > 2.25 - 1e-14, "{hi}");
        assert_eq!(valid_z_interval(&mut |_| true), (-Z_SCAN, Z_SCAN));
        // P(Z < −1.5) = 0.0668072 (Φ table, Abramowitz & Stegun 26.2).
        assert!((outside_mass(lo, hi).0 - 0.0668072).abs() < 1e-7);
        let d = Dist::LogNormal {
            mu: 0.0,
            sigma: 1.0,
            tail: Tail::Truncate { lo_z: lo, hi_z: hi },
        };
        let mut rng = stream(3, 0, "k");
        for _ in 0..2000 {
            let x = d.draw(&mut rng).as_float().unwrap();
            assert!(((-1.5f64).exp()..=2.25f64.exp()).contains(&x), "{x}");
        }
        // The median of the truncated law: Φ⁻¹((Φ(−1.5) + Φ(2.25))/2) = Φ⁻¹(0.527291) =
        // 0.0684628 (Python's statistics.NormalDist).
        let m = d.quantile(0.5).as_float().unwrap().ln();
        assert!((m - 0.0684628).abs() < 1e-6, "{m}");
    }

    #[test]
    fn truncated_normal_stays_inside() {
        let d = Dist::TruncatedNormal {
            mean: 0.0,
            std: 1.0,
            lo: 3.0,
            hi: 3.5,
        };
        for i in 1..100 {
            let v = d.quantile(i as f64 / 100.0).as_float().unwrap();
            assert!((3.0..=3.5).contains(&v));
        }
        assert!(truncated_mass(0.0, 1.0, 3.0, 3.5) > 1e-3);
    }
}
