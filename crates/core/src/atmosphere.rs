//! Atmosphere model for tether drag: the piecewise-exponential density table of
//! Vallado (*Fundamentals of Astrodynamics and Applications*, Table 8-4) and
//! closed-form integrals of that density along a straight, inclined tether
//! (plain, first-moment and sine-weighted), evaluated band by band with exact
//! antiderivatives so that they can sit in the inner loop of an ODE
//! right-hand side: no allocation, no quadrature, a handful of
//! `exp`/`sin`/`cos` per band crossed.
//!
//! # The table
//!
//! In band `k` (base altitude `h0_k`, nominal density `rho0_k`, scale height
//! `H_k`) the density is `rho(h) = rho0_k * exp(-(h - h0_k) / H_k)`. Band `k`
//! covers `h0_k <= h < h0_{k+1}`, so the density at every base altitude is the
//! tabulated `rho0_k` exactly. Below 0 km band 0 is extrapolated, above
//! 1000 km the last band.
//!
//! The 28 rows (0, 25, 30, 40, ..., 150, 180, 200, 250, ..., 500, 600, ...,
//! 1000 km) were confirmed against two independent public transcriptions of
//! the table, which agree with each other on every digit:
//! `JuliaSpace/SatelliteToolboxAtmosphericModels.jl`, file
//! `src/exponential/constants.jl` (citing Vallado, 4th ed., 2013), and
//! `yookiwooki/AstroLib`, file `matlab/getDensityParams.m` (citing Vallado &
//! McClain, 3rd ed., p. 564).
//!
//! The table is not continuous: the density reached at the top of band `k`
//! differs from `rho0_{k+1}` by at most 0.14 % (at 25 km, where the density
//! jumps *up* by 0.136 % going upwards) and by at most 0.01 % at every other
//! edge. Within a band the density is strictly decreasing with altitude; over
//! any altitude step of 100 m or more it is decreasing everywhere, but across a
//! few edges (25, 30, 40, 60, 70, 80 km, ...) it jumps up by a tiny amount.
//!
//! # Tether geometry
//!
//! The tether is straight; its altitude is linear in the along-tether
//! coordinate `s` (m, `0` at the exit point): `h(s) = h_exit - kappa * s`,
//! i.e. `kappa = -dh/ds`. `kappa > 0` means the tether points down,
//! `kappa = 0` horizontal, `kappa < 0` up. For a straight tether
//! `|kappa| <= 1`; values slightly above 1 (curvature of the local vertical
//! over the tether length) are fine, and in fact any finite `kappa` works.

use crate::trig::TrigTable;

/// Number of bands in Vallado's Table 8-4.
const N_BANDS: usize = 28;

/// Vallado Table 8-4, rows `[h0 (km), rho0 (kg/m^3), H (km)]`.
///
/// Confirmed against `JuliaSpace/SatelliteToolboxAtmosphericModels.jl`
/// (`src/exponential/constants.jl`) and `yookiwooki/AstroLib`
/// (`matlab/getDensityParams.m`); see the module documentation.
const VALLADO_TABLE_8_4: [[f64; 3]; N_BANDS] = [
    [0.0, 1.225, 7.249],
    [25.0, 3.899e-2, 6.349],
    [30.0, 1.774e-2, 6.682],
    [40.0, 3.972e-3, 7.554],
    [50.0, 1.057e-3, 8.382],
    [60.0, 3.206e-4, 7.714],
    [70.0, 8.770e-5, 6.549],
    [80.0, 1.905e-5, 5.799],
    [90.0, 3.396e-6, 5.382],
    [100.0, 5.297e-7, 5.877],
    [110.0, 9.661e-8, 7.263],
    [120.0, 2.438e-8, 9.473],
    [130.0, 8.484e-9, 12.636],
    [140.0, 3.845e-9, 16.149],
    [150.0, 2.070e-9, 22.523],
    [180.0, 5.464e-10, 29.740],
    [200.0, 2.789e-10, 37.105],
    [250.0, 7.248e-11, 45.546],
    [300.0, 2.418e-11, 53.628],
    [350.0, 9.518e-12, 53.298],
    [400.0, 3.725e-12, 58.515],
    [450.0, 1.585e-12, 60.828],
    [500.0, 6.967e-13, 63.822],
    [600.0, 1.454e-13, 71.835],
    [700.0, 3.614e-14, 88.667],
    [800.0, 1.170e-14, 124.64],
    [900.0, 5.245e-15, 181.05],
    [1000.0, 3.019e-15, 268.00],
];

/// Piecewise-exponential atmosphere with a global density scale factor.
///
/// Holds per-band constants in SI units (base altitude in m, nominal density in
/// kg/m^3, inverse scale height in 1/m, density at the band top, and the
/// exponential factors of a complete band crossing) precomputed at
/// construction, plus the dimensionless scale factor applied to every density
/// and integral.
#[derive(Debug, Clone, PartialEq)]
pub struct Atmosphere {
    /// Base altitude of each band, m, strictly increasing, `base[0] = 0`.
    base: [f64; N_BANDS],
    /// Nominal density at the base of each band, kg/m^3.
    rho0: [f64; N_BANDS],
    /// Inverse scale height of each band, 1/m.
    inv_h: [f64; N_BANDS],
    /// Density of band `k`'s law at the base of band `k + 1` (its top), kg/m^3;
    /// unused (0) for the last band.
    rho_top: [f64; N_BANDS],
    /// Exponential factors of a complete crossing of band `k` downwards
    /// (`x = thickness / H`); unused for the first and last band.
    down: [Expo; N_BANDS],
    /// The same for a complete crossing upwards (`x = -thickness / H`).
    up: [Expo; N_BANDS],
    /// Table for the fast `sin_cos` of the phase updates.
    trig: TrigTable,
    /// Density scale factor (dimensionless, >= 0).
    scale: f64,
}

/// Exponential factors of one piece on which the density is
/// `rho_a e^{x t / w}`, `t` in `[0, w]`: `x`, `expm1(x)`,
/// `E1(x) = ∫_0^1 e^{xu} du` and `F(x) = ∫_0^1 u e^{xu} du`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Expo {
    x: f64,
    em: f64,
    e1: f64,
    f: f64,
}

impl Expo {
    /// Factors for exponent `x` (dimensionless), without cancellation.
    #[inline(always)]
    fn new(x: f64) -> Self {
        Self::from_expm1(x, x.exp_m1())
    }

    /// Factors for exponent `x`, and `e^{-x}`, from a single `expm1(|x|)`
    /// (`e^{|x|} = 1 + expm1|x|` and `expm1(-a) = -expm1(a) / e^a` have no
    /// cancellation).
    #[inline(always)]
    fn with_exp_minus(x: f64) -> (Self, f64) {
        let em_abs = x.abs().exp_m1();
        let e_abs = 1.0 + em_abs;
        if x >= 0.0 {
            (Self::from_expm1(x, em_abs), 1.0 / e_abs)
        } else {
            (Self::from_expm1(x, -em_abs / e_abs), e_abs)
        }
    }

    /// Factors for exponent `x` given `em = expm1(x)`.
    #[inline(always)]
    fn from_expm1(x: f64, em: f64) -> Self {
        let e1 = if x == 0.0 { 1.0 } else { em / x };
        let f = if x.abs() < F_SERIES_MAX {
            horner(&F_COEF, x)
        } else {
            (x * em + (x - em)) / (x * x)
        };
        Self { x, em, e1, f }
    }
}

/// One piece `[s_a, s_b]` (m, width `w = s_b - s_a`) of the tether inside one
/// band: unscaled density `rho_a` (kg/m^3) at `s_a`, its exponential factors,
/// and whether it is the last piece (`s_b = l`).
#[derive(Clone, Copy)]
struct Piece {
    s_a: f64,
    s_b: f64,
    w: f64,
    rho_a: f64,
    e: Expo,
    last: bool,
}

/// The start of a tether in the density table ([`Atmosphere::exit_point`]):
/// its altitude (m), the band containing it and the unscaled density there
/// (kg/m^3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExitPoint {
    altitude_m: f64,
    band: usize,
    rho: f64,
}

/// One sine weight `sin(g s + c)` of [`Atmosphere::tether_integrals_with_phases`]:
/// wavenumber `g` (1/m), phase `c` (rad) at `s = 0`, and the sine and cosine
/// of the phase at both ends of the tether, `c` at `s = 0` and `g l + c` at
/// `s = l`. A caller that already has those (the model: they are its mode
/// shapes at the drum exit and at the satellite) passes them in; the walk then
/// evaluates the phase only where the tether crosses a band edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SineWeight {
    /// Wavenumber `g`, 1/m.
    pub wavenumber_per_m: f64,
    /// Phase `c` at `s = 0`, rad.
    pub phase_rad: f64,
    /// `(sin c, cos c)`.
    pub start: (f64, f64),
    /// `(sin(g l + c), cos(g l + c))` for the tether length `l` it is used with.
    pub end: (f64, f64),
}

impl SineWeight {
    /// The weight `sin(g s + c)` on a tether of length `l` (m), its end phases
    /// from `f64::sin_cos`.
    pub fn new(wavenumber_per_m: f64, phase_rad: f64, l: f64) -> Self {
        Self {
            wavenumber_per_m,
            phase_rad,
            start: phase_rad.sin_cos(),
            end: (wavenumber_per_m * l + phase_rad).sin_cos(),
        }
    }
}

impl Default for Atmosphere {
    /// Same as [`Atmosphere::vallado`].
    fn default() -> Self {
        Self::vallado()
    }
}

/// Modes processed per pass over the bands (per-mode state lives on the
/// stack). Even, so that an odd count can be padded to pairs in place.
const MODE_CHUNK: usize = 8;

/// `|x|` below which `F(x) = (x e^x - expm1 x) / x^2` is summed as a series.
const F_SERIES_MAX: f64 = 0.25;

/// `|z|^2` below which `G(z) = (e^z - 1 - z) / z^2` is summed as a series.
const G_SERIES_MAX2: f64 = 0.0625;

/// Taylor coefficients of `F(x) = ∫_0^1 u e^{xu} du = Σ x^n / (n! (n+2))`,
/// `n = 0..=12` (truncation error < 2e-19 for `|x| < 0.25`).
const F_COEF: [f64; 13] = [
    1.0 / 2.0,
    1.0 / 3.0,
    1.0 / 8.0,
    1.0 / 30.0,
    1.0 / 144.0,
    1.0 / 840.0,
    1.0 / 5_760.0,
    1.0 / 45_360.0,
    1.0 / 403_200.0,
    1.0 / 3_991_680.0,
    1.0 / 43_545_600.0,
    1.0 / 518_918_400.0,
    1.0 / 6_706_022_400.0,
];

/// Taylor coefficients of `G(z) = ∫_0^1 (1-u) e^{zu} du = Σ z^n / (n+2)!`,
/// `n = 0..=11` (truncation error < 1e-18 for `|z| < 0.25`).
const G_COEF: [f64; 12] = [
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

impl Atmosphere {
    /// Vallado's exponential atmosphere (Table 8-4, 0 to 1000 km and above),
    /// with scale factor 1.
    ///
    /// Chosen as the default because it is the standard, citable,
    /// solar-activity-free reference profile, spans the whole tethered
    /// satellite range (Shuttle orbit near 200-300 km down to a sub-satellite
    /// at ~100 km) with a single closed-form law per band, which is what makes
    /// the closed-form tether integrals possible. Use [`Atmosphere::with_scale`]
    /// to represent a denser or thinner atmosphere (solar activity) or to turn
    /// drag off.
    pub fn vallado() -> Self {
        let mut base = [0.0; N_BANDS];
        let mut rho0 = [0.0; N_BANDS];
        let mut inv_h = [0.0; N_BANDS];
        let mut rho_top = [0.0; N_BANDS];
        let mut down = [Expo::default(); N_BANDS];
        let mut up = [Expo::default(); N_BANDS];
        for (k, row) in VALLADO_TABLE_8_4.iter().enumerate() {
            base[k] = row[0] * 1e3;
            rho0[k] = row[1];
            inv_h[k] = 1.0 / (row[2] * 1e3);
        }
        for k in 0..N_BANDS - 1 {
            let x = (base[k + 1] - base[k]) * inv_h[k];
            rho_top[k] = rho0[k] * (-x).exp();
            down[k] = Expo::new(x);
            up[k] = Expo::new(-x);
        }
        Self {
            base,
            rho0,
            inv_h,
            rho_top,
            down,
            up,
            trig: TrigTable::new(),
            scale: 1.0,
        }
    }

    /// Returns the atmosphere with every density multiplied by `scale`
    /// (dimensionless, `>= 0`, finite). `scale = 0` turns drag off:
    /// [`Atmosphere::tether_integrals`] then returns exact zeros without any
    /// work.
    ///
    /// # Panics
    ///
    /// If `scale` is negative, infinite or NaN.
    #[must_use]
    pub fn with_scale(mut self, scale: f64) -> Self {
        assert!(
            scale >= 0.0 && scale.is_finite(),
            "atmosphere density scale must be finite and >= 0, got {scale}"
        );
        self.scale = scale;
        self
    }

    /// Density scale factor (dimensionless).
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Index of the band containing `h` (m): the last `k` with `base[k] <= h`,
    /// 0 below the first base or for NaN.
    #[inline]
    fn band_index(&self, h: f64) -> usize {
        self.base.partition_point(|&b| b <= h).saturating_sub(1)
    }

    /// Density (kg/m^3, including the scale factor) at geometric altitude
    /// `altitude_m` (m). Any finite altitude is valid: below 0 the lowest band
    /// is extrapolated (finite down to about −5000 km), above 1000 km the top
    /// band (underflows gracefully to 0). NaN gives NaN.
    #[inline]
    pub fn density(&self, altitude_m: f64) -> f64 {
        self.scale * self.exit_point(altitude_m).rho
    }

    /// Where a tether starting at `altitude_m` (m) starts in the table: its
    /// band and the (unscaled) density there, looked up once for every walk
    /// from that altitude (the drum exit's altitude is constant over a run).
    #[inline]
    pub fn exit_point(&self, altitude_m: f64) -> ExitPoint {
        let band = self.band_index(altitude_m);
        ExitPoint {
            altitude_m,
            band,
            rho: self.rho0[band] * (-(altitude_m - self.base[band]) * self.inv_h[band]).exp(),
        }
    }

    /// Calls `f` for each piece of `[0, l]` lying in one band, in order of
    /// increasing `s`. Complete band crossings use the precomputed factors, so
    /// only the first and the last piece cost an `expm1` each. Requires `l > 0`
    /// and finite inputs.
    #[inline(always)]
    fn for_each_piece(&self, start: &ExitPoint, kappa: f64, l: f64, mut f: impl FnMut(Piece)) {
        let h_exit = start.altitude_m;
        let mut k = start.band;
        let mut s_a = 0.0;
        let mut rho_a = 0.0;
        let mut first = true;
        // s where h(s) reaches an edge `drop` (m) below the exit. A start
        // exactly on the edge is s = 0 even when 1/kappa overflows (|kappa| <
        // 5.6e-309), so `crossing` is never NaN (finite `drop`, kappa != 0).
        let inv_kappa = 1.0 / kappa;
        let crossing = |drop: f64| if drop == 0.0 { 0.0 } else { drop * inv_kappa };
        loop {
            // Where h(s) leaves band k (downwards through its base, upwards
            // through its top), computed from h_exit so that errors do not
            // accumulate; the crossings are monotone in the band edge, so the
            // pieces have non-negative width.
            let exit = if kappa > 0.0 && k > 0 {
                crossing(h_exit - self.base[k])
            } else if kappa < 0.0 && k + 1 < N_BANDS {
                crossing(h_exit - self.base[k + 1])
            } else {
                f64::INFINITY
            };
            let last = exit >= l;
            let s_b = if last { l } else { exit };
            let w = s_b - s_a;
            let e = if !first && !last {
                if kappa > 0.0 {
                    self.down[k]
                } else {
                    self.up[k]
                }
            } else if !last {
                // First piece, ending on an edge where the density is known:
                // rho(0) = rho_end e^{-x}, so one expm1 gives both.
                let (e, exp_minus_x) = Expo::with_exp_minus(kappa * self.inv_h[k] * w);
                let rho_end = if kappa > 0.0 {
                    self.rho0[k]
                } else {
                    self.rho_top[k]
                };
                rho_a = rho_end * exp_minus_x;
                e
            } else {
                if first {
                    rho_a = start.rho;
                }
                Expo::new(kappa * self.inv_h[k] * w)
            };
            f(Piece {
                s_a,
                s_b,
                w,
                rho_a,
                e,
                last,
            });
            if last {
                return;
            }
            first = false;
            s_a = s_b;
            if kappa > 0.0 {
                k -= 1;
                rho_a = self.rho_top[k];
            } else {
                k += 1;
                rho_a = self.rho0[k];
            }
        }
    }

    /// Integrals of the density along a straight tether.
    ///
    /// The tether occupies `s` in `[0, l]` (m) with altitude
    /// `h(s) = h_exit - kappa * s` (`h_exit` in m at `s = 0`, `kappa = -dh/ds`
    /// dimensionless: `> 0` pointing down, `0` horizontal, `< 0` up). Writes
    ///
    /// * `out[0] = ∫_0^l rho(h(s)) ds` (kg/m^2),
    /// * `out[1] = ∫_0^l rho(h(s)) s ds` (kg/m),
    /// * `out[2 + k] = ∫_0^l rho(h(s)) sin(g_k s + c_k) ds` (kg/m^2) for each
    ///   `modes[k] = (g_k, c_k)` with `g_k` in 1/m and `c_k` in rad,
    ///
    /// all including the scale factor. Entries of `out` past `2 + modes.len()`
    /// are left untouched. The same as
    /// [`Atmosphere::tether_integrals_with_phases`] with the end phases of each
    /// mode evaluated here.
    ///
    /// Computed in closed form, band by band, with forms that avoid
    /// cancellation for small `kappa * l / H` and `g * l` (horizontal tethers,
    /// short tethers). In the tests `out[0]` and `out[1]` agree with
    /// composite Gauss–Legendre quadrature to better than 1e-14 relative, and
    /// the sine integrals to better than 1e-13 of `∫ rho |sin(g s + c)| ds`
    /// (their condition number; relative whenever the sine keeps its sign).
    /// A tether starting
    /// exactly on a band edge and sloping down (however slightly) is in the
    /// lower band for all `s > 0`.
    ///
    /// Valid input: `l >= 0` (m, up to ~1e6), finite `h_exit`, `kappa`, modes
    /// (results are finite as long as the tether stays above about −2000 km;
    /// designed for `|kappa| <= ~1.01`, `|g| l` up to ~1e3). `l == 0` gives
    /// zeros; a scale factor of 0 gives zeros without evaluating anything; a
    /// negative or NaN `l`, or non-finite `h_exit`/`kappa`, gives NaN; NaN in a
    /// mode gives NaN for that mode.
    ///
    /// # Panics
    ///
    /// If `out.len() < 2 + modes.len()`.
    pub fn tether_integrals(
        &self,
        h_exit: f64,
        kappa: f64,
        l: f64,
        modes: &[(f64, f64)],
        out: &mut [f64],
    ) {
        let n_out = 2 + modes.len();
        assert!(
            out.len() >= n_out,
            "tether_integrals: out has {} entries, needs 2 + {} modes",
            out.len(),
            modes.len()
        );
        let weight = |&(g, c): &(f64, f64)| SineWeight {
            wavenumber_per_m: g,
            phase_rad: c,
            start: self.trig.sin_cos(c),
            end: self.trig.sin_cos(g * l + c),
        };
        let mut weights = [SineWeight::new(0.0, 0.0, 0.0); MODE_CHUNK];
        let mut chunks = modes.chunks(MODE_CHUNK);
        let first = chunks.next().unwrap_or(&[]);
        for (w, m) in weights.iter_mut().zip(first) {
            *w = weight(m);
        }
        let exit = self.exit_point(h_exit);
        self.integrals_of_slice(&exit, kappa, l, &weights[..first.len()], out);
        // More than MODE_CHUNK modes: one more walk per chunk, its plain and
        // first-moment integrals (the same again) discarded.
        let mut done = 2 + first.len();
        let mut scratch = [0.0; 2 + MODE_CHUNK];
        for chunk in chunks {
            for (w, m) in weights.iter_mut().zip(chunk) {
                *w = weight(m);
            }
            let n = chunk.len();
            self.integrals_of_slice(&exit, kappa, l, &weights[..n], &mut scratch);
            out[done..done + n].copy_from_slice(&scratch[2..2 + n]);
            done += n;
        }
    }

    /// [`Atmosphere::tether_integrals_with_phases`] for a slice of up to
    /// [`MODE_CHUNK`] weights.
    fn integrals_of_slice(
        &self,
        exit: &ExitPoint,
        kappa: f64,
        l: f64,
        w: &[SineWeight],
        out: &mut [f64],
    ) -> f64 {
        let (e, k) = (exit, kappa);
        match w.len() {
            0 => self.tether_integrals_with_phases::<0>(e, k, l, &[], out),
            1 => self.tether_integrals_with_phases::<1>(e, k, l, &[w[0]], out),
            2 => self.tether_integrals_with_phases::<2>(e, k, l, &[w[0], w[1]], out),
            3 => self.tether_integrals_with_phases::<3>(e, k, l, &[w[0], w[1], w[2]], out),
            4 => self.tether_integrals_with_phases::<4>(e, k, l, &[w[0], w[1], w[2], w[3]], out),
            5 => {
                self.tether_integrals_with_phases::<5>(e, k, l, &std::array::from_fn(|i| w[i]), out)
            }
            6 => {
                self.tether_integrals_with_phases::<6>(e, k, l, &std::array::from_fn(|i| w[i]), out)
            }
            7 => {
                self.tether_integrals_with_phases::<7>(e, k, l, &std::array::from_fn(|i| w[i]), out)
            }
            8 => {
                self.tether_integrals_with_phases::<8>(e, k, l, &std::array::from_fn(|i| w[i]), out)
            }
            n => unreachable!("{n} weights in a chunk of {MODE_CHUNK}"),
        }
    }

    /// [`Atmosphere::tether_integrals`] with each of the `M` sine weights given
    /// as a [`SineWeight`] (its phases at both ends already evaluated),
    /// returning the density (kg/m^3, including the scale factor) at the far
    /// end `s = l`, `h(l) = h_exit - kappa l`: the last piece's own density law
    /// there, so the caller needs no separate [`Atmosphere::density`] (they
    /// agree except exactly on an edge crossed upwards, where this is the top
    /// of the lower band). `l == 0` returns [`Atmosphere::density`] at
    /// `h_exit`, scale 0 returns 0, invalid input NaN.
    ///
    /// Cost: one `expm1` per end piece (one in all for a tether inside a single
    /// band) and, per mode, one table-driven `sin_cos` per band edge crossed
    /// (none inside a single band). Modes go two at a time (SIMD-friendly), an
    /// odd last one alone. No allocation.
    ///
    /// # Panics
    ///
    /// If `out.len() < 2 + M`.
    #[inline(always)]
    pub fn tether_integrals_with_phases<const M: usize>(
        &self,
        exit: &ExitPoint,
        kappa: f64,
        l: f64,
        weights: &[SineWeight; M],
        out: &mut [f64],
    ) -> f64 {
        assert!(
            out.len() >= 2 + M,
            "tether_integrals: out has {} entries, needs 2 + {M} modes",
            out.len(),
        );
        let out = &mut out[..2 + M];
        let h_exit = exit.altitude_m;
        if self.scale == 0.0 {
            out.fill(0.0);
            return 0.0;
        }
        if l == 0.0 {
            out.fill(0.0);
            return self.scale * exit.rho;
        }
        if !(l > 0.0 && h_exit.is_finite() && kappa.is_finite()) {
            out.fill(f64::NAN);
            return f64::NAN;
        }
        let scale = self.scale;
        let (out01, out_modes) = out.split_at_mut(2);
        let mut state = ModeChunk::new(weights);
        let (mut i0, mut i1) = (0.0, 0.0);
        let mut rho_far = 0.0;
        self.for_each_piece(exit, kappa, l, |p| {
            // ∫_0^w e^{x t/w} dt = w E1(x);  ∫_0^w t e^{x t/w} dt = w^2 F(x).
            let rw = p.rho_a * p.w;
            i0 += rw * p.e.e1;
            i1 += rw * (p.s_a * p.e.e1 + p.w * p.e.f);
            state.add_piece(&p, &self.trig);
            if p.last {
                rho_far = p.rho_a * (1.0 + p.e.em);
            }
        });
        out01[0] = scale * i0;
        out01[1] = scale * i1;
        for (o, a) in out_modes.iter_mut().zip(&state.acc) {
            *o = scale * a;
        }
        scale * rho_far
    }
}

/// Evaluates `Σ coef[n] x^n` by Horner's rule.
#[inline(always)]
fn horner(coef: &[f64], x: f64) -> f64 {
    coef.iter().rev().fold(0.0, |acc, &c| acc * x + c)
}

/// `Im[P E1(z)]` for `z = x + i y_k`, `|z| < 1/4`, `P = cp_k + i sp_k`, for
/// each of `K` lanes at once (lane-wise, so the compiler can pack them):
/// `E1 = 1 + z G(z)` with `G(z) = Σ z^n / (n+2)!` by complex Horner.
#[inline(always)]
fn e1_series_im<const K: usize>(x: f64, y: [f64; K], sp: [f64; K], cp: [f64; K]) -> [f64; K] {
    let (mut gr, mut gi) = ([0.0; K], [0.0; K]);
    for &c in G_COEF.iter().rev() {
        for k in 0..K {
            let t = gr[k] * x - gi[k] * y[k] + c;
            gi[k] = gr[k] * y[k] + gi[k] * x;
            gr[k] = t;
        }
    }
    std::array::from_fn(|k| {
        let (er, ei) = (1.0 + (x * gr[k] - y[k] * gi[k]), x * gi[k] + y[k] * gr[k]);
        sp[k] * er + cp[k] * ei
    })
}

/// Running state of `M` sine integrals while walking the bands: wavenumber
/// and phase at `s = 0`, `sin`/`cos` of the phase at the current piece start
/// and at the far end, and the accumulated integral.
struct ModeChunk<const M: usize> {
    g: [f64; M],
    c: [f64; M],
    sin_p: [f64; M],
    cos_p: [f64; M],
    sin_end: [f64; M],
    cos_end: [f64; M],
    acc: [f64; M],
}

impl<const M: usize> ModeChunk<M> {
    /// State at `s = 0`.
    #[inline(always)]
    fn new(weights: &[SineWeight; M]) -> Self {
        Self {
            g: weights.map(|w| w.wavenumber_per_m),
            c: weights.map(|w| w.phase_rad),
            sin_p: weights.map(|w| w.start.0),
            cos_p: weights.map(|w| w.start.1),
            sin_end: weights.map(|w| w.end.0),
            cos_end: weights.map(|w| w.end.1),
            acc: [0.0; M],
        }
    }

    /// Adds `rho_a ∫_0^w e^{x t / w} sin(phi + g t) dt` for every mode, then
    /// moves the phases to the piece's end: the far end's given phase for the
    /// last piece, else `g s_b + c` by the table. Modes go two at a time
    /// through lane-wise code that the compiler packs into SIMD registers, an
    /// odd last one alone through the same code.
    #[inline(always)]
    fn add_piece(&mut self, p: &Piece, trig: &TrigTable) {
        let mut j = 0;
        while j + 1 < M {
            self.add_lanes::<2>(j, p, trig);
            j += 2;
        }
        if M % 2 == 1 {
            self.add_lanes::<1>(M - 1, p, trig);
        }
    }

    /// [`ModeChunk::add_piece`] for the `K` modes from `j` on.
    ///
    /// With `z = x + i y`, `y = g w`, `P = e^{i phi}`, `P' = e^{i (phi + y)}`
    /// the integral is `rho_a w Im[P E1(z)] = rho_a w Im[(e^x P' - P) / z]`.
    /// For `|z| >= 1/4` the second form loses at most a factor ~10 to
    /// cancellation (`|e^z - 1| >= 0.22` there, and `P`, `P'` are each within
    /// about 1 ulp); for `|z| < 1/4`, `E1 = 1 + z G(z)` with `G` from its
    /// Taylor series keeps full relative precision (e.g. `Im E1 ≈ y/2`) and
    /// needs `P` alone.
    #[inline(always)]
    fn add_lanes<const K: usize>(&mut self, j: usize, p: &Piece, trig: &TrigTable) {
        let (w, x) = (p.w, p.e.x);
        let ex = 1.0 + p.e.em;
        let rw = p.rho_a * w;
        let x2 = x * x;
        let lane = |a: &[f64; M]| -> [f64; K] { std::array::from_fn(|i| a[j + i]) };
        let g = lane(&self.g);
        let y: [f64; K] = std::array::from_fn(|i| g[i] * w);
        let (sp1, cp1) = if p.last {
            (lane(&self.sin_end), lane(&self.cos_end))
        } else {
            let c = lane(&self.c);
            trig.sin_cos_n::<K>(std::array::from_fn(|i| g[i] * p.s_b + c[i]))
        };
        let (sp, cp) = (lane(&self.sin_p), lane(&self.cos_p));
        let r2: [f64; K] = std::array::from_fn(|i| x2 + y[i] * y[i]);
        // Im[(e^x P' - P) (x - i y)] / |z|^2.
        let direct = |i: usize| {
            let dr = ex * cp1[i] - cp[i];
            let di = ex * sp1[i] - sp[i];
            (di * x - dr * y[i]) * (rw / r2[i])
        };
        let add: [f64; K] = if r2.iter().all(|&r| r >= G_SERIES_MAX2) {
            std::array::from_fn(direct)
        } else if r2.iter().all(|&r| r < G_SERIES_MAX2) {
            e1_series_im(x, y, sp, cp).map(|v| rw * v)
        } else {
            std::array::from_fn(|i| {
                if r2[i] < G_SERIES_MAX2 {
                    rw * e1_series_im(x, [y[i]], [sp[i]], [cp[i]])[0]
                } else {
                    direct(i)
                }
            })
        };
        for (acc, a) in self.acc[j..j + K].iter_mut().zip(add) {
            *acc += a;
        }
        self.sin_p[j..j + K].copy_from_slice(&sp1);
        self.cos_p[j..j + K].copy_from_slice(&cp1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// P_n(z) and P_n′(z) by the three-term recurrence (test only).
    fn legendre(n: usize, z: f64) -> (f64, f64) {
        let (mut p0, mut p1) = (1.0, z);
        for k in 2..=n {
            let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
            p0 = p1;
            p1 = p2;
        }
        (p1, n as f64 * (z * p1 - p0) / (z * z - 1.0))
    }

    /// Gauss–Legendre nodes and weights on [-1, 1] (Newton on P_n; test only).
    fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut x = vec![0.0; n];
        let mut w = vec![0.0; n];
        for i in 0..n {
            let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            loop {
                let (p, dp) = legendre(n, z);
                let dz = p / dp;
                z -= dz;
                if dz.abs() < 1e-16 {
                    // The derivative at the converged node for the weight.
                    let (_, dp) = legendre(n, z);
                    x[i] = z;
                    w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
                    break;
                }
            }
        }
        (x, w)
    }

    /// Reference values by composite 12-point Gauss–Legendre quadrature of
    /// `density(h_exit - kappa s) * f(s)`, split at every band-edge crossing
    /// (found independently of the implementation: every base altitude is
    /// tried), with panels short enough that the exponent and the phase change
    /// by at most 0.5 per panel. Returns (values, L1 norms ∫ rho |f|).
    fn reference(
        atm: &Atmosphere,
        h_exit: f64,
        kappa: f64,
        l: f64,
        modes: &[(f64, f64)],
    ) -> (Vec<f64>, Vec<f64>) {
        let (gx, gw) = gauss_legendre(12);
        let mut cuts = vec![0.0, l];
        if kappa != 0.0 {
            for row in VALLADO_TABLE_8_4.iter().skip(1) {
                let s = (h_exit - row[0] * 1e3) / kappa;
                if s > 0.0 && s < l {
                    cuts.push(s);
                }
            }
        }
        cuts.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let gmax = modes.iter().fold(0.0f64, |m, &(g, _)| m.max(g.abs()));
        let n = 2 + modes.len();
        let mut val = vec![0.0; n];
        let mut l1 = vec![0.0; n];
        for piece in cuts.windows(2) {
            let (a, b) = (piece[0], piece[1]);
            let width = b - a;
            if width <= 0.0 {
                continue;
            }
            // 1/H <= 1/5382 m for every band of the table.
            let rate = kappa.abs() / 5382.0 + gmax;
            let panels = ((rate * width / 0.5).ceil() as usize).max(1);
            let hp = width / panels as f64;
            for p in 0..panels {
                let mid = a + (p as f64 + 0.5) * hp;
                for (xi, wi) in gx.iter().zip(&gw) {
                    let s = mid + 0.5 * hp * xi;
                    let r = atm.density(h_exit - kappa * s) * 0.5 * hp * wi;
                    val[0] += r;
                    l1[0] += r;
                    val[1] += r * s;
                    l1[1] += r * s;
                    for (k, &(g, c)) in modes.iter().enumerate() {
                        let f = (g * s + c).sin();
                        val[2 + k] += r * f;
                        l1[2 + k] += r * f.abs();
                    }
                }
            }
        }
        (val, l1)
    }

    /// Checks the closed form against the reference: relative 1e-10 for
    /// out[0], out[1]; for the sine integrals |err| <= 1e-10 * ∫ rho |sin|
    /// (their condition number), which is 1e-10 relative whenever the
    /// integrand does not change sign. Returns the worst error ratio seen for
    /// out[0..2] and for the sine integrals.
    fn check(atm: &Atmosphere, h_exit: f64, kappa: f64, l: f64, modes: &[(f64, f64)]) -> [f64; 2] {
        let mut out = vec![0.0; 2 + modes.len()];
        atm.tether_integrals(h_exit, kappa, l, modes, &mut out);
        let (val, l1) = reference(atm, h_exit, kappa, l, modes);
        let mut worst = [0.0f64; 2];
        for k in 0..out.len() {
            if l1[k] == 0.0 {
                // sin(0 s + 0) == 0: the closed form must give 0 too.
                assert_eq!(out[k], 0.0, "out[{k}] for an identically zero integrand");
                continue;
            }
            let err = (out[k] - val[k]).abs() / l1[k];
            assert!(
                err <= 1e-10,
                "h_exit={h_exit} kappa={kappa} l={l} modes={modes:?}: out[{k}]={} ref={} \
                 (rel. to L1 {err:e})",
                out[k],
                val[k]
            );
            let w = &mut worst[usize::from(k >= 2)];
            *w = w.max(err);
        }
        worst
    }

    /// Modes used in the fixed cases: wavenumbers in the stated range
    /// 1e-5..3e-4 1/m, including pi/l-like values, with assorted phases.
    const MODES: [(f64, f64); 4] = [(1e-5, 0.0), (3.1416e-5, 0.3), (1.2e-4, -1.2), (3e-4, 2.5)];

    const LENGTHS: [f64; 6] = [1.0, 10.0, 300.0, 1e3, 1e4, 1e5];

    #[test]
    fn density_at_band_bases_is_tabulated() {
        let atm = Atmosphere::vallado();
        // Spot values typed from Vallado Table 8-4 as transcribed in
        // SatelliteToolboxAtmosphericModels.jl and AstroLib getDensityParams.m.
        assert_eq!(atm.density(0.0), 1.225);
        assert_eq!(atm.density(25e3), 3.899e-2);
        assert_eq!(atm.density(150e3), 2.070e-9);
        assert_eq!(atm.density(400e3), 3.725e-12);
        assert_eq!(atm.density(1000e3), 3.019e-15);
        for row in VALLADO_TABLE_8_4 {
            assert_eq!(atm.density(row[0] * 1e3), row[1], "base {} km", row[0]);
            // One scale height above the base the density is rho0 / e
            // (bands are at least 5 km thick and H >= 5.382 km, so this
            // stays in the band only for the thick ones; check those).
            let next = VALLADO_TABLE_8_4
                .iter()
                .find(|r| r[0] > row[0])
                .map_or(f64::INFINITY, |r| r[0]);
            if row[0] + row[2] < next {
                let d = atm.density((row[0] + row[2]) * 1e3);
                let expect = row[1] / std::f64::consts::E;
                assert!((d / expect - 1.0).abs() < 1e-14, "base {} km", row[0]);
            }
        }
        // Below 0 km band 0 is extrapolated: 1.225 e^{+1} one scale height down.
        let d = atm.density(-7249.0);
        assert!((d / (1.225 * std::f64::consts::E) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn band_edges_jump_by_at_most_the_documented_amount() {
        let atm = Atmosphere::vallado();
        for k in 1..N_BANDS {
            let edge = atm.base[k];
            let below = atm.density(edge * (1.0 - 1e-15) - 1e-9);
            let above = atm.density(edge);
            let jump = above / below - 1.0;
            // Largest jump, computed from the table: +0.1362 % at 25 km; all
            // other edges are below 0.0096 % (80 km). See module docs.
            let bound = if edge == 25e3 { 1.4e-3 } else { 1.0e-4 };
            assert!(jump.abs() < bound, "edge {edge} m: jump {jump:e}");
        }
    }

    #[test]
    fn density_decreases_over_every_100_m_step() {
        let atm = Atmosphere::vallado();
        // 100 m is > 0.14 % of the smallest scale height... i.e. the decay
        // over 100 m (>= 100/268000 = 0.037 % in the top band) exceeds every
        // upward jump at an edge (<= 0.0008 % above 150 km, 0.14 % at 25 km
        // where H = 6.3 km gives a 1.6 % decay). Grid plus points straddling
        // every edge.
        let mut h = -10e3;
        while h < 1.5e6 {
            assert!(atm.density(h + 100.0) < atm.density(h), "h = {h}");
            h += 37.0;
        }
        for k in 1..N_BANDS {
            let e = atm.base[k];
            for off in [1e-6, 1.0, 50.0, 99.9] {
                assert!(
                    atm.density(e - off + 100.0) < atm.density(e - off),
                    "edge {e}, {off}"
                );
            }
            // Strictly decreasing inside each band, up to the edge.
            assert!(atm.density(e - 1.0) < atm.density(e - 2.0));
            assert!(atm.density(e + 2.0) < atm.density(e + 1.0));
        }
    }

    #[test]
    fn integrals_downward_tethers() {
        let atm = Atmosphere::vallado();
        // 230 km -> 130 km crosses 5 bands; 160 km at 1.01 crosses 11 edges
        // (150..60 km); 50 km -> -50 km crosses 40, 30, 25 and 0 km.
        for &(h, kappa) in &[
            (230e3, 1.0),
            (160e3, 1.01),
            (50e3, 1.0),
            (300e3, 0.37),
            (1.05e6, 1.0),
        ] {
            for &l in &LENGTHS {
                check(&atm, h, kappa, l, &MODES);
            }
        }
    }

    #[test]
    fn integrals_horizontal_tethers() {
        let atm = Atmosphere::vallado();
        // kappa = 0 and +-1e-12 (|b| l ~ 1e-15: the series branch), at a
        // generic altitude, 1 um above a band base (kappa = 1e-7 crosses it
        // after 10 m), and below ground.
        for &h in &[250e3 + 3.7, 200e3 + 1e-6, 137.5e3, -3e3, 2e6] {
            for &kappa in &[0.0, 1e-12, -1e-12, 1e-7] {
                for &l in &LENGTHS {
                    check(&atm, h, kappa, l, &MODES);
                }
            }
        }
    }

    #[test]
    fn horizontal_tether_matches_analytic_integrals() {
        // kappa = 0: rho is constant (density at 300 km, Table 8-4 base:
        // 2.418e-11), so I0 = rho l, I1 = rho l^2 / 2 and, for c = 0,
        // ∫_0^l sin(g s) ds = (1 - cos g l)/g = 2 sin^2(g l / 2) / g, evaluated
        // here without cancellation. g l spans 1e-9..30, including values
        // around the series/direct switch |z| = g l = 1/4.
        let atm = Atmosphere::vallado();
        let rho = 2.418e-11;
        let g = 1e-4;
        let mut out = [0.0; 3];
        let mut gl = 1e-9;
        while gl < 30.0 {
            for f in [0.999_999, 1.0, 1.000_001] {
                let l = gl * f / g;
                atm.tether_integrals(300e3, 0.0, l, &[(g, 0.0)], &mut out);
                let sh = (0.5 * g * l).sin();
                let exact = [rho * l, 0.5 * rho * l * l, 2.0 * rho * sh * sh / g];
                for k in 0..3 {
                    let rel = (out[k] / exact[k] - 1.0).abs();
                    assert!(rel < 2e-14, "g l = {}: out[{k}] rel. error {rel:e}", g * l);
                }
            }
            gl *= if (0.2..0.3).contains(&gl) { 1.01 } else { 1.7 };
        }
    }

    #[test]
    fn nan_or_huge_mode_parameters() {
        // A NaN mode gives NaN for that mode only (its pair partner is fine);
        // a phase beyond the table range (|c| > 2e4) uses libm and still
        // matches the reference.
        let atm = Atmosphere::vallado();
        let mut out = [0.0; 5];
        let modes = [(1e-4, 0.0), (f64::NAN, 0.0), (2e-4, f64::INFINITY)];
        atm.tether_integrals(230e3, 1.0, 1e5, &modes, &mut out);
        assert!(out[0] > 0.0 && out[1] > 0.0 && out[2].is_finite());
        assert!(out[3].is_nan() && out[4].is_nan());
        check(
            &atm,
            230e3,
            1.0,
            1e5,
            &[(1e-4, 3e4), (2e-4, -2.5e4), (3e-5, 0.0)],
        );
    }

    #[test]
    fn tether_starting_exactly_on_a_band_edge() {
        // h(s) = 250 km - 1e-12 s is below 250 km for every s > 0, so the whole
        // tether is in the 200-250 km band (evaluated at its top), even though
        // 250e3 - 1e-12 rounds to 250e3 in f64. Going up it stays in the
        // 250-300 km band whose base density is 7.248e-11 (Table 8-4).
        let atm = Atmosphere::vallado();
        let mut out = [0.0; 2];
        atm.tether_integrals(250e3, 1e-12, 1.0, &[], &mut out);
        assert!((out[0] / atm.rho_top[16] - 1.0).abs() < 1e-15);
        assert!(
            (out[0] / 7.248e-11 - 1.0).abs() > 1e-5,
            "must not use the upper band"
        );
        atm.tether_integrals(250e3, -1e-12, 1.0, &[], &mut out);
        assert!((out[0] / 7.248e-11 - 1.0).abs() < 1e-15);
        assert!((out[1] / (0.5 * 7.248e-11) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn integrals_upward_tethers() {
        let atm = Atmosphere::vallado();
        // 200 -> 300 km; 950 km up through the top edge; -20 km up through
        // 0..60 km; steep and shallow.
        for &(h, kappa) in &[(200e3, -1.0), (950e3, -1.01), (-20e3, -0.8), (120e3, -0.05)] {
            for &l in &LENGTHS {
                check(&atm, h, kappa, l, &MODES);
            }
        }
    }

    #[test]
    fn integrals_many_modes_and_large_phases() {
        let atm = Atmosphere::vallado();
        // 11 modes exercises the second pass over the bands (chunks of 8);
        // harmonics k*pi/l of a 100 km tether plus large phase offsets.
        let modes: Vec<(f64, f64)> = (1..=11)
            .map(|k| (k as f64 * std::f64::consts::PI / 1e5, 0.7 * k as f64 - 3.0))
            .collect();
        for &(h, kappa) in &[(230e3, 1.0), (160e3, -1.0), (300e3, 0.0)] {
            check(&atm, h, kappa, 1e5, &modes);
            check(&atm, h, kappa, 2.5e4, &modes);
        }
        check(&atm, 230e3, 1.0, 1e5, &[(0.0, 0.0), (-2e-4, 1e3)]);
    }

    #[test]
    fn integrals_random_property() {
        // xorshift64* so the test needs no dependency; fixed seed.
        let mut uniform = crate::trig::test_uniform(0x9E37_79B9_7F4A_7C15);
        let atm = Atmosphere::vallado();
        let mut worst = [0.0f64; 2];
        for _ in 0..3000 {
            let h = -10e3 + 1.21e6 * uniform();
            let kappa = match (uniform() * 6.0) as u32 {
                0 => 0.0,
                1 => (uniform() - 0.5) * 2e-12,
                _ => (uniform() - 0.5) * 2.02,
            };
            let l = 10f64.powf(5.0 * uniform());
            let n_modes = 1 + (uniform() * 8.0) as usize;
            let modes: Vec<(f64, f64)> = (0..n_modes)
                .map(|_| {
                    let g = 1e-5 * 30f64.powf(uniform());
                    (g, (uniform() - 0.5) * 2.0 * std::f64::consts::PI)
                })
                .collect();
            let w = check(&atm, h, kappa, l, &modes);
            worst = [worst[0].max(w[0]), worst[1].max(w[1])];
        }
        eprintln!(
            "random property: worst relative error of I0, I1 {:e}; of sine integrals / L1 {:e}",
            worst[0], worst[1]
        );
    }

    #[test]
    fn given_end_phases_and_the_far_end_density() {
        // `tether_integrals_with_phases` with end phases from libm equals the
        // (g, c) form (which evaluates them with the table), and returns the
        // density at h(l) = h_exit - kappa l: the model's satellite density.
        let mut uniform = crate::trig::test_uniform(0x005E_ED0F_FA4E);
        let atm = Atmosphere::vallado().with_scale(1.7);
        for i in 0..2000 {
            let h = -10e3 + 1.21e6 * uniform();
            let kappa = if i % 7 == 0 {
                0.0
            } else {
                (uniform() - 0.5) * 2.02
            };
            let l = 10f64.powf(5.0 * uniform());
            let modes: Vec<(f64, f64)> = (0..1 + i % 8)
                .map(|_| (1e-5 * 30f64.powf(uniform()), (uniform() - 0.5) * 6.0))
                .collect();
            let weights: Vec<SineWeight> = modes
                .iter()
                .map(|&(g, c)| SineWeight::new(g, c, l))
                .collect();
            let mut a = vec![0.0; 2 + modes.len()];
            let mut b = a.clone();
            atm.tether_integrals(h, kappa, l, &modes, &mut a);
            let far = atm.integrals_of_slice(&atm.exit_point(h), kappa, l, &weights, &mut b);
            let (_, l1) = reference(&atm, h, kappa, l, &modes);
            for k in 0..a.len() {
                assert!(
                    (a[k] - b[k]).abs() <= 1e-13 * l1[k],
                    "{h} {kappa} {l}: out[{k}] {} vs {}",
                    a[k],
                    b[k]
                );
            }
            let h_far = h - kappa * l;
            let edge_above = atm.base.iter().any(|&e| (e - h_far).abs() < 1e-3);
            if !edge_above {
                let rel = far / atm.density(h_far) - 1.0;
                assert!(
                    rel.abs() < 1e-13,
                    "{h} {kappa} {l}: far-end density {rel:e}"
                );
            }
        }
        let w = [SineWeight::new(1e-4, 0.3, 0.0)];
        let mut out = [1.0; 3];
        assert_eq!(
            atm.tether_integrals_with_phases(&atm.exit_point(2e5), 1.0, 0.0, &w, &mut out),
            atm.density(2e5)
        );
        assert_eq!(out, [0.0; 3]);
        let off = atm.clone().with_scale(0.0);
        assert_eq!(
            off.tether_integrals_with_phases(&off.exit_point(2e5), 1.0, 1e3, &w, &mut out),
            0.0
        );
        assert!(atm
            .tether_integrals_with_phases(&atm.exit_point(2e5), f64::NAN, 1e3, &w, &mut out)
            .is_nan());
    }

    #[test]
    fn reversed_tether_gives_mirrored_integrals() {
        // Walking the same tether from the other end: s' = l - s, so
        // I0' = I0, I1' = l I0 - I1, and mode (g, c) becomes (-g, g l + c).
        let atm = Atmosphere::vallado();
        for &(h, kappa, l) in &[(230e3, 1.0, 1e5), (160e3, -0.6, 7e4), (40e3, 0.9, 9e4)] {
            let modes = [(2e-5, 0.1), (1.5e-4, -0.4)];
            let rev = [(-2e-5, 2e-5 * l + 0.1), (-1.5e-4, 1.5e-4 * l - 0.4)];
            let mut a = [0.0; 4];
            let mut b = [0.0; 4];
            atm.tether_integrals(h, kappa, l, &modes, &mut a);
            atm.tether_integrals(h - kappa * l, -kappa, l, &rev, &mut b);
            assert!((b[0] / a[0] - 1.0).abs() < 1e-12);
            assert!((b[1] / (l * a[0] - a[1]) - 1.0).abs() < 1e-12);
            for k in 2..4 {
                assert!(
                    (b[k] - a[k]).abs() < 1e-12 * a[0],
                    "{k}: {} vs {}",
                    a[k],
                    b[k]
                );
            }
        }
    }

    #[test]
    fn scale_zero_gives_exact_zeros_and_scale_is_linear() {
        let atm = Atmosphere::vallado();
        let off = atm.clone().with_scale(0.0);
        let mut out = [1.0; 5];
        off.tether_integrals(230e3, 1.0, 1e5, &MODES[..3], &mut out);
        assert_eq!(out, [0.0; 5]);
        assert_eq!(off.density(200e3), 0.0);
        let mut one = [0.0; 6];
        let mut two = [0.0; 6];
        atm.tether_integrals(230e3, 1.0, 1e5, &MODES, &mut one);
        atm.clone()
            .with_scale(2.5)
            .tether_integrals(230e3, 1.0, 1e5, &MODES, &mut two);
        for k in 0..6 {
            assert_eq!(two[k], 2.5 * one[k]);
        }
        assert_eq!(
            atm.clone().with_scale(2.5).density(2e5),
            2.5 * atm.density(2e5)
        );
    }

    #[test]
    #[should_panic(expected = "scale")]
    fn negative_scale_panics() {
        let _ = Atmosphere::vallado().with_scale(-1.0);
    }

    #[test]
    #[should_panic(expected = "out has")]
    fn short_output_panics() {
        let mut out = [0.0; 3];
        Atmosphere::vallado().tether_integrals(2e5, 1.0, 1e3, &MODES[..2], &mut out);
    }

    #[test]
    fn degenerate_inputs() {
        let atm = Atmosphere::vallado();
        let mut out = [7.0; 5];
        atm.tether_integrals(2e5, 1.0, 0.0, &MODES[..2], &mut out);
        assert_eq!(out[..4], [0.0; 4]);
        assert_eq!(out[4], 7.0, "entries past 2 + modes untouched");
        for (h, kappa, l) in [
            (f64::NAN, 1.0, 1e3),
            (2e5, f64::NAN, 1e3),
            (2e5, 1.0, f64::NAN),
            (2e5, 1.0, -1.0),
        ] {
            atm.tether_integrals(h, kappa, l, &MODES[..2], &mut out);
            assert!(out[..4].iter().all(|v| v.is_nan()), "{h} {kappa} {l}");
        }
        assert!(atm.density(f64::NAN).is_nan());
        atm.tether_integrals(2e5, 1.0, 1e3, &[], &mut out[..2]);
        assert!(out[0] > 0.0 && out[1] > 0.0);
    }

    /// Timing (prints ns per call, minimum over 50 runs of 20 000 calls):
    /// `cargo test --release -- --ignored --nocapture timing`.
    #[test]
    #[ignore]
    fn timing_tether_integrals() {
        use std::hint::black_box;
        let atm = Atmosphere::vallado();
        // First three harmonics pi k / l of a 100 km tether.
        let modes = [(3.1416e-5, 0.0), (6.2832e-5, 0.0), (9.4248e-5, 0.0)];
        type Case<'a> = (&'a str, f64, f64, &'a [(f64, f64)]);
        let cases: [Case<'_>; 4] = [
            ("230 -> 130 km (5 bands), 3 modes", 230e3, 1.0, &modes),
            ("230 -> 130 km (5 bands), 0 modes", 230e3, 1.0, &[]),
            ("horizontal at 230 km, 3 modes", 230e3, 0.0, &modes),
            ("160 -> 60 km (10 bands), 3 modes", 160e3, 1.0, &modes),
        ];
        for (name, h0, kappa, m) in cases {
            let mut out = [0.0; 5];
            let mut best = f64::INFINITY;
            let mut sum = 0.0;
            for _ in 0..50 {
                let n = 20_000;
                let t = std::time::Instant::now();
                for i in 0..n {
                    // Jittered exit altitude so nothing is hoisted.
                    let h = h0 + (i & 255) as f64 * 0.1;
                    atm.tether_integrals(
                        black_box(h),
                        black_box(kappa),
                        1e5,
                        black_box(m),
                        &mut out,
                    );
                    sum += black_box(out[0]);
                }
                best = best.min(t.elapsed().as_nanos() as f64 / n as f64);
            }
            black_box(sum);
            eprintln!("tether_integrals {name}: {best:.1} ns/call");
        }
    }
}
