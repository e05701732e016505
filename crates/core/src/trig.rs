//! A table-driven `sin_cos` about 4× cheaper than `f64::sin_cos` and within about 1 ulp of it:
//! Cody–Waite reduction to a multiple of π/64 plus a short Taylor polynomial. The model owns
//! one for its angles and modal phases; the atmosphere owns one for its per-band phase updates.

/// Number of table steps per full turn in [`TrigTable`].
const TRIG_STEPS: usize = 128;
/// High part of the step 2 pi/128 = pi/64: the first 33 bits of pi/2
/// (fdlibm's `pio2_1`) over 32, so `k * STEP_HI` is exact for `|k| < 2^20`
/// (Cody–Waite reduction).
const STEP_HI: f64 = 1.570_796_326_734_125_6 / 32.0;
/// `pi/64 - STEP_HI` rounded to f64 (remaining error 1.1e-28).
const STEP_LO: f64 = 6.077_100_506_506_192e-11 / 32.0;
/// `1.5 * 2^52`: adding and subtracting it rounds to the nearest integer, and
/// the low mantissa bits of the sum hold that integer modulo 2^51.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;
/// Largest `|x|` handled by [`TrigTable::sin_cos`]'s own reduction
/// (`|k| <= 64 * 2e4 / pi < 2^20`).
const SIN_COS_FAST_MAX: f64 = 2e4;

/// Whether `x` is within [`TrigTable::sin_cos`]'s own reduction range (false
/// for NaN and infinities).
#[inline(always)]
fn in_fast_range(x: f64) -> bool {
    x.abs() <= SIN_COS_FAST_MAX
}

/// `f64::sin_cos`, the fallback outside the fast range. Out of line and cold on
/// purpose: LLVM treats `sin`/`cos` as speculatable, and inlined in a branch it
/// may turn the branch into a select that calls libm on every evaluation.
#[cold]
#[inline(never)]
fn libm_sin_cos(x: f64) -> (f64, f64) {
    x.sin_cos()
}

/// `sin` and `cos` of the multiples `k pi/64`, `k = 0..128`, for a fast,
/// accurate `sin_cos` (the per-band phase updates are the hot spot of
/// [`crate::atmosphere::Atmosphere::tether_integrals`]).
#[derive(Clone, PartialEq)]
pub(crate) struct TrigTable([[f64; 2]; TRIG_STEPS]);

impl std::fmt::Debug for TrigTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("TrigTable(sin, cos of k pi/64)")
    }
}

impl TrigTable {
    /// [`TrigTable::sin_cos`] of two arguments at once, written lane-wise so
    /// that the compiler can pack the lanes into SIMD registers.
    #[inline(always)]
    pub(crate) fn sin_cos2(&self, x: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        if !(in_fast_range(x[0]) && in_fast_range(x[1])) {
            let (a, b) = (self.sin_cos(x[0]), self.sin_cos(x[1]));
            return ([a.0, b.0], [a.1, b.1]);
        }
        let scale = 64.0 / std::f64::consts::PI;
        let k_magic = [x[0] * scale + ROUND_MAGIC, x[1] * scale + ROUND_MAGIC];
        let k = [k_magic[0] - ROUND_MAGIC, k_magic[1] - ROUND_MAGIC];
        let r = [
            (x[0] - k[0] * STEP_HI) - k[0] * STEP_LO,
            (x[1] - k[1] * STEP_HI) - k[1] * STEP_LO,
        ];
        let z = [r[0] * r[0], r[1] * r[1]];
        let sp = |z: f64| -1.0 / 6.0 + z * (1.0 / 120.0 + z * (-1.0 / 5_040.0));
        let cp = |z: f64| z * (-0.5 + z * (1.0 / 24.0 + z * (-1.0 / 720.0)));
        let sin_r = [
            r[0] + (r[0] * z[0]) * sp(z[0]),
            r[1] + (r[1] * z[1]) * sp(z[1]),
        ];
        let cos_r_m1 = [cp(z[0]), cp(z[1])];
        let [s0, c0] = self.0[(k_magic[0].to_bits() as usize) & (TRIG_STEPS - 1)];
        let [s1, c1] = self.0[(k_magic[1].to_bits() as usize) & (TRIG_STEPS - 1)];
        (
            [
                s0 + (s0 * cos_r_m1[0] + c0 * sin_r[0]),
                s1 + (s1 * cos_r_m1[1] + c1 * sin_r[1]),
            ],
            [
                c0 + (c0 * cos_r_m1[0] - s0 * sin_r[0]),
                c1 + (c1 * cos_r_m1[1] - s1 * sin_r[1]),
            ],
        )
    }

    /// [`TrigTable::sin_cos`] of each of `x`, two at a time through
    /// [`TrigTable::sin_cos2`] (an odd last one alone): the same bits, in about
    /// half the instructions.
    #[inline(always)]
    pub(crate) fn sin_cos_n<const N: usize>(&self, x: [f64; N]) -> ([f64; N], [f64; N]) {
        let (mut s, mut c) = ([0.0; N], [0.0; N]);
        let mut i = 0;
        while i + 1 < N {
            let (si, ci) = self.sin_cos2([x[i], x[i + 1]]);
            [s[i], s[i + 1]] = si;
            [c[i], c[i + 1]] = ci;
            i += 2;
        }
        if N % 2 == 1 {
            (s[N - 1], c[N - 1]) = self.sin_cos(x[N - 1]);
        }
        (s, c)
    }

    /// Builds the table from `f64::sin_cos` of `m pi/64`, `m <= 16`, and exact
    /// symmetries, so that multiples of pi/2 are exactly 0 and ±1.
    pub(crate) fn new() -> Self {
        let step = std::f64::consts::PI / 64.0;
        let quarter = TRIG_STEPS / 4;
        let mut t = [[0.0; 2]; TRIG_STEPS];
        for (k, entry) in t.iter_mut().enumerate() {
            let (quadrant, m) = (k / quarter, k % quarter);
            let (s, c) = if 2 * m <= quarter {
                (m as f64 * step).sin_cos()
            } else {
                let (s, c) = ((quarter - m) as f64 * step).sin_cos();
                (c, s)
            };
            *entry = match quadrant {
                0 => [s, c],
                1 => [c, -s],
                2 => [-s, -c],
                _ => [-c, s],
            };
        }
        Self(t)
    }

    /// `(sin x, cos x)`, within about 1 ulp of 1 absolutely and with full
    /// relative accuracy of `sin` for `|x| < pi/128`; falls back to
    /// `f64::sin_cos` for `|x| > 2e4` and non-finite `x`.
    ///
    /// `x = k pi/64 + r`, `|r| <= pi/128`; `sin r` to `r^7` and `cos r - 1` to
    /// `r^6` by Taylor polynomials (truncation below 1e-17 absolute), then
    /// the angle-addition formula written as corrections to the table entry.
    #[inline(always)]
    pub(crate) fn sin_cos(&self, x: f64) -> (f64, f64) {
        if !in_fast_range(x) {
            return libm_sin_cos(x);
        }
        let k_magic = x * (64.0 / std::f64::consts::PI) + ROUND_MAGIC;
        let k = k_magic - ROUND_MAGIC;
        let r = (x - k * STEP_HI) - k * STEP_LO;
        let z = r * r;
        let sin_r = r + (r * z) * (-1.0 / 6.0 + z * (1.0 / 120.0 + z * (-1.0 / 5_040.0)));
        let cos_r_m1 = z * (-0.5 + z * (1.0 / 24.0 + z * (-1.0 / 720.0)));
        let [s, c] = self.0[(k_magic.to_bits() as usize) & (TRIG_STEPS - 1)];
        (
            s + (s * cos_r_m1 + c * sin_r),
            c + (c * cos_r_m1 - s * sin_r),
        )
    }
}

/// A uniform variate in [0, 1) from xorshift64* with a fixed `seed`, so the property tests of
/// the tables need no dependency (test only).
#[cfg(test)]
pub(crate) fn test_uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_sin_cos_matches_std() {
        // Against libm: absolute error <= 3e-16 (about 2 ulps of 1) in the
        // fast range, relative <= 3e-16 for |x| < pi/128 where the table entry
        // is (0, 1).
        let trig = TrigTable::new();
        let mut uniform = test_uniform(0x1234_5678_9ABC_DEF1);
        let mut worst = 0.0f64;
        for i in 0..300_000 {
            let x = match i % 3 {
                0 => (uniform() - 0.5) * 4e4,
                1 => (uniform() - 0.5) * 40.0,
                _ => (uniform() - 0.5) * 0.049 * 10f64.powf(-12.0 * uniform()),
            };
            let (s, c) = trig.sin_cos(x);
            let (s0, c0) = x.sin_cos();
            let err = (s - s0).abs().max((c - c0).abs());
            worst = worst.max(err);
            assert!(err <= 3e-16, "x = {x}: {err:e}");
            if x.abs() < std::f64::consts::PI / 128.0 {
                assert!((s - s0).abs() <= 3e-16 * s0.abs(), "x = {x}");
            }
        }
        eprintln!("table sin_cos: worst abs error vs libm {worst:e}");
        // The paired and N-wide forms give the scalar form's bits, in and out
        // of the fast range.
        let xs = [0.3, -1.7e4, 2.5e4, f64::NAN, 1e-300, -0.0, 7.25];
        let (s7, c7) = trig.sin_cos_n(xs);
        let (s2, c2) = trig.sin_cos2([xs[0], xs[2]]);
        for (i, &x) in xs.iter().enumerate() {
            let (s, c) = trig.sin_cos(x);
            assert_eq!(
                (s7[i].to_bits(), c7[i].to_bits()),
                (s.to_bits(), c.to_bits()),
                "x = {x}"
            );
        }
        assert_eq!((s2[1], c2[1]), trig.sin_cos(xs[2]));
        assert_eq!((s2[0], c2[0]), trig.sin_cos(xs[0]));
        // Multiples of pi/2 (exact table entries), beyond the fast range, NaN.
        for k in -8..=8 {
            let x = k as f64 * std::f64::consts::FRAC_PI_2;
            let (s, c) = trig.sin_cos(x);
            assert!((s - x.sin()).abs() <= 3e-16 && (c - x.cos()).abs() <= 3e-16);
        }
        assert_eq!(trig.sin_cos(1e6), 1e6f64.sin_cos());
        assert!(trig.sin_cos(f64::NAN).0.is_nan());
        assert_eq!(trig.sin_cos(0.0), (0.0, 1.0));
        // STEP_HI has its low 20 mantissa bits clear (k * STEP_HI exact), and
        // the split sums to pi/32 in f64.
        assert_eq!(STEP_HI.to_bits() & 0xF_FFFF, 0);
        assert_eq!(STEP_HI + STEP_LO, std::f64::consts::PI / 64.0);
    }
}
