//! The equations of motion of the Banerjee–Kane retrieval model (paper Sec. III, corrected; the
//! derivation is in `docs/model.md`): constants precomputed from [`Params`], the right-hand side
//! in physical state variables, the tensions at both tether ends, the torque law and the thrust
//! laws.
//!
//! The state vector (physical, SI) is laid out by [`StateLayout`].

use crate::atmosphere::{Atmosphere, ExitPoint, SineWeight};
use crate::params::{GravityModel, Params, TensionModel, TensionStation};
use crate::state::StateLayout;
use crate::trig::TrigTable;

/// Gauss–Legendre order used along the tether for inverse-square gravity.
const GL_N: usize = 8;

/// Relative margin of [`Model::satellite_altitude_floor_m`] below the exact lower bound: 10⁻¹²
/// of the orbit radius (about 7 µm), some 500 times the rounding of the altitude formula.
const ALTITUDE_FLOOR_SLACK: f64 = 1e-12;
/// Largest ν.
const MAXM: usize = crate::params::MAX_MODES;
/// Size of the (u₁, q̇) system for the largest ν.
const MAXN: usize = MAXM + 1;

/// Which latching controls are on. Changes only at located events.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Latches {
    /// In-plane side thruster firing.
    pub inplane: bool,
    /// Out-of-plane side thruster firing.
    pub outofplane: bool,
    /// Tether-aligned thruster firing and terminal reel-in active since the switch.
    pub axial: Option<AxialLatch>,
    /// Drum brake holding the reel at the tether end (u₁ ≡ 0, ℓ = L).
    pub brake: bool,
    /// The piece of each side thruster's law (in-plane, out-of-plane) in use until the next
    /// restart; [`SidePiece::Whole`] evaluates the clamp and |F| as they are.
    pub side_pieces: [SidePiece; 2],
}

/// A smooth piece of a side thruster's force law. With demand d and limit L the law
/// F = clamp(d, −L, L) and its impulse rate |F| have kinks at d = −L, 0 and L; on each of the
/// four pieces between them both are smooth (constant or linear in d). The run's driver holds
/// one piece between two restarts and moves to the next one at the located kink (docs/model.md
/// §4), so that no integration step sees a kink: a step that runs past one evaluates the
/// piece's formula beyond it (F = d past the clamp), which the located crossing then cuts off.
/// `Whole` (the default) is the law with its kinks, for callers that do not locate them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SidePiece {
    /// The whole law: F = clamp(d, −L, L), impulse rate |F|.
    #[default]
    Whole,
    /// d ≤ −L: F = −L, impulse rate L.
    Low,
    /// −L ≤ d ≤ 0: F = d, impulse rate −d.
    Negative,
    /// 0 ≤ d ≤ L: F = d, impulse rate d.
    Positive,
    /// d ≥ L: F = L, impulse rate L.
    High,
}

impl SidePiece {
    /// The four pieces in the order of d; kink k (at −L, 0, L for k = 0, 1, 2) lies between
    /// `ORDERED[k]` and `ORDERED[k + 1]`.
    pub const ORDERED: [SidePiece; 4] = [
        SidePiece::Low,
        SidePiece::Negative,
        SidePiece::Positive,
        SidePiece::High,
    ];

    /// The force F [N] and impulse rate [N] of this piece for demand `d` [N] and limit `limit` [N].
    #[inline(always)]
    pub fn force_and_rate(self, d: f64, limit: f64) -> (f64, f64) {
        match self {
            SidePiece::Whole => {
                let f = d.clamp(-limit, limit);
                (f, f.abs())
            }
            SidePiece::Low => (-limit, limit),
            SidePiece::Negative => (d, -d),
            SidePiece::Positive => (d, d),
            SidePiece::High => (limit, limit),
        }
    }

    /// The demands [N] at which the law has its kinks: −limit, 0, +limit. Kink k lies between
    /// `ORDERED[k]` and `ORDERED[k + 1]`; the event functions are d minus these.
    pub fn kinks(limit: f64) -> [f64; 3] {
        [-limit, 0.0, limit]
    }

    /// The two pieces (below, above) that meet at the kink `d` sits exactly on; `None` off the
    /// kinks.
    pub fn meeting_at(d: f64, limit: f64) -> Option<(SidePiece, SidePiece)> {
        let k = Self::kinks(limit).iter().position(|&kink| kink == d)?;
        Some((Self::ORDERED[k], Self::ORDERED[k + 1]))
    }

    /// The piece whose open interval holds `d`; `None` on a kink (d = −L, 0 or L exactly) or
    /// for a NaN d.
    pub fn containing(d: f64, limit: f64) -> Option<SidePiece> {
        if d < -limit {
            Some(SidePiece::Low)
        } else if d > -limit && d < 0.0 {
            Some(SidePiece::Negative)
        } else if d > 0.0 && d < limit {
            Some(SidePiece::Positive)
        } else if d > limit {
            Some(SidePiece::High)
        } else {
            None
        }
    }
}

/// When the tether-aligned thruster latched on: the terminal reel-in starts from here.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxialLatch {
    /// Time of the switch [s].
    pub since_s: f64,
    /// Deployed length at the switch [m].
    pub length_m: f64,
}

/// Everything the right-hand side knows besides the state: quantities for outputs and events.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Outputs {
    /// Tension at the drum exit by momentum balance [N].
    pub tension_exit_n: f64,
    /// Tension at the satellite by momentum balance [N].
    pub tension_sat_n: f64,
    /// Tension at the drum exit from the modal strain [N].
    pub tension_exit_modal_n: f64,
    /// Tension at the satellite from the modal strain [N].
    pub tension_sat_modal_n: f64,
    /// In-plane side force F₁ along b₁ [N].
    pub thrust_inplane_n: f64,
    /// Out-of-plane side force F₂ along b₂ [N].
    pub thrust_outofplane_n: f64,
    /// Tether-aligned thrust τ along b₃ [N].
    pub thrust_axial_n: f64,
    /// The in-plane law's demand before the ±`thrusters.side_limit_n` clamp [N] (0 while the
    /// thruster is off): where it crosses −limit, 0 and +limit, F₁ or |F₁| has a kink
    /// (the events `InplaneDemandLow`, `…Zero`, `…High` of `simulate::Event`).
    pub thrust_inplane_demand_n: f64,
    /// The out-of-plane law's demand before the clamp [N] (0 while the thruster is off).
    pub thrust_outofplane_demand_n: f64,
    /// Commanded length ℓ_c [m].
    pub commanded_length_m: f64,
    /// Drum force T_c/r [N] (negative reels in).
    pub drum_force_n: f64,
    /// Distance drum exit to satellite y(L) [m] (stretched).
    pub distance_m: f64,
    /// Outward load carried by the drum brake [N] (0 when the brake is off): the force that
    /// keeps u̇₁ = 0; negative when the torque law pulls in harder than the tether pulls out.
    pub brake_force_n: f64,
    /// Altitude of the satellite above the spherical Earth of radius `orbit.earth_radius_m` [m].
    pub satellite_altitude_m: f64,
}

/// The thrust laws' forces at one point [N] ([`Model::thrust_laws`]).
#[derive(Debug, Clone, Copy)]
struct ThrustLaws {
    /// In-plane side force F₁.
    f1: f64,
    /// Out-of-plane side force F₂.
    f2: f64,
    /// Tether-aligned thrust τ.
    tau: f64,
    /// The side laws' demands before the clamp (F₁, F₂ unclamped).
    demand: [f64; 2],
    /// The side thrusters' impulse rates |F₁|, |F₂| as their pieces give them.
    impulse_rates: [f64; 2],
}

/// What an impulsive drum stop did to the state ([`Model::apply_drum_stop`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrumStop {
    /// Reel rate u₁ just before the stop [m/s].
    pub reel_rate_m_per_s: f64,
    /// Effective mass at the drum 1/(M⁻¹)₀₀ [kg]: the reel, the wound tether and the part of
    /// the deployed tether and satellite that the free modes do not carry on.
    pub effective_mass_kg: f64,
    /// Impulse of the brake on the reel coordinate [N·s] (negative: it stops a pay-out).
    pub impulse_n_s: f64,
    /// Kinetic energy of the axial motion lost in the brake [J] = ½·m_eff·u₁².
    pub energy_lost_j: f64,
}

/// Sines and cosines of the attitude angles: sin α, cos α, sin β, cos β and c = cos α cos β.
#[derive(Clone, Copy)]
struct Attitude {
    sa: f64,
    ca: f64,
    sb: f64,
    cb: f64,
    cc: f64,
}

/// Where one evaluation of the right-hand side writes.
struct Sink<'a> {
    /// dy/dt.
    dy: &'a mut [f64],
    /// The outputs at (t, y).
    out: &'a mut Outputs,
    /// If given, the right-hand side of the (u₁, q) mass-matrix system.
    gen_forces: Option<&'a mut [f64; MAXN]>,
}

/// The generalized coordinates and speeds read from the state vector (docs/model.md §1).
#[derive(Clone, Copy)]
struct Coords<'a, const N: usize> {
    /// Deployed length ℓ [m].
    l: f64,
    /// Modal coordinates q_i [m].
    q: &'a [f64; N],
    /// In-plane and out-of-plane angles α, β [rad].
    alpha: f64,
    beta: f64,
    /// Reel rate u₁ [m/s] (0 with the drum locked or braked).
    u1: f64,
    /// Modal rates q̇_i [m/s].
    uq: &'a [f64; N],
    /// Angle rates α̇, β̇ [rad/s].
    ad: f64,
    bd: f64,
}

impl<'a, const N: usize> Coords<'a, N> {
    /// Reads the coordinates from `y` (laid out by [`StateLayout`] for ν = N); u₁ is 0 when
    /// `locked`.
    #[inline(always)]
    fn read(y: &'a [f64], locked: bool) -> Self {
        let sl = StateLayout::new(N);
        Coords {
            l: y[sl.length()],
            q: y[sl.modal_coords()].try_into().expect("state length"),
            alpha: y[sl.alpha()],
            beta: y[sl.beta()],
            u1: if locked { 0.0 } else { y[sl.reel_rate()] },
            uq: y[sl.modal_rates()].try_into().expect("state length"),
            ad: y[sl.alpha_rate()],
            bd: y[sl.beta_rate()],
        }
    }
}

/// The mass integrals and loads of one evaluation that enter both the mass-matrix system and
/// the tensions.
#[derive(Clone, Copy)]
struct Loads<'a, const N: usize> {
    /// The mass integrals at this state.
    ints: &'a MassIntegrals<N>,
    /// K = β̇² + W² cos²β, W = α̇ − ω [1/s²].
    kin: f64,
    /// Generalized gravity forces.
    grav: GenForces<N>,
    /// Generalized aerodynamic forces.
    aero: GenForces<N>,
    /// Drum force T_c/r [N].
    drum_force: f64,
    /// Tether-aligned thrust τ [N].
    tau: f64,
}

/// Mass integrals of the deployed tether and the satellite at one state (docs/model.md §1).
#[derive(Clone, Copy)]
struct MassIntegrals<const N: usize> {
    /// Material coordinate of the drum exit x_e = L − ℓ [m].
    xe: f64,
    /// sin(g_i x_e) [-].
    se: [f64; N],
    /// cos(g_i x_e) [-].
    ce: [f64; N],
    /// Φ_i = ∫ φ_i dx over the deployed part [m].
    phi_int: [f64; N],
    /// Stretched distance y(L) [m].
    y_l: f64,
    /// I₁ = ⟨y⟩ [kg·m].
    i1: f64,
    /// I₂ = ⟨y²⟩ [kg·m²].
    i2: f64,
    /// I₃ = ⟨y·ẏ⟩ [kg·m²/s].
    i3: f64,
    /// I_{3+i} = ⟨y φ_i⟩ [kg·m].
    i3i: [f64; N],
}

/// Generalized forces of one kind (gravity or aerodynamics) on u₁, the modes, α and β, and
/// the part along b₃ at the satellite used in its tension balance.
#[derive(Clone, Copy)]
struct GenForces<const N: usize> {
    /// On the reel coordinate [N].
    axial: f64,
    /// On the modal coordinates [N].
    modal: [f64; N],
    /// On α [N·m].
    alpha: f64,
    /// On β [N·m].
    beta: f64,
    /// Along b₃ at the satellite (gravity: per unit mass [m/s²]; aerodynamics: force [N]).
    sat: f64,
}

/// Model constants derived once from [`Params`].
#[derive(Debug, Clone)]
pub struct Model {
    /// Number of modes ν.
    pub nu: usize,
    /// Parameters it was built from.
    pub params: Params,
    /// Orbit rate ω [rad/s].
    pub omega: f64,
    /// Orbit radius R [m].
    pub radius: f64,
    /// Modal eigenvalues γ_i (γ tan γ = ρL/m) [-].
    pub gamma: Vec<f64>,
    /// Wavenumbers g_i = γ_i/L [1/m].
    pub g: Vec<f64>,
    sin1: Vec<f64>,
    cos1: Vec<f64>,
    /// Mass matrix of (u₁, q̇) [kg], row-major (ν+1)².
    pub mass: Vec<f64>,
    /// Stiffness K_ij [N/m], row-major ν².
    pub stiffness: Vec<f64>,
    minv: Vec<f64>,
    minv_locked: Vec<f64>,
    atm: Atmosphere,
    /// The drum exit (orbit altitude) in `atm`'s table.
    exit: ExitPoint,
    trig: TrigTable,
    /// m + ρL + J/r² [kg].
    m_total: f64,
    ea: f64,
    fa: f64,
    gl_x: [f64; GL_N],
    gl_w: [f64; GL_N],
    // Fixed-size copies for the right-hand side (no bounds checks in `evaluate_n`).
    ga: [f64; MAXM],
    sin1a: [f64; MAXM],
    cos1a: [f64; MAXM],
    /// 1/g_i [m].
    inv_ga: [f64; MAXM],
    /// [`PairInv`] of each pair of wavenumbers.
    pair_inv: [[PairInv; MAXM]; MAXM],
    ka: [[f64; MAXM]; MAXM],
    /// Damping C_ij = (F/E) K_ij [N·s/m].
    ca: [[f64; MAXM]; MAXM],
    minv_a: [[f64; MAXN]; MAXN],
    minv_locked_a: [[f64; MAXM]; MAXM],
}

impl Model {
    /// Builds the model; `params` must have passed [`Params::validate`]. Computes each constant
    /// once, in dependency order, and fills the fixed-size copies used by `evaluate_n`.
    pub fn new(params: &Params) -> Self {
        let p = params;
        let nu = p.tether.modes;
        let m = p.satellite.mass_kg;
        let rho = p.tether.linear_density_kg_per_m;
        let len = p.tether.length_m;
        let area = std::f64::consts::PI * p.tether.diameter_m.powi(2) / 4.0;
        let radius = p.orbit.earth_radius_m + p.orbit.altitude_m;
        let omega = (p.orbit.mu_m3_per_s2 / radius.powi(3)).sqrt();
        let gamma = modal_roots(rho * len / m, nu);
        let g: Vec<f64> = gamma.iter().map(|&gi| gi / len).collect();
        let sin1: Vec<f64> = gamma.iter().map(|gi| gi.sin()).collect();
        let cos1: Vec<f64> = gamma.iter().map(|gi| gi.cos()).collect();
        let m_total = m + rho * len + p.drum.inertia_kg_m2 / p.drum.radius_m.powi(2);
        let n = nu + 1;
        let mass = mass_matrix(m, rho, len, m_total, &gamma);
        let ea = p.tether.elastic_modulus_pa * area;
        let fa = p.tether.damping_pa_s * area;
        let stiffness = stiffness_matrix(ea, len, &gamma);
        let minv = invert(&mass, n);
        let mut mqq = vec![0.0; nu * nu];
        for i in 0..nu {
            mqq[i * nu..(i + 1) * nu].copy_from_slice(&mass[(i + 1) * n + 1..(i + 2) * n]);
        }
        let minv_locked = invert(&mqq, nu);
        let (gl_x, gl_w) = gauss_legendre();
        let atm = Atmosphere::vallado().with_scale(p.environment.density_scale);
        let exit = atm.exit_point(p.orbit.altitude_m);
        let inv_g: Vec<f64> = g.iter().map(|gi| 1.0 / gi).collect();
        let mut pair_inv = [[PairInv::default(); MAXM]; MAXM];
        for (i, row) in pair_inv.iter_mut().enumerate().take(nu) {
            for (j, inv) in row.iter_mut().enumerate().take(nu) {
                *inv = PairInv::new(g[i], g[j]);
            }
        }
        Model {
            inv_ga: padded(&inv_g),
            pair_inv,
            ca: padded_square(
                &stiffness.iter().map(|k| k * (fa / ea)).collect::<Vec<_>>(),
                nu,
            ),
            ga: padded(&g),
            sin1a: padded(&sin1),
            cos1a: padded(&cos1),
            ka: padded_square(&stiffness, nu),
            minv_a: padded_square(&minv, n),
            minv_locked_a: padded_square(&minv_locked, nu),
            nu,
            params: p.clone(),
            omega,
            radius,
            gamma,
            g,
            sin1,
            cos1,
            mass,
            stiffness,
            minv,
            minv_locked,
            atm,
            exit,
            trig: TrigTable::new(),
            m_total,
            ea,
            fa,
            gl_x,
            gl_w,
        }
    }

    /// Where each quantity sits in the state vector.
    #[inline(always)]
    pub fn layout(&self) -> StateLayout {
        StateLayout::new(self.nu)
    }

    /// Dimension of the state vector, 2ν + 9.
    pub fn dim(&self) -> usize {
        self.layout().dim()
    }

    /// Index of α in the state vector.
    pub fn i_alpha(&self) -> usize {
        self.layout().alpha()
    }

    /// Index of β in the state vector.
    pub fn i_beta(&self) -> usize {
        self.layout().beta()
    }

    /// Index of the reel rate u₁ in the state vector.
    pub fn i_reel_rate(&self) -> usize {
        self.layout().reel_rate()
    }

    /// Index of the first modal rate q̇₁ in the state vector (the ν rates follow).
    pub fn i_modal_rates(&self) -> usize {
        self.layout().modal_rate(0)
    }

    /// Index of α̇ in the state vector (β̇ follows).
    pub fn i_alpha_rate(&self) -> usize {
        2 * self.nu + 4
    }

    /// Stretched distance from the drum exit to the satellite, y(L) = ℓ + Σ qᵢ sin γᵢ [m].
    pub fn satellite_distance_m(&self, y: &[f64]) -> f64 {
        let sl = self.layout();
        let mut d = y[sl.length()];
        for i in 0..self.nu {
            d += y[sl.modal(i)] * self.sin1[i];
        }
        d
    }

    /// Altitude of the satellite [m], exact for any angles: the satellite is at
    /// −R **a₃** + y(L) **b₃** from the Earth's centre and **a₃**·**b₃** = cos α cos β, so
    /// |**R**ₛ| = √(R² − 2R y(L) cos α cos β + y(L)²); minus the (spherical) Earth radius.
    pub fn satellite_altitude_m(&self, y: &[f64]) -> f64 {
        self.satellite_altitude_at_distance_m(y, self.satellite_distance_m(y))
    }

    /// [`Model::satellite_altitude_m`] for a caller that has y(L) = `distance_m` already
    /// ([`Model::satellite_distance_m`] of the same `y`).
    pub(crate) fn satellite_altitude_at_distance_m(&self, y: &[f64], distance_m: f64) -> f64 {
        let c = y[self.i_alpha()].cos() * y[self.i_beta()].cos();
        self.altitude_at(distance_m, c)
    }

    /// A lower bound of the altitude [`Model::satellite_altitude_m`] computes, that needs no
    /// angle [m]: at distance y(L) = `distance_m` the exact altitude is smallest where
    /// cos α cos β = ±1 (the satellite on the line through the Earth's centre), R − |y(L)| − R_E.
    /// For |y(L)| ≤ R/2 the computed square root is within 9ε·R of the exact one (the argument
    /// is at least (R/2)² and rounded to within 4ε(R + |y(L)|)²), so the bound less
    /// [`ALTITUDE_FLOOR_SLACK`]·R is never above a computed altitude; beyond R/2 (no tether
    /// this model takes) the bound is −∞.
    pub fn satellite_altitude_floor_m(&self, distance_m: f64) -> f64 {
        if distance_m.is_nan() || distance_m.abs() > 0.5 * self.radius {
            return f64::NEG_INFINITY;
        }
        (self.radius - distance_m.abs())
            - self.params.orbit.earth_radius_m
            - ALTITUDE_FLOOR_SLACK * self.radius
    }

    /// [`Model::satellite_altitude_m`] from the distance y(L) [m] and cos α cos β (the
    /// right-hand side passes its own, from the trigonometric table).
    #[inline(always)]
    fn altitude_at(&self, d: f64, cos_alpha_cos_beta: f64) -> f64 {
        let r = self.radius;
        (r * r - 2.0 * r * d * cos_alpha_cos_beta + d * d).sqrt() - self.params.orbit.earth_radius_m
    }

    /// Kinetic energy of the axial motion ½ uᵀ M u of u = (u₁, q̇) [J] (the mass matrix is
    /// constant, docs/model.md §3).
    pub fn axial_kinetic_energy_j(&self, y: &[f64]) -> f64 {
        let n = self.nu + 1;
        let u: Vec<f64> = (0..n).map(|k| y[self.i_reel_rate() + k]).collect();
        let mut e = 0.0;
        for i in 0..n {
            for j in 0..n {
                e += 0.5 * u[i] * self.mass[i * n + j] * u[j];
            }
        }
        e
    }

    /// Generalized momenta M u of (u₁, q̇) [kg·m/s].
    pub fn axial_momenta(&self, y: &[f64]) -> Vec<f64> {
        let n = self.nu + 1;
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| self.mass[i * n + j] * y[self.i_reel_rate() + j])
                    .sum()
            })
            .collect()
    }

    /// The brake stops the drum at the tether end: an impulse P on the reel coordinate alone
    /// (M Δu = P e₀, so the modal momenta are unchanged and the modes carry the impact) with P
    /// chosen so that u₁ = 0 afterwards, and ℓ set to the tether length (the located event lies
    /// within the event tolerance of it). docs/model.md §4.
    pub fn apply_drum_stop(&self, y: &mut [f64]) -> DrumStop {
        let n = self.nu + 1;
        let iu = self.i_reel_rate();
        let u1 = y[iu];
        let m00 = self.minv[0];
        let impulse = -u1 / m00;
        for k in 0..n {
            y[iu + k] += self.minv[k * n] * impulse;
        }
        y[iu] = 0.0;
        y[self.layout().length()] = self.params.tether.length_m;
        DrumStop {
            reel_rate_m_per_s: u1,
            effective_mass_kg: 1.0 / m00,
            impulse_n_s: impulse,
            energy_lost_j: 0.5 * u1 * u1 / m00,
        }
    }

    /// Undamped natural frequencies of the longitudinal modes with the drum locked [rad/s]:
    /// ω_i = (γ_i/L)·√(EA/ρ).
    pub fn modal_frequencies(&self) -> Vec<f64> {
        let c = self.wave_speed_m_per_s();
        self.g.iter().map(|gi| gi * c).collect()
    }

    /// Speed of longitudinal waves along the tether, √(EA/ρ) [m/s].
    fn wave_speed_m_per_s(&self) -> f64 {
        (self.ea / self.params.tether.linear_density_kg_per_m).sqrt()
    }

    /// Period of the fastest longitudinal mode with the drum locked, 2π/max ω_i [s]: the
    /// shortest time scale of the tensions and the brake's load while the brake holds.
    pub fn fastest_mode_period_s(&self) -> f64 {
        let c = self.wave_speed_m_per_s();
        let fastest = self.g.iter().fold(0.0, |w: f64, gi| w.max(gi * c));
        std::f64::consts::TAU / fastest
    }

    /// For each acceleration row (u̇₁, then q̈_k) the coefficients that map the generalized
    /// forces on the modal coordinates to it: row k of M⁻¹ restricted to the modal columns
    /// (drum locked: u̇₁ ≡ 0 and the modal block's own inverse).
    pub fn elastic_accel_coefs(&self) -> Vec<Vec<f64>> {
        let nu = self.nu;
        let n = nu + 1;
        (0..n)
            .map(|k| {
                (0..nu)
                    .map(|i| {
                        if self.params.drum.locked {
                            if k == 0 {
                                0.0
                            } else {
                                self.minv_locked[(k - 1) * nu + i]
                            }
                        } else {
                            self.minv[k * n + i + 1]
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// Initial state from the parameters; the modal coordinates at static equilibrium if asked.
    pub fn initial_state(&self) -> Vec<f64> {
        let p = &self.params;
        let nu = self.nu;
        let sl = self.layout();
        let mut y = vec![0.0; sl.dim()];
        y[sl.length()] = p.initial.length_m;
        y[sl.alpha()] = p.initial.alpha_rad;
        y[sl.beta()] = p.initial.beta_rad;
        y[sl.reel_rate()] = if p.drum.locked {
            0.0
        } else {
            p.initial.length_rate_m_per_s
        };
        y[sl.alpha_rate()] = p.initial.alpha_rate_rad_per_s;
        y[sl.beta_rate()] = p.initial.beta_rate_rad_per_s;
        if p.initial.modes == crate::params::InitialModes::Static {
            // Fixed point of K q = F_q(q) with all accelerations and modal rates zero: the
            // modal loads depend on q only through the tiny geometric terms, so it converges
            // in a few sweeps.
            let mut f = vec![0.0; nu];
            let kinv = invert(&self.stiffness, nu);
            for _ in 0..20 {
                self.modal_loads(0.0, &y, &Latches::default(), &mut f);
                let mut change: f64 = 0.0;
                for i in 0..nu {
                    let qi: f64 = (0..nu).map(|j| kinv[i * nu + j] * f[j]).sum();
                    change = change.max((qi - y[sl.modal(i)]).abs());
                    y[sl.modal(i)] = qi;
                }
                if change < 1e-12 {
                    break;
                }
            }
        }
        y
    }

    /// Which constraint of the initial state is violated, if one is: the satellite below the
    /// Earth's surface, a non-finite initial state (a static modal start that did not
    /// converge), or the first non-finite output or rate of change at t = 0, by name.
    pub fn initial_state_problem(&self) -> Option<String> {
        let p = &self.params;
        let y = self.initial_state();
        // The rigid tether's satellite (modal coordinates 1..=ν zero): a static modal start
        // computed below the ground is itself non-finite.
        let mut rigid = y.clone();
        rigid[1..self.i_alpha()].fill(0.0);
        let altitude_m = self.satellite_altitude_m(&rigid);
        if altitude_m.is_nan() || altitude_m < 0.0 {
            return Some(format!(
                "the satellite starts at altitude {altitude_m:.0} m, below the Earth's surface \
                 (orbit.altitude_m = {}, initial.length_m = {}, initial.alpha_rad = {}, \
                 initial.beta_rad = {})",
                p.orbit.altitude_m, p.initial.length_m, p.initial.alpha_rad, p.initial.beta_rad
            ));
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Some("the initial modal coordinates are not finite".into());
        }
        let mut dy = vec![0.0; self.dim()];
        let mut out = Outputs::default();
        self.evaluate(0.0, &y, &Latches::default(), &mut dy, &mut out, None);
        let outputs = [
            ("tension at the drum exit [N]", out.tension_exit_n),
            ("tension at the satellite [N]", out.tension_sat_n),
            ("in-plane thrust [N]", out.thrust_inplane_n),
            ("out-of-plane thrust [N]", out.thrust_outofplane_n),
            ("axial thrust [N]", out.thrust_axial_n),
            ("drum force [N]", out.drum_force_n),
            ("alpha acceleration [rad/s2]", dy[self.i_alpha_rate()]),
            ("beta acceleration [rad/s2]", dy[self.i_alpha_rate() + 1]),
            ("reel acceleration [m/s2]", dy[self.i_reel_rate()]),
        ];
        if let Some((name, v)) = outputs.iter().find(|(_, v)| !v.is_finite()) {
            return Some(format!("the {name} is {v} at t = 0"));
        }
        dy.iter()
            .position(|v| !v.is_finite())
            .map(|i| format!("the rate of change of state component {i} is not finite at t = 0"))
    }

    /// Non-elastic generalized forces on the modal coordinates (for the static start).
    fn modal_loads(&self, t: f64, y: &[f64], latches: &Latches, f: &mut [f64]) {
        let mut dy = vec![0.0; self.dim()];
        let mut out = Outputs::default();
        let mut rhs = [0.0; crate::params::MAX_MODES + 1];
        self.evaluate(t, y, latches, &mut dy, &mut out, Some(&mut rhs));
        // rhs holds the generalized forces including elasticity; add K q back.
        for i in 0..self.nu {
            let kq: f64 = (0..self.nu)
                .map(|j| self.stiffness[i * self.nu + j] * y[self.layout().modal(j)])
                .sum();
            f[i] = rhs[i + 1] + kq;
        }
    }

    /// Right-hand side dy/dt and the outputs at (t, y) with the given latches.
    ///
    /// Equations (docs/model.md §3), with y = s + Σ q_i φ_i(x/L) the distance of the tether
    /// particle x from the drum exit, s = x − (L − ℓ), W = α̇ − ω, K = β̇² + W² cos²β, and
    /// ⟨·⟩ the sum over the deployed tether (density ρ dx) and the satellite (mass m at x = L):
    ///
    /// ```text
    /// M [u̇₁; q̈] = [ K·I₁ + G₁ + Q₁ᵃ + T_c/r + τ ;
    ///               K·I_{3+i} + G_i + Q_iᵃ + τ φ_i(1) − Σ_j (K_ij q_j + C_ij q̇_j) ]
    /// M₀₀ = m + ρL + J/r²,  M₀ᵢ = m sin γ_i + ρL(1 − cos γ_i)/γ_i,  M_ij = m φ_iφ_j(1) + ρ∫₀ᴸ φ_iφ_j
    /// K_ij = EA ∫₀ᴸ φ_i′φ_j′,  C_ij = (F/E) K_ij
    /// I₁ = ⟨y⟩, I₂ = ⟨y²⟩, I₃ = ⟨y·ẏ⟩, I_{3+i} = ⟨y φ_i⟩
    /// α̈ = 2 W β̇ tan β − 2 (I₃/I₂) W + Q_α/(I₂ cos²β)
    /// β̈ = −W² sin β cos β − 2 (I₃/I₂) β̇ + Q_β/I₂
    /// ```
    /// where G are the generalized gravity forces (gradient: G₁ = ω²(3c² − 1) I₁,
    /// Q_α ∋ −3ω² I₂ cos²β sin α cos α, Q_β ∋ −3ω² I₂ cos²α sin β cos β, c = cos α cos β),
    /// Qᵃ the aerodynamic ones (Eqs. 12, 13, 24, 25), and the side thrusts enter as
    /// Q_α ∋ y(L) cos β F₁, Q_β ∋ −y(L) F₂.
    ///
    /// `gen_forces`, if given, receives the right-hand side of the (u₁, q) mass-matrix system.
    pub fn evaluate(
        &self,
        t: f64,
        y: &[f64],
        latches: &Latches,
        dy: &mut [f64],
        out: &mut Outputs,
        gen_forces: Option<&mut [f64; crate::params::MAX_MODES + 1]>,
    ) {
        let sink = Sink {
            dy,
            out,
            gen_forces,
        };
        match self.nu {
            1 => self.evaluate_n::<1>(t, y, latches, sink),
            2 => self.evaluate_n::<2>(t, y, latches, sink),
            3 => self.evaluate_n::<3>(t, y, latches, sink),
            4 => self.evaluate_n::<4>(t, y, latches, sink),
            5 => self.evaluate_n::<5>(t, y, latches, sink),
            6 => self.evaluate_n::<6>(t, y, latches, sink),
            7 => self.evaluate_n::<7>(t, y, latches, sink),
            8 => self.evaluate_n::<8>(t, y, latches, sink),
            nu => panic!("tether.modes = {nu} outside 1..={MAXM}"),
        }
    }

    /// [`Model::evaluate`] for ν = N: fixed-size arrays, so the loops unroll and carry no
    /// bounds checks. The arithmetic is exactly that of the general form. Reads the state, then
    /// the steps of docs/model.md §1–5 as inlined helpers ([`Model::modal_integrals`],
    /// [`Model::gravity`], [`Model::aerodynamics`], [`Model::thrust_laws`],
    /// [`Model::torque_law`], [`Model::mass_matrix_rhs`], [`Model::accelerations`],
    /// [`attitude_accels`], [`Model::tensions`]), then writes the derivatives and outputs.
    #[inline(always)]
    fn evaluate_n<const N: usize>(&self, t: f64, y: &[f64], latches: &Latches, sink: Sink<'_>) {
        let Sink {
            dy,
            out,
            gen_forces,
        } = sink;
        let locked = self.params.drum.locked || latches.brake;
        let c = Coords::<N>::read(y, locked);
        let ints =
            self.modal_integrals::<N>(self.params.tether.length_m - c.l, c.l, c.u1, c.q, c.uq);
        let att = self.attitude(c.alpha, c.beta);
        let w = c.ad - self.omega;
        let thrust = self.thrust_laws(latches, &ints, att.cb, c.l, c.u1, c.ad, c.bd);
        let ThrustLaws { f1, f2, tau, .. } = thrust;
        let angles = [c.alpha, c.beta, c.ad, c.bd];
        let (lc, drum_force) = self.torque_law(t, latches, c.l, c.u1, angles, tau);
        let loads = Loads {
            ints: &ints,
            kin: c.bd * c.bd + w * w * att.cb * att.cb,
            grav: self.gravity::<N>(&ints, &att, &c),
            aero: self.aerodynamics::<N>(t, &ints, &att, &c),
            drum_force,
            tau,
        };
        let rhs = self.mass_matrix_rhs::<N>(&c, &loads);
        let (acc, brake_force) = self.accelerations::<N>(&rhs, locked, latches.brake);
        let q_alpha = loads.grav.alpha + loads.aero.alpha + ints.y_l * att.cb * f1;
        let q_beta = loads.grav.beta + loads.aero.beta - ints.y_l * f2;
        let (add, bdd) = attitude_accels(&att, &ints, w, c.bd, q_alpha, q_beta);
        let [r1, r2] = thrust.impulse_rates;
        write_derivatives::<N>(dy, &c, &acc, [add, bdd], [r1, r2, tau]);
        self.tensions::<N>(&c, &loads, &acc, out);
        out.thrust_inplane_n = f1;
        out.thrust_outofplane_n = f2;
        out.thrust_axial_n = tau;
        [out.thrust_inplane_demand_n, out.thrust_outofplane_demand_n] = thrust.demand;
        out.commanded_length_m = lc;
        out.drum_force_n = drum_force;
        out.distance_m = ints.y_l;
        out.brake_force_n = brake_force;
        out.satellite_altitude_m = self.altitude_at(ints.y_l, att.cc);
        if let Some(gf) = gen_forces {
            gf[..N + 1].copy_from_slice(&rhs[..N + 1]);
        }
    }

    /// Sines and cosines of the attitude angles (α, β) from the model's trigonometric table.
    #[inline(always)]
    fn attitude(&self, alpha: f64, beta: f64) -> Attitude {
        let ([sa, sb], [ca, cb]) = self.trig.sin_cos2([alpha, beta]);
        Attitude {
            sa,
            ca,
            sb,
            cb,
            cc: ca * cb,
        }
    }

    /// The right-hand side of the mass-matrix system for (u̇₁, q̈) (docs/model.md §3):
    /// K·I₁ + G₁ + Q₁ᵃ + T_c/r + τ and K·I_{3+i} + G_i + Q_iᵃ + τ φ_i(1) − Σ_j (K_ij q_j + C_ij q̇_j).
    #[inline(always)]
    fn mass_matrix_rhs<const N: usize>(&self, c: &Coords<'_, N>, f: &Loads<'_, N>) -> [f64; MAXN] {
        let ints = f.ints;
        let mut rhs = [0.0; MAXN];
        rhs[0] = f.kin * ints.i1 + f.grav.axial + f.aero.axial + f.drum_force + f.tau;
        for i in 0..N {
            let mut el = 0.0;
            for j in 0..N {
                el += self.ka[i][j] * c.q[j] + self.ca[i][j] * c.uq[j];
            }
            rhs[i + 1] =
                f.kin * ints.i3i[i] + f.grav.modal[i] + f.aero.modal[i] + f.tau * self.sin1a[i]
                    - el;
        }
        rhs
    }

    /// Tensions at the drum exit and at the satellite (docs/model.md §5): the momentum balance
    /// along b₃ of the deployed tether and the satellite (material accelerations), and the
    /// modal strain forces EA q + F q̇ at both ends.
    #[inline(always)]
    fn tensions<const N: usize>(
        &self,
        c: &Coords<'_, N>,
        f: &Loads<'_, N>,
        acc: &[f64; MAXN],
        out: &mut Outputs,
    ) {
        let ints = f.ints;
        let m = self.params.satellite.mass_kg;
        let rho = self.params.tether.linear_density_kg_per_m;
        let mut dep_acc = rho * c.l * acc[0] + m * acc[0];
        let mut wdd_l = 0.0;
        for i in 0..N {
            dep_acc += rho * ints.phi_int[i] * acc[i + 1];
            wdd_l += self.sin1a[i] * acc[i + 1];
        }
        dep_acc += m * wdd_l;
        out.tension_exit_n = f.kin * ints.i1 + f.grav.axial + f.aero.axial + f.tau - dep_acc;
        out.tension_sat_n =
            m * (f.kin * ints.y_l + f.grav.sat - (acc[0] + wdd_l)) + f.tau + f.aero.sat;
        (out.tension_exit_modal_n, out.tension_sat_modal_n) =
            self.strain_tensions(N, |i| (c.q[i], c.uq[i]), |i| ints.ce[i]);
    }

    /// The modal strain forces Σᵢ (EA qᵢ + F q̇ᵢ)·γᵢ·cos(γᵢ x) at the drum exit (`cos_exit(i)`
    /// = cos(γᵢ x_e)) and at the satellite [N], for `n` modes with `(qᵢ, q̇ᵢ)` = `modes(i)`.
    #[inline(always)]
    fn strain_tensions(
        &self,
        n: usize,
        modes: impl Fn(usize) -> (f64, f64),
        cos_exit: impl Fn(usize) -> f64,
    ) -> (f64, f64) {
        let (mut exit, mut sat) = (0.0, 0.0);
        for i in 0..n {
            let (q, uq) = modes(i);
            let strain = self.ea * q + self.fa * uq;
            exit += strain * self.ga[i] * cos_exit(i);
            sat += strain * self.ga[i] * self.cos1a[i];
        }
        (exit, sat)
    }

    /// Solves the mass-matrix system (docs/model.md §3) M [u̇₁; q̈] = rhs with the constant
    /// inverse; with the drum locked u̇₁ = 0 and the modal block's own inverse, and with the
    /// brake on also the brake's load [N] from the u₁ row. Returns (u̇₁, q̈) and that load.
    #[inline(always)]
    fn accelerations<const N: usize>(
        &self,
        rhs: &[f64; MAXN],
        locked: bool,
        brake: bool,
    ) -> ([f64; MAXN], f64) {
        let nu = N;
        let n = nu + 1;
        let mut acc = [0.0; MAXN];
        let mut brake_force = 0.0;
        if locked {
            for i in 0..nu {
                acc[i + 1] = (0..nu).map(|j| self.minv_locked_a[i][j] * rhs[j + 1]).sum();
            }
            if brake {
                // The u₁ row with u̇₁ = 0: Σ M₀ᵢ q̈ᵢ = rhs₀ + B; the brake carries −B outward.
                let m_row: f64 = (0..nu).map(|i| self.mass[i + 1] * acc[i + 1]).sum();
                brake_force = rhs[0] - m_row;
            }
        } else {
            for (a, row) in acc.iter_mut().zip(&self.minv_a).take(n) {
                *a = (0..n).map(|j| row[j] * rhs[j]).sum();
            }
        }
        (acc, brake_force)
    }

    /// Mass integrals of the deployed tether and the satellite (docs/model.md §1, §3): the
    /// modal integrals Φ_i = ∫φ_i, S_i = ∫ s φ_i and P_ij = ∫φ_iφ_j over x in [x_e, L], the
    /// stretched distance y(L), and I₁, I₂, I₃, I_{3+i} (a little over 80 lines: one pass of
    /// sums whose intermediate values feed each other).
    #[inline(always)]
    fn modal_integrals<const N: usize>(
        &self,
        xe: f64,
        l: f64,
        u1: f64,
        q: &[f64; N],
        uq: &[f64; N],
    ) -> MassIntegrals<N> {
        let nu = N;
        let m = self.params.satellite.mass_kg;
        let rho = self.params.tether.linear_density_kg_per_m;
        let (se, ce) = self
            .trig
            .sin_cos_n::<N>(std::array::from_fn(|i| self.ga[i] * xe));
        let mut phi_int = [0.0; N]; // Φ_i = ∫ φ_i dx
        let mut s_int = [0.0; N]; // S_i = ∫ s φ_i dx
        for i in 0..nu {
            let (s, c) = (se[i], ce[i]);
            let inv_g = self.inv_ga[i];
            phi_int[i] = (c - self.cos1a[i]) * inv_g;
            s_int[i] = -l * self.cos1a[i] * inv_g + (self.sin1a[i] - s) * (inv_g * inv_g);
        }
        // P_ij = ∫ φ_i φ_j dx over the deployed part.
        let mut pij = [[0.0; N]; N];
        for i in 0..nu {
            for j in i..nu {
                let v = sin_sin_partial(
                    i == j,
                    self.pair_inv[i][j],
                    l,
                    self.sin1a[i],
                    self.cos1a[i],
                    self.sin1a[j],
                    self.cos1a[j],
                    se[i],
                    ce[i],
                    se[j],
                    ce[j],
                );
                pij[i][j] = v;
                pij[j][i] = v;
            }
        }
        let mut w_l = 0.0; // w(L)
        let mut wd_l = 0.0; // ẇ(L)
        let mut qphi = 0.0;
        let mut q_s = 0.0;
        let mut u_s = 0.0;
        let mut qpu = 0.0;
        let mut qpq = 0.0;
        for i in 0..nu {
            w_l += q[i] * self.sin1a[i];
            wd_l += uq[i] * self.sin1a[i];
            qphi += q[i] * phi_int[i];
            q_s += q[i] * s_int[i];
            u_s += uq[i] * s_int[i];
            for j in 0..nu {
                qpu += q[i] * pij[i][j] * uq[j];
                qpq += q[i] * pij[i][j] * q[j];
            }
        }
        let y_l = l + w_l;
        let ud_l = u1 + wd_l;
        let i1 = rho * (0.5 * l * l + qphi) + m * y_l;
        let i2 = rho * (l * l * l / 3.0 + 2.0 * q_s + qpq) + m * y_l * y_l;
        let i3 = rho * (0.5 * u1 * l * l + u1 * qphi + u_s + qpu) + m * y_l * ud_l;
        let mut i3i = [0.0; N];
        for i in 0..nu {
            let pq: f64 = (0..nu).map(|j| pij[i][j] * q[j]).sum();
            i3i[i] = rho * (s_int[i] + pq) + m * y_l * self.sin1a[i];
        }
        MassIntegrals {
            xe,
            se,
            ce,
            phi_int,
            y_l,
            i1,
            i2,
            i3,
            i3i,
        }
    }

    /// Generalized gravity forces (docs/model.md §2): the gradient law or inverse-square
    /// gravity by Gauss–Legendre quadrature along the tether (the two models side by side in
    /// one `match`, hence a little over 80 lines).
    #[inline(always)]
    fn gravity<const N: usize>(
        &self,
        ints: &MassIntegrals<N>,
        att: &Attitude,
        c: &Coords<'_, N>,
    ) -> GenForces<N> {
        let (p, nu, l, q) = (&self.params, N, c.l, c.q);
        let m = p.satellite.mass_kg;
        let rho = p.tether.linear_density_kg_per_m;
        let om2 = self.omega * self.omega;
        let Attitude { sa, ca, sb, cb, cc } = *att;
        let (xe, y_l, i1, i2) = (ints.xe, ints.y_l, ints.i1, ints.i2);
        let i3i = &ints.i3i;
        let mut g1;
        let mut gq = [0.0; N];
        let g_alpha;
        let g_beta;
        let g3_sat;
        match p.environment.gravity {
            GravityModel::Gradient => {
                let f = om2 * (3.0 * cc * cc - 1.0);
                g1 = f * i1;
                for i in 0..nu {
                    gq[i] = f * i3i[i];
                }
                g_alpha = -3.0 * om2 * i2 * cb * cb * sa * ca;
                g_beta = -3.0 * om2 * i2 * ca * ca * sb * cb;
                g3_sat = f * y_l;
            }
            GravityModel::InverseSquare => {
                // a3 in b components: (-sin α, cos α sin β, cos α cos β).
                let a3 = [-sa, ca * sb, cc];
                let mu = p.orbit.mu_m3_per_s2;
                let rr = self.radius;
                let geff = |yy: f64| -> [f64; 3] {
                    let r = [-rr * a3[0], -rr * a3[1], -rr * a3[2] + yy];
                    let d2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                    let k = mu / (d2 * d2.sqrt());
                    [
                        -k * r[0] - om2 * rr * a3[0],
                        -k * r[1] - om2 * rr * a3[1],
                        -k * r[2] - om2 * rr * a3[2],
                    ]
                };
                let gs = geff(y_l);
                g1 = m * gs[2];
                for (g, s1) in gq.iter_mut().zip(&self.sin1a) {
                    *g = m * gs[2] * s1;
                }
                let mut ga = m * y_l * cb * gs[0];
                let mut gb = -m * y_l * gs[1];
                for k in 0..GL_N {
                    let s = 0.5 * l * (1.0 + self.gl_x[k]);
                    let wk = 0.5 * l * self.gl_w[k] * rho;
                    let x = xe + s;
                    let mut yy = s;
                    let mut phis = [0.0; N];
                    for i in 0..nu {
                        phis[i] = (self.ga[i] * x).sin();
                        yy += q[i] * phis[i];
                    }
                    let ge = geff(yy);
                    g1 += wk * ge[2];
                    for i in 0..nu {
                        gq[i] += wk * ge[2] * phis[i];
                    }
                    ga += wk * yy * cb * ge[0];
                    gb -= wk * yy * ge[1];
                }
                g_alpha = ga;
                g_beta = gb;
                g3_sat = gs[2];
            }
        }
        GenForces {
            axial: g1,
            modal: gq,
            alpha: g_alpha,
            beta: g_beta,
            sat: g3_sat,
        }
    }

    /// Generalized aerodynamic forces (docs/model.md §2, Eqs. 12, 13, 24, 25) of the drag on
    /// the tether and the satellite; zero when the density scale is 0.
    #[inline(always)]
    fn aerodynamics<const N: usize>(
        &self,
        t: f64,
        ints: &MassIntegrals<N>,
        att: &Attitude,
        c: &Coords<'_, N>,
    ) -> GenForces<N> {
        let (p, nu, l, q) = (&self.params, N, c.l, c.q);
        let om = self.omega;
        let Attitude { sa, ca, sb, cb, cc } = *att;
        let (xe, y_l) = (ints.xe, ints.y_l);
        // --- Aerodynamics (Eqs. 12, 13, 24, 25): wind v_w = ωR a1 + ΩR sin(ωt) a2.
        let mut q1a = 0.0;
        let mut qqa = [0.0; N];
        let mut qaa = 0.0;
        let mut qba = 0.0;
        let mut aero3_sat = 0.0;
        if p.environment.density_scale > 0.0 {
            let r = self.radius;
            let swt = self.trig.sin_cos(om * t + p.orbit.phase_rad).0;
            let big_om = p.orbit.earth_rate_rad_per_s;
            let w3 = om * r * sa * cb - big_om * r * sb * swt;
            let vperp2 = (om * r).powi(2) * (1.0 - sa * sa * cb * cb)
                + (big_om * r).powi(2) * cb * cb * swt * swt
                + 2.0 * om * big_om * r * r * sa * sb * cb * swt;
            let f = p.tether.diameter_m * vperp2.max(0.0).sqrt();
            let h_exit = p.orbit.altitude_m;
            let kappa = cc * y_l / l;
            // The mode shapes sin(g_i (x_e + s)) along the deployed tether: at its exit
            // (s = 0) and at the satellite (s = ℓ, where g_i L = γ_i) they are known already.
            let modes: [SineWeight; N] = std::array::from_fn(|i| SineWeight {
                wavenumber_per_m: self.ga[i],
                phase_rad: self.ga[i] * xe,
                start: (ints.se[i], ints.ce[i]),
                end: (self.sin1a[i], self.cos1a[i]),
            });
            let mut along = [0.0; MAXN + 1];
            let rho_far = self.atm.tether_integrals_with_phases(
                &self.exit,
                kappa,
                l,
                &modes,
                &mut along[..nu + 2],
            );
            // The satellite is at the tether's far end, h_exit − κℓ = h_exit − cos α cos β y(L).
            let rho_s = if l > 0.0 {
                rho_far
            } else {
                self.atm.density(h_exit - cc * y_l)
            };
            let vw = ((om * r).powi(2) + (big_om * r * swt).powi(2)).sqrt();
            let hh = p.satellite.drag_coefficient * rho_s * p.satellite.drag_area_m2 * vw;
            let cdf = p.tether.drag_coefficient * f;
            q1a = -0.5 * w3 * (cdf * along[0] + hh);
            for i in 0..nu {
                qqa[i] = -0.5 * w3 * (cdf * along[2 + i] + hh * self.sin1a[i]);
            }
            let mut yint = along[1];
            for i in 0..nu {
                yint += q[i] * along[2 + i];
            }
            let lever = cdf * yint + hh * y_l;
            qaa = -0.5 * om * r * ca * cb * lever;
            qba = 0.5 * (big_om * r * swt * cb + om * r * sa * sb) * lever;
            aero3_sat = -0.5 * hh * w3;
        }
        GenForces {
            axial: q1a,
            modal: qqa,
            alpha: qaa,
            beta: qba,
            sat: aero3_sat,
        }
    }

    /// Controls, thrust laws (docs/model.md §4, Eqs. 30–35): the side forces F₁, F₂ of the
    /// latched thrusters (their demands clamped to ±`thrusters.side_limit_n`, on the
    /// [`SidePiece`] each is held to) with their impulse rates, and the tether-aligned thrust τ.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn thrust_laws<const N: usize>(
        &self,
        latches: &Latches,
        ints: &MassIntegrals<N>,
        cb: f64,
        l: f64,
        u1: f64,
        ad: f64,
        bd: f64,
    ) -> ThrustLaws {
        let p = &self.params;
        let m = p.satellite.mass_kg;
        let rho = p.tether.linear_density_kg_per_m;
        let om = self.omega;
        let (i2, y_l) = (ints.i2, ints.y_l);
        // --- Thrust laws (30)-(35).
        let th = &p.thrusters;
        let delta = if l > 0.0 {
            (m + 0.5 * rho * l) * l * u1 / (m * l * l + rho * l * l * l / 3.0)
        } else {
            0.0
        };
        let mut demand = [0.0; 2];
        let i2_y = i2 / y_l;
        if latches.inplane {
            let fa = 2.0 * (delta - th.zeta * om * 3f64.sqrt()) * ad;
            demand[0] = fa * i2_y * cb;
        }
        if latches.outofplane {
            let fb = 2.0 * (delta - 2.0 * th.zeta * om) * bd;
            demand[1] = -fb * i2_y;
        }
        let tau = if latches.axial.is_some() {
            th.axial_thrust_n
        } else {
            0.0
        };
        let on = [latches.inplane, latches.outofplane];
        let [(f1, r1), (f2, r2)] = std::array::from_fn(|i| {
            if on[i] {
                latches.side_pieces[i].force_and_rate(demand[i], th.side_limit_n)
            } else {
                (0.0, 0.0)
            }
        });
        ThrustLaws {
            f1,
            f2,
            tau,
            demand,
            impulse_rates: [r1, r2],
        }
    }

    /// Controls, torque law (docs/model.md §4, Eqs. 28–29, and the terminal reel-in): the
    /// commanded length ℓ_c and the drum force T_c/r [N]. `angles` is (α, β, α̇, β̇).
    #[inline(always)]
    fn torque_law(
        &self,
        t: f64,
        latches: &Latches,
        l: f64,
        u1: f64,
        angles: [f64; 4],
        tau: f64,
    ) -> (f64, f64) {
        let p = &self.params;
        let m = p.satellite.mass_kg;
        let rho = p.tether.linear_density_kg_per_m;
        let om = self.omega;
        let om2 = om * om;
        let [alpha, beta, ad, bd] = angles;
        // --- Torque law (28)-(29); terminal constant-rate reel-in once the axial thruster is on.
        let c = &p.control;
        let (lc, lc_dot) = match latches.axial {
            Some(AxialLatch {
                since_s: t0,
                length_m: l0,
            }) if c.final_reel_rate_m_per_s > 0.0 => (
                l0 - c.final_reel_rate_m_per_s * (t - t0),
                -c.final_reel_rate_m_per_s,
            ),
            _ => (
                p.initial.length_m * (-c.retrieval_rate_per_s * t).exp(),
                0.0,
            ),
        };
        // The paper's law uses −4ω u₁ (no rate feed-forward); the terminal ramp adds ℓ̇_c so that
        // the commanded rate is tracked without a steady lag.
        //
        // Terminal phase with `final_rate_gain_per_s` > 0: the reel is servoed to the commanded
        // speed, u̇₁ = k_v(−v_f − u₁) plus τ feed-forward (docs/model.md §4); with k_v = 0 the ramp above is tracked
        // through the full law instead.
        let rate_servo = latches.axial.is_some()
            && c.final_reel_rate_m_per_s > 0.0
            && c.final_rate_gain_per_s > 0.0;
        let accel_cmd = if rate_servo {
            c.final_rate_gain_per_s * (-c.final_reel_rate_m_per_s - u1)
        } else {
            4.0 * om2 * (lc - l) + 4.0 * om * (lc_dot - u1)
                - lc * (c.gain_alpha_rate * om * ad
                    + c.gain_beta_rate * om * bd
                    + c.gain_alpha * om2 * alpha
                    + c.gain_beta * om2 * beta)
        };
        // In the servo the controller also cancels the known axial thrust τ, which would
        // otherwise leave a steady speed error τ/(M₀₀ k_v).
        let feedforward = if rate_servo { -tau } else { 0.0 };
        let drum_force =
            -3.0 * (m + 0.5 * rho * l) * om2 * l + feedforward + self.m_total * accel_cmd;
        (lc, drum_force)
    }

    /// The modal strain forces (EA q + F q̇)·∂φ/∂x at the drum exit and at the satellite [N]
    /// at physical state `y`: what [`Outputs`] holds as `tension_exit_modal_n` and
    /// `tension_sat_modal_n`, from the state alone (no evaluation; the same table-driven
    /// cosines). Cheap enough to watch the modes ring between the solver's probe points.
    pub fn modal_station_tensions(&self, y: &[f64]) -> (f64, f64) {
        let sl = self.layout();
        let xe = self.params.tether.length_m - y[sl.length()];
        self.strain_tensions(
            self.nu,
            |i| (y[sl.modal(i)], y[sl.modal_rate(i)]),
            |i| self.trig.sin_cos(self.ga[i] * xe).1,
        )
    }

    /// The tension used for slack and the axial switch, per `events.tension_station` and
    /// `events.tension_model`.
    pub fn control_tension(&self, out: &Outputs) -> f64 {
        let e = &self.params.events;
        match (e.tension_station, e.tension_model) {
            (TensionStation::Exit, TensionModel::Momentum) => out.tension_exit_n,
            (TensionStation::Satellite, TensionModel::Momentum) => out.tension_sat_n,
            (TensionStation::Exit, TensionModel::Modal) => out.tension_exit_modal_n,
            (TensionStation::Satellite, TensionModel::Modal) => out.tension_sat_modal_n,
        }
    }

    /// The tensions at the drum exit and at the satellite per `events.tension_model` [N].
    pub fn station_tensions(&self, out: &Outputs) -> (f64, f64) {
        match self.params.events.tension_model {
            TensionModel::Momentum => (out.tension_exit_n, out.tension_sat_n),
            TensionModel::Modal => (out.tension_exit_modal_n, out.tension_sat_modal_n),
        }
    }

    /// The larger of the two station tensions (compared with `tether.breaking_load_n`) [N].
    pub fn max_station_tension(&self, out: &Outputs) -> f64 {
        let (a, b) = self.station_tensions(out);
        a.max(b)
    }

    /// A Jacobi-type integral (energy in the orbiting frame) for the locked drum with drag and
    /// thrust off, gravity-gradient model: T₂ − T₀ + V_g + V_e, where T₂ is the kinetic energy
    /// of the motion relative to the orbiting frame, T₀ the centrifugal part, V_g the gravity
    /// potential to the same (first) order as Eq. (11), V_e the strain energy of the whole tether.
    /// Constant when the drum is locked and drag, thrust and damping are off (docs/model.md §5).
    /// Over 80 lines: one quadrature of one energy expression, kept whole so it can be read
    /// against §5 (a test oracle, not on the hot path).
    pub fn jacobi_integral(&self, y: &[f64]) -> f64 {
        let p = &self.params;
        let nu = self.nu;
        let m = p.satellite.mass_kg;
        let rho = p.tether.linear_density_kg_per_m;
        let len = p.tether.length_m;
        let om = self.omega;
        let sl = self.layout();
        let l = y[sl.length()];
        let (alpha, beta) = (y[sl.alpha()], y[sl.beta()]);
        let (ad, bd) = (y[sl.alpha_rate()], y[sl.beta_rate()]);
        let xe = len - l;
        // Relative velocity in A of particle x: ẏ b3 + y (α̇ cos β b1 − β̇ b2) (drum locked).
        // Quadrature over the deployed tether (the integrand is smooth), plus the satellite and
        // the wound part (which only slides: speed ẇ).
        let (sa, ca) = alpha.sin_cos();
        let (sb, cb) = beta.sin_cos();
        let cc = ca * cb;
        let a3b = [-sa, ca * sb, cc];
        let a2b = [0.0, cb, -sb];
        let point = |yy: f64, yd: f64| -> f64 {
            // velocity relative to A in b components
            let v = [yy * ad * cb, -yy * bd, yd];
            let t2 = 0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            // angular velocity of A in N: -ω a2. T1 = v_rel · (ω_A × r), T0 = ½|ω_A × r|².
            // r = yy b3 ; ω_A × r = -ω yy (a2 × b3).
            let a2xb3 = [a2b[1], -a2b[0], 0.0]; // a2 × b3 in b components = (a2_2, -a2_1, 0)
            let wr = [-om * yy * a2xb3[0], -om * yy * a2xb3[1], 0.0];
            let t0 = 0.5 * (wr[0] * wr[0] + wr[1] * wr[1]);
            // gravity potential (first order, relative to D*, including the frame's centripetal
            // acceleration): per unit mass −(3/2)ω²(y·a3)² + ½ω² y² = ω² y²(1 − 3c²)/2.
            let dot3 = yy * a3b[2];
            let vg = 0.5 * om * om * (yy * yy - 3.0 * dot3 * dot3);
            t2 - t0 + vg
        };
        // The Coriolis-like cross term T1 does no work in a steadily rotating frame, so the
        // Jacobi integral is T2 − T0 + V.
        let mut h = 0.0;
        let (gl_x, gl_w) = (self.gl_x, self.gl_w);
        // 4 panels of GL8 for accuracy at ν ≤ 8.
        let panels = 8;
        for pnl in 0..panels {
            let a = l * pnl as f64 / panels as f64;
            let b = l * (pnl + 1) as f64 / panels as f64;
            for k in 0..GL_N {
                let s = 0.5 * (a + b) + 0.5 * (b - a) * gl_x[k];
                let wk = 0.5 * (b - a) * gl_w[k];
                let x = xe + s;
                let mut yy = s;
                let mut yd = 0.0;
                for i in 0..nu {
                    let ph = (self.g[i] * x).sin();
                    yy += y[sl.modal(i)] * ph;
                    yd += y[sl.modal_rate(i)] * ph;
                }
                h += rho * wk * point(yy, yd);
            }
        }
        let mut y_l = l;
        let mut yd_l = 0.0;
        for i in 0..nu {
            y_l += y[sl.modal(i)] * self.sin1[i];
            yd_l += y[sl.modal_rate(i)] * self.sin1[i];
        }
        h += m * point(y_l, yd_l);
        // Wound part: kinetic energy of sliding, ½ρ∫₀^{x_e} ẇ² dx; and the strain energy.
        for i in 0..nu {
            for j in 0..nu {
                let wound = sin_sin(self.gamma[i], self.gamma[j], len)
                    - sin_sin_partial(
                        i == j,
                        PairInv::new(self.g[i], self.g[j]),
                        l,
                        self.sin1[i],
                        self.cos1[i],
                        self.sin1[j],
                        self.cos1[j],
                        (self.g[i] * xe).sin(),
                        (self.g[i] * xe).cos(),
                        (self.g[j] * xe).sin(),
                        (self.g[j] * xe).cos(),
                    );
                h += 0.5 * rho * wound * y[sl.modal_rate(i)] * y[sl.modal_rate(j)];
                h += 0.5 * self.stiffness[i * nu + j] * y[sl.modal(i)] * y[sl.modal(j)];
            }
        }
        h
    }
}

/// The attitude equations (docs/model.md §3): α̈ = 2 W β̇ tan β − 2 (I₃/I₂) W +
/// Q_α/(I₂ cos²β) and β̈ = −W² sin β cos β − 2 (I₃/I₂) β̇ + Q_β/I₂, W = α̇ − ω.
#[inline(always)]
fn attitude_accels<const N: usize>(
    att: &Attitude,
    ints: &MassIntegrals<N>,
    w: f64,
    bd: f64,
    q_alpha: f64,
    q_beta: f64,
) -> (f64, f64) {
    let (sb, cb, i2, i3) = (att.sb, att.cb, ints.i2, ints.i3);
    let (inv_i2, inv_cb) = (1.0 / i2, 1.0 / cb);
    let tb = sb * inv_cb;
    let i3_i2 = i3 * inv_i2;
    let add = 2.0 * w * bd * tb - 2.0 * i3_i2 * w + q_alpha * inv_i2 * (inv_cb * inv_cb);
    let bdd = -w * w * sb * cb - 2.0 * i3_i2 * bd + q_beta * inv_i2;
    (add, bdd)
}

/// Writes dy/dt in the order of the state table: the rates of the coordinates, the
/// accelerations `acc` = (u̇₁, q̈), `angle_acc` = (α̈, β̈), and the impulse rates
/// `impulse_rates` = (|F₁|, |F₂|, τ).
#[inline(always)]
fn write_derivatives<const N: usize>(
    dy: &mut [f64],
    c: &Coords<'_, N>,
    acc: &[f64; MAXN],
    angle_acc: [f64; 2],
    impulse_rates: [f64; 3],
) {
    let sl = StateLayout::new(N);
    dy[sl.length()] = c.u1;
    for i in 0..N {
        dy[sl.modal(i)] = c.uq[i];
        dy[sl.modal_rate(i)] = acc[i + 1];
    }
    dy[sl.alpha()] = c.ad;
    dy[sl.beta()] = c.bd;
    dy[sl.reel_rate()] = acc[0];
    dy[sl.alpha_rate()] = angle_acc[0];
    dy[sl.beta_rate()] = angle_acc[1];
    dy[sl.impulse_inplane()] = impulse_rates[0];
    dy[sl.impulse_outofplane()] = impulse_rates[1];
    dy[sl.impulse_axial()] = impulse_rates[2];
}

/// ∫₀ᴸ sin(γ_i x/L) sin(γ_j x/L) dx.
fn sin_sin(gi: f64, gj: f64, len: f64) -> f64 {
    if (gi - gj).abs() < 1e-12 {
        0.5 * len * (1.0 - (2.0 * gi).sin() / (2.0 * gi))
    } else {
        0.5 * len * ((gi - gj).sin() / (gi - gj) - (gi + gj).sin() / (gi + gj))
    }
}

/// ∫₀ᴸ cos(γ_i x/L) cos(γ_j x/L) dx.
fn cos_cos(gi: f64, gj: f64, len: f64) -> f64 {
    if (gi - gj).abs() < 1e-12 {
        0.5 * len * (1.0 + (2.0 * gi).sin() / (2.0 * gi))
    } else {
        0.5 * len * ((gi - gj).sin() / (gi - gj) + (gi + gj).sin() / (gi + gj))
    }
}

/// Reciprocals 1/(g_i − g_j) and 1/(g_i + g_j) [m] of a pair of wavenumbers, computed once per
/// model so that [`sin_sin_partial`] multiplies instead of dividing (`diff` is 0 for g_i = g_j,
/// where it is not used).
#[derive(Debug, Clone, Copy, Default)]
struct PairInv {
    diff: f64,
    sum: f64,
}

impl PairInv {
    fn new(gi: f64, gj: f64) -> Self {
        Self {
            diff: if gi == gj { 0.0 } else { 1.0 / (gi - gj) },
            sum: 1.0 / (gi + gj),
        }
    }
}

/// ∫_{x_e}^{L} sin(g_i x) sin(g_j x) dx from the sines and cosines at L and x_e; `same` says
/// whether i = j (the wavenumbers are distinct), `inv` is [`PairInv::new`]`(g_i, g_j)`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn sin_sin_partial(
    same: bool,
    inv: PairInv,
    l: f64,
    si1: f64,
    ci1: f64,
    sj1: f64,
    cj1: f64,
    sie: f64,
    cie: f64,
    sje: f64,
    cje: f64,
) -> f64 {
    if same {
        // ½[l − (sin 2gL − sin 2g x_e)/(2g)]
        let s2l = 2.0 * si1 * ci1;
        let s2e = 2.0 * sie * cie;
        0.5 * (l - (s2l - s2e) * inv.sum)
    } else {
        let sin_d_l = si1 * cj1 - ci1 * sj1;
        let sin_d_e = sie * cje - cie * sje;
        let sin_s_l = si1 * cj1 + ci1 * sj1;
        let sin_s_e = sie * cje + cie * sje;
        0.5 * ((sin_d_l - sin_d_e) * inv.diff - (sin_s_l - sin_s_e) * inv.sum)
    }
}

/// The first `n` roots of γ tan γ = μ (μ = ρL/m > 0), γ_k in ((k−1)π, (k−1)π + π/2).
///
/// Eq. (27) as printed ("γL − tan γL = ρL/m") is an OCR garble; this is the fixed-free bar with
/// a tip mass (docs/model.md §2).
pub fn modal_roots(mu: f64, n: usize) -> Vec<f64> {
    let f = |g: f64| g * g.sin() - mu * g.cos();
    (0..n)
        .map(|k| {
            let mut a = k as f64 * std::f64::consts::PI;
            let mut b = a + std::f64::consts::FRAC_PI_2;
            if k == 0 {
                a = 0.0;
            }
            // f(a) = -μ cos(kπ)·... sign differs from f(b) = b sin b: bisection then Newton-free.
            let mut fa = f(a);
            for _ in 0..200 {
                let mid = 0.5 * (a + b);
                let fm = f(mid);
                if fm == 0.0 {
                    return mid;
                }
                if (fm > 0.0) == (fa > 0.0) {
                    a = mid;
                    fa = fm;
                } else {
                    b = mid;
                }
                if b - a < 1e-15 * b.max(1.0) {
                    break;
                }
            }
            0.5 * (a + b)
        })
        .collect()
}

/// The constant mass matrix of (u₁, q̇) (docs/model.md §3), row-major (ν+1)² [kg]:
/// M₀₀ = m + ρL + J/r² (`m_total`), M₀ᵢ = m sin γ_i + ρL(1 − cos γ_i)/γ_i,
/// M_ij = m sin γ_i sin γ_j + ρ∫₀ᴸ φ_iφ_j.
fn mass_matrix(m: f64, rho: f64, len: f64, m_total: f64, gamma: &[f64]) -> Vec<f64> {
    let nu = gamma.len();
    let n = nu + 1;
    let mut mass = vec![0.0; n * n];
    mass[0] = m_total;
    for i in 0..nu {
        let c = m * gamma[i].sin() + rho * len * (1.0 - gamma[i].cos()) / gamma[i];
        mass[i + 1] = c;
        mass[(i + 1) * n] = c;
        for j in 0..nu {
            mass[(i + 1) * n + j + 1] =
                m * gamma[i].sin() * gamma[j].sin() + rho * sin_sin(gamma[i], gamma[j], len);
        }
    }
    mass
}

/// The modal stiffness K_ij = EA ∫₀ᴸ φ_i′φ_j′ (docs/model.md §3), row-major ν² [N/m].
fn stiffness_matrix(ea: f64, len: f64, gamma: &[f64]) -> Vec<f64> {
    let nu = gamma.len();
    let mut stiffness = vec![0.0; nu * nu];
    for i in 0..nu {
        for j in 0..nu {
            stiffness[i * nu + j] =
                ea * gamma[i] * gamma[j] / (len * len) * cos_cos(gamma[i], gamma[j], len);
        }
    }
    stiffness
}

/// `v` (at most `K` long) in a zero-padded fixed-size array.
fn padded<const K: usize>(v: &[f64]) -> [f64; K] {
    let mut a = [0.0; K];
    a[..v.len()].copy_from_slice(v);
    a
}

/// The row-major n×n matrix `v` (n ≤ `K`) in a zero-padded fixed-size array.
fn padded_square<const K: usize>(v: &[f64], n: usize) -> [[f64; K]; K] {
    let mut a = [[0.0; K]; K];
    for (row, src) in a.iter_mut().zip(v.chunks_exact(n.max(1))) {
        row[..n].copy_from_slice(src);
    }
    a
}

/// Inverse of a small symmetric positive-definite matrix (row-major n×n) by nalgebra's
/// Cholesky factorisation. A matrix that is not positive definite (not reachable from
/// validated parameters: it is the Gram matrix of the kinetic energy) gives NaN entries, which
/// [`Model::initial_state_problem`] reports.
fn invert(a: &[f64], n: usize) -> Vec<f64> {
    let m = nalgebra::DMatrix::from_row_slice(n, n, a);
    match nalgebra::Cholesky::new(m) {
        Some(c) => c.inverse().transpose().as_slice().to_vec(),
        None => vec![f64::NAN; n * n],
    }
}

/// Nodes and weights of 8-point Gauss–Legendre on [−1, 1] (Abramowitz & Stegun Table 25.4).
fn gauss_legendre() -> ([f64; GL_N], [f64; GL_N]) {
    let x = [
        -0.960_289_856_497_536_2,
        -0.796_666_477_413_626_7,
        -0.525_532_409_916_329,
        -0.183_434_642_495_649_8,
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_2,
    ];
    let w = [
        0.101_228_536_290_376_3,
        0.222_381_034_453_374_5,
        0.313_706_645_877_887_3,
        0.362_683_783_378_362,
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    (x, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On each piece of a side thruster's law the force and the impulse rate are the whole
    /// law's clamp(d) and |clamp(d)| inside the piece's interval; the two pieces at a kink
    /// agree there (so a step that runs a little past a kink continues the law without a jump);
    /// `containing` finds the piece of every d off the kinks and none on them.
    #[test]
    fn side_pieces_are_the_smooth_pieces_of_the_clamped_law() {
        let lim = 5.0;
        for (k, at) in [-lim, 0.0, lim].into_iter().enumerate() {
            let (below, above) = (SidePiece::ORDERED[k], SidePiece::ORDERED[k + 1]);
            assert_eq!(below.force_and_rate(at, lim), above.force_and_rate(at, lim));
            assert_eq!(SidePiece::containing(at, lim), None, "{at}");
            assert_eq!(SidePiece::meeting_at(at, lim), Some((below, above)), "{at}");
        }
        assert_eq!(SidePiece::meeting_at(0.1, lim), None);
        for d in [-12.0, -5.5, -4.0, -0.1, 0.1, 3.0, 4.999, 7.0] {
            let piece = SidePiece::containing(d, lim).expect("off the kinks");
            let whole = SidePiece::Whole.force_and_rate(d, lim);
            assert_eq!(piece.force_and_rate(d, lim), whole, "{d}: {piece:?}");
        }
        assert_eq!(SidePiece::containing(f64::NAN, lim), None);
        // Past its kink a piece keeps its own formula: F = d beyond the clamp, rate −d for d > 0.
        assert_eq!(SidePiece::Positive.force_and_rate(6.0, lim), (6.0, 6.0));
        assert_eq!(SidePiece::Negative.force_and_rate(0.5, lim), (0.5, -0.5));
        assert_eq!(SidePiece::Low.force_and_rate(-4.0, lim), (-lim, lim));
    }

    #[test]
    fn modal_station_tensions_from_the_state_are_the_evaluated_ones() {
        // Partly retrieved, with the modes deflected and moving (damping on, so the q̇ term
        // counts): the state-only formula must give the evaluation's modal tensions.
        let mut p = Params::paper_thrust();
        p.tether.modes = 3;
        p.tether.damping_pa_s = 4e10;
        let model = Model::new(&p);
        let sl = model.layout();
        let mut y = model.initial_state();
        y[sl.length()] = 0.37 * p.tether.length_m;
        for (i, (q, qd)) in [(80.0, -2.0), (-15.0, 3.0), (4.0, 1.0)].iter().enumerate() {
            y[sl.modal(i)] = *q;
            y[sl.modal_rate(i)] = *qd;
        }
        let mut dy = vec![0.0; model.dim()];
        let mut out = Outputs::default();
        model.evaluate(0.0, &y, &Latches::default(), &mut dy, &mut out, None);
        let (exit, sat) = model.modal_station_tensions(&y);
        for (got, want) in [
            (exit, out.tension_exit_modal_n),
            (sat, out.tension_sat_modal_n),
        ] {
            assert!((got - want).abs() <= 1e-12 * want.abs(), "{got} vs {want}");
        }
        assert!(
            exit.abs() > 10.0 && sat.abs() > 10.0,
            "{exit} {sat}: not a test"
        );
    }

    #[test]
    fn the_altitude_floor_is_below_every_computed_altitude() {
        // The tracker skips a point's cosines when this floor is above the lowest altitude so
        // far, which leaves the minimum bit-for-bit as it was only if no computed altitude is
        // ever below the floor: checked over distances from 0 to R/2 (both signs) and angles
        // that put the satellite on, near and far from the line through the Earth's centre
        // (cos α cos β = ±1 give the exact minimum, where rounding alone separates the two).
        let model = Model::new(&Params::paper_thrust());
        let sl = model.layout();
        let mut y = model.initial_state();
        let r = model.radius;
        let mut tight: f64 = f64::INFINITY;
        for k in 0..=400 {
            let d = (k as f64 / 400.0 - 0.5) * r;
            y[sl.length()] = d;
            for i in 0..model.nu {
                y[sl.modal(i)] = 0.0;
            }
            assert_eq!(model.satellite_distance_m(&y), d);
            let floor = model.satellite_altitude_floor_m(d);
            for (a, b) in [
                (0.0, 0.0),
                (std::f64::consts::PI, 0.0),
                (1e-9, -1e-9),
                (0.3, 1.2),
            ] {
                y[sl.alpha()] = a;
                y[sl.beta()] = b;
                let h = model.satellite_altitude_m(&y);
                assert!(
                    h >= floor,
                    "d {d}, angles {a} {b}: altitude {h} below floor {floor}"
                );
                tight = tight.min(h - floor);
            }
        }
        // The floor is the minimum less its slack (1e-12 R, about 7 µm), not a loose bound.
        assert!(tight < 1e-11 * r, "{tight}");
        assert_eq!(model.satellite_altitude_floor_m(0.6 * r), f64::NEG_INFINITY);
        assert_eq!(
            model.satellite_altitude_floor_m(f64::NAN),
            f64::NEG_INFINITY
        );
    }

    #[test]
    fn modal_roots_satisfy_characteristic_equation() {
        for mu in [0.01, 0.9, 5.0] {
            let g = modal_roots(mu, 6);
            for (k, gk) in g.iter().enumerate() {
                assert!(
                    (gk * gk.tan() - mu).abs() < 1e-9 * mu.max(1.0),
                    "mu {mu} k {k} g {gk}"
                );
                assert!(*gk > k as f64 * std::f64::consts::PI);
            }
        }
    }

    #[test]
    fn mass_matrix_inverses_are_inverses() {
        // M·M⁻¹ = I to round-off for the full (u₁, q̇) matrix and the locked modal block, for
        // every ν; a matrix that is not positive definite gives NaN rather than garbage.
        for nu in 1..=MAXM {
            let mut p = Params::paper_thrust();
            p.tether.modes = nu;
            let model = Model::new(&p);
            let n = nu + 1;
            for i in 0..n {
                for j in 0..n {
                    let mm: f64 = (0..n)
                        .map(|k| model.mass[i * n + k] * model.minv[k * n + j])
                        .sum();
                    let id = if i == j { 1.0 } else { 0.0 };
                    assert!((mm - id).abs() < 1e-12, "nu {nu} ({i}, {j}): {mm}");
                }
            }
            for i in 0..nu {
                for j in 0..nu {
                    let mm: f64 = (0..nu)
                        .map(|k| model.mass[(i + 1) * n + k + 1] * model.minv_locked[k * nu + j])
                        .sum();
                    let id = if i == j { 1.0 } else { 0.0 };
                    assert!((mm - id).abs() < 1e-12, "locked nu {nu} ({i}, {j}): {mm}");
                }
            }
        }
        assert!(invert(&[1.0, 2.0, 2.0, 1.0], 2).iter().all(|v| v.is_nan()));
    }

    #[test]
    fn modal_mass_and_stiffness_are_diagonal() {
        // Orthogonality of the tip-mass bar modes (docs/model.md §2): the printed Eq. (27)
        // would couple them; with γ tan γ = ρL/m the off-diagonal entries vanish.
        let mut p = Params::paper_thrust();
        p.tether.modes = 5;
        let md = Model::new(&p);
        let n = md.nu + 1;
        for i in 0..md.nu {
            for j in 0..md.nu {
                if i != j {
                    let mij = md.mass[(i + 1) * n + j + 1];
                    let scale =
                        (md.mass[(i + 1) * n + i + 1] * md.mass[(j + 1) * n + j + 1]).sqrt();
                    assert!(mij.abs() < 1e-9 * scale, "M[{i}][{j}] = {mij}");
                    let kij = md.stiffness[i * md.nu + j];
                    let ks = (md.stiffness[i * md.nu + i] * md.stiffness[j * md.nu + j]).sqrt();
                    assert!(kij.abs() < 1e-9 * ks, "K[{i}][{j}] = {kij}");
                }
            }
        }
    }

    #[test]
    fn partial_integral_matches_quadrature() {
        let len = 1.0e5;
        let g = modal_roots(0.9, 3);
        for &l in &[9.0, 5000.0, 1.0e5] {
            let xe = len - l;
            for i in 0..3 {
                for j in 0..3 {
                    let (gi, gj) = (g[i] / len, g[j] / len);
                    let v = sin_sin_partial(
                        i == j,
                        PairInv::new(gi, gj),
                        l,
                        g[i].sin(),
                        g[i].cos(),
                        g[j].sin(),
                        g[j].cos(),
                        (gi * xe).sin(),
                        (gi * xe).cos(),
                        (gj * xe).sin(),
                        (gj * xe).cos(),
                    );
                    let n = 20000;
                    let h = l / n as f64;
                    let mut s = 0.0;
                    for k in 0..n {
                        let x = xe + (k as f64 + 0.5) * h;
                        s += (gi * x).sin() * (gj * x).sin() * h;
                    }
                    assert!(
                        (v - s).abs() < 1e-6 * l.max(1.0),
                        "l {l} i {i} j {j}: {v} vs {s}"
                    );
                }
            }
        }
    }
}
