//! The parameter tree of one retrieval: every physical constant, gain, threshold, initial
//! condition and solver setting, with its unit, meaning, valid range, default and source, plus the
//! named presets of the paper's cases.
//!
//! The tree is plain data (serde derives, no file format): the runner reads and writes it as TOML.
//! [`Params::validate`] checks every range and names the offending key; [`PARAM_DOCS`] is the
//! per-key documentation table (a test keeps it in step with the struct).

use serde::{Deserialize, Serialize};

/// Error in a parameter value: the dotted key and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{key}` = {value}: expected {expected}")]
pub struct ParamError {
    /// Dotted key, e.g. `tether.modes`.
    pub key: String,
    /// The offending value as text.
    pub value: String,
    /// What a valid value looks like.
    pub expected: String,
}

/// Gravity model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GravityModel {
    /// First-order gravity gradient of the paper's Eq. (11), g₀ = ω²R.
    Gradient,
    /// Exact inverse-square central gravity, evaluated along the tether by fixed-order
    /// Gauss–Legendre quadrature (the orbiter still flies the circular orbit of rate ω).
    InverseSquare,
}

/// Where the tether tension used for slack detection and the axial-thruster switch is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TensionStation {
    /// At the drum exit (the Orbiter end, where a reel tensiometer measures it).
    Exit,
    /// At the satellite attachment.
    Satellite,
}

/// How the tension is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TensionModel {
    /// Momentum balance of the deployed tether and satellite along the tether (the paper's
    /// "modal acceleration" view): converges fast in ν (see docs/model.md).
    Momentum,
    /// Viscoelastic modal strain EA·w′ + F·A·ẇ′ at the station: converges slowly in ν.
    Modal,
}

/// What happens when the deployed length reaches the tether length while the torque law pays out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TetherEndAction {
    /// The drum brake stops the reel (an inelastic stop, docs/model.md §4), holds while the
    /// law would pay out and releases when it commands reel-in; the run goes on.
    Brake,
    /// The run ends with outcome `tether_end`.
    Stop,
}

/// How the longitudinal modal coordinates start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialModes {
    /// Static equilibrium of the modes under the initial loads (no start-up transient).
    Static,
    /// All modal coordinates zero (unstretched tether: excites longitudinal oscillation).
    Zero,
}

/// Integration method (see `docs/model.md` for the work-precision comparison).
pub use crate::ode::Method;

/// Orbit of the drum centre D* (circular, polar).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Orbit {
    /// Altitude of D* above the equatorial Earth radius [m]. Range 150e3..=2000e3.
    pub altitude_m: f64,
    /// Earth equatorial radius [m]. WGS-84.
    pub earth_radius_m: f64,
    /// Earth gravitational parameter μ [m³/s²]. WGS-84 / EGM-96.
    pub mu_m3_per_s2: f64,
    /// Earth rotation rate Ω [rad/s] (sidereal). 0 turns the rotating-atmosphere term off.
    pub earth_rate_rad_per_s: f64,
    /// Orbit phase ωt at t = 0 [rad]: angle between the polar axis and E*D*.
    pub phase_rad: f64,
}

/// The satellite S (a particle).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Satellite {
    /// Mass m [kg]. Range (0, 1e5].
    pub mass_kg: f64,
    /// Drag coefficient C_D [-]. Range [0, 5].
    pub drag_coefficient: f64,
    /// Drag reference area A_S [m²]. Range [0, 100].
    pub drag_area_m2: f64,
}

/// The tether T: straight, extensible, massive; the whole length L is elastic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tether {
    /// Total tether length L, wound plus deployed [m]. Range (0, 1e6].
    pub length_m: f64,
    /// Linear density ρ [kg/m]. Range (0, 1].
    pub linear_density_kg_per_m: f64,
    /// Diameter d [m]; cross-section A_T = πd²/4. Range (0, 0.1].
    pub diameter_m: f64,
    /// Young's modulus E [Pa] of the cross-section A_T. Range (0, 1e12].
    pub elastic_modulus_pa: f64,
    /// Kelvin–Voigt viscous coefficient F [Pa·s] (stress = E·strain + F·strain rate). Range [0, 1e13].
    pub damping_pa_s: f64,
    /// Normal drag coefficient c_d of the tether [-]. Range [0, 5].
    pub drag_coefficient: f64,
    /// Number of longitudinal modes ν [-]. Range 1..=8.
    pub modes: usize,
    /// Breaking load [N]: a tension above it at either end ends the run (outcome
    /// `tether_broken`). Range (0, 1e9].
    pub breaking_load_n: f64,
}

/// The reel drum D.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drum {
    /// Drum radius r [m]. Range (0, 10].
    pub radius_m: f64,
    /// Axial moment of inertia J [kg·m²]. Range [0, 1e4].
    pub inertia_kg_m2: f64,
    /// Drum locked: deployed length held (stationkeeping); the torque law is not used.
    pub locked: bool,
}

/// The reel torque (tension) control law, Eqs. (28)–(29), and the terminal reel-in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Control {
    /// Retrieval rate ε of the commanded length ℓ_c = ℓ₀·exp(−εt) [1/s]. Range [0, 1e-2].
    pub retrieval_rate_per_s: f64,
    /// Gain on ω·α̇ in the angle feedback of Eq. (28) [-]. Printed as 1.
    pub gain_alpha_rate: f64,
    /// Gain on ω·β̇ in the angle feedback of Eq. (28) [-]. Printed as 1.
    pub gain_beta_rate: f64,
    /// Gain on ω²·α in the angle feedback of Eq. (28) [-]. Printed as 1.
    pub gain_alpha: f64,
    /// Gain on ω²·β in the angle feedback of Eq. (28) [-]. Printed as 1.
    pub gain_beta: f64,
    /// Reel-in speed commanded once the axial thruster is on [m/s]. Range [0, 10]. 0 keeps Eq. (29).
    pub final_reel_rate_m_per_s: f64,
    /// Gain k_v of the terminal reel-speed servo u̇₁ = k_v(−v_f − u₁) [1/s]. Range [0, 1].
    /// 0 tracks a length ramp through the full torque law instead.
    pub final_rate_gain_per_s: f64,
}

/// Side and tether-aligned thrusters on the satellite, Eqs. (30)–(35).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Thrusters {
    /// In-plane side thruster (force along b₁) available.
    pub inplane: bool,
    /// Out-of-plane side thruster (force along b₂) available.
    pub outofplane: bool,
    /// Tether-aligned thruster (force along b₃, away from the Orbiter) available.
    pub axial: bool,
    /// Damping factor ζ of Eqs. (30)–(31) [-]. Range [0, 100].
    pub zeta: f64,
    /// In-plane thruster latches on when α first falls to this value [rad]. Range [−π/2, 0].
    pub inplane_threshold_rad: f64,
    /// Out-of-plane thruster latches on when |β| first reaches this value [rad]. Range [0, π/2].
    pub outofplane_threshold_rad: f64,
    /// Saturation of each physical side force |F₁|, |F₂| [N]. Range [0, 1e3].
    pub side_limit_n: f64,
    /// Tether-aligned thrust τ once on [N]. Range [0, 1e3].
    pub axial_thrust_n: f64,
    /// The axial thruster latches on when the natural tension first falls below this [N]. Range [0, 1e4].
    pub axial_tension_threshold_n: f64,
}

/// Initial state at t = 0 (end of stationkeeping).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Deployed unstretched length ℓ₀ = rθ(0) [m]; also ℓ_c(0). Range (completion length, tether length].
    pub length_m: f64,
    /// Reel rate u₁(0) = rθ̇ [m/s] (negative reels in). Range [−100, 100].
    pub length_rate_m_per_s: f64,
    /// In-plane angle α(0) [rad]. Range (−π/2, π/2).
    pub alpha_rad: f64,
    /// Out-of-plane angle β(0) [rad]. Range (−π/2, π/2).
    pub beta_rad: f64,
    /// α̇(0) [rad/s]. Range [−0.1, 0.1].
    pub alpha_rate_rad_per_s: f64,
    /// β̇(0) [rad/s]. Range [−0.1, 0.1].
    pub beta_rate_rad_per_s: f64,
    /// How the modal coordinates start.
    pub modes: InitialModes,
}

/// Gravity and atmosphere.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Environment {
    /// Gravity model.
    pub gravity: GravityModel,
    /// Scale on the atmosphere density (Vallado Table 8-4) [-]. 0 turns drag off. Range [0, 100].
    pub density_scale: f64,
}

/// Termination, events and the tension used for them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Events {
    /// Retrieval is complete when the deployed length reaches this [m]. Range (0, initial length).
    pub completion_length_m: f64,
    /// Wrap-up when |α| or |β| passes this [rad]. Range (0, π/2].
    pub wrapup_limit_rad: f64,
    /// Time limit [s]. Range (0, 1e7].
    pub time_limit_s: f64,
    /// Stop the run when the tension falls to zero (the paper's dashed curves end there).
    pub stop_at_slack: bool,
    /// Where slack and the axial switch read the tension.
    pub tension_station: TensionStation,
    /// How the tension is computed for slack, the axial switch and the breaking load.
    pub tension_model: TensionModel,
    /// What the drum does when the whole tether is deployed.
    pub at_tether_end: TetherEndAction,
    /// The run ends (outcome `altitude_floor`) when the satellite's altitude falls below this
    /// [m]. Range [0, orbit altitude).
    pub min_satellite_altitude_m: f64,
}

/// Integrator settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solver {
    /// Method.
    pub method: Method,
    /// Relative tolerance [-]. Range [1e-14, 1e-2].
    pub rtol: f64,
    /// Absolute tolerance on the scaled state (m, rad, m/s, rad/s ÷ ω, N·s) [-]. Range [1e-16, 1].
    pub atol: f64,
    /// Largest step [s]. Range (0, 1e5].
    pub max_step_s: f64,
    /// Event times are located to this [s]. Range [1e-12, 10].
    pub event_tol_s: f64,
    /// Step budget per run. Range 1..=1e9.
    pub max_steps: u64,
}

/// All parameters of one retrieval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Orbit of the drum centre.
    pub orbit: Orbit,
    /// Satellite.
    pub satellite: Satellite,
    /// Tether.
    pub tether: Tether,
    /// Reel drum.
    pub drum: Drum,
    /// Torque law.
    pub control: Control,
    /// Thrusters.
    pub thrusters: Thrusters,
    /// Initial state.
    pub initial: Initial,
    /// Gravity and atmosphere.
    pub environment: Environment,
    /// Termination and events.
    pub events: Events,
    /// Integrator.
    pub solver: Solver,
}

/// Breaking load of the default tether [N]: the Kevlar 29 yarn tensile strength, 2920 MPa
/// (DuPont, *Kevlar Aramid Fiber Technical Guide*, table of yarn properties), times the solid
/// 2 mm cross-section π(1 mm)² = 3.1416×10⁻⁶ m² (the section that also gives the default
/// 4.5 kg/km): 9.17 kN. A [Choice] in docs/model.md §6.
pub const KEVLAR_2MM_BREAKING_LOAD_N: f64 = 2.92e9 * std::f64::consts::PI * 1.0e-6;

/// A named preset.
#[derive(Debug, Clone, Copy)]
pub struct Preset {
    /// Name used on the command line.
    pub name: &'static str,
    /// What it reproduces.
    pub description: &'static str,
    /// Constructor.
    pub build: fn() -> Params,
}

/// The named presets.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "paper-thrust",
        description: "Figs. 1-5, solid curves: tension + thrust control, eps = 1.27e-4 1/s",
        build: Params::paper_thrust,
    },
    Preset {
        name: "paper-tension-only",
        description:
            "Figs. 1-4, dashed curves: tension control alone (thrusters off), eps = 1.27e-4 1/s",
        build: Params::paper_tension_only,
    },
    Preset {
        name: "paper-fast",
        description: "Figs. 6-9: tension + thrust control, faster retrieval eps = 2.00e-4 1/s",
        build: Params::paper_fast,
    },
    Preset {
        name: "stationkeeping",
        description:
            "Drum locked at 100 km, thrusters off: libration about the stationkeeping state",
        build: Params::stationkeeping,
    },
];

impl Preset {
    /// Looks a preset up by name.
    pub fn by_name(name: &str) -> Option<&'static Preset> {
        PRESETS.iter().find(|p| p.name == name)
    }
}

impl Default for Params {
    fn default() -> Self {
        Self::paper_thrust()
    }
}

impl Params {
    /// Figs. 1–5 with thrust: the paper's Sec. II case, ε = 1.27 read as 1.27×10⁻⁴ s⁻¹
    /// (the only reading for which ℓ_c(6.65 h) ≈ 5 km, docs/model.md §4), α₀ = −0.1, β₀ = 0.1 rad,
    /// 100 km, polar orbit, 450 kg satellite (the paper's impulse is quoted "for a 450-kg
    /// satellite"). The parameters the paper leaves out are chosen in `docs/model.md` §6
    /// ("Parameter set") within their plausible ranges: a 2 mm Kevlar tether (4.5 kg/km,
    /// EA = 1.5×10⁵ N, F/E = 1 s, c_d = 2.2), a 1.6 m sphere (C_D = 2.2), J/r² = 50 kg, Vallado's
    /// mean atmosphere and a 233 km Shuttle altitude — the altitude at which stationkeeping at
    /// 100 km has the paper's end-of-stationkeeping angles (α ≈ −0.05, |β| ≈ 0.004 rad). With
    /// them `tether paper` (results/paper/README.md) reproduces the slack time and length and
    /// both impulses within the tolerances of `tests/paper.rs`; the retrieval time is 6 % long.
    /// (Over 80 lines: one struct literal naming every parameter.)
    pub fn paper_thrust() -> Self {
        Params {
            orbit: Orbit {
                altitude_m: 233.0e3,
                earth_radius_m: 6_378_137.0,
                mu_m3_per_s2: 3.986_004_418e14,
                earth_rate_rad_per_s: 7.292_115_9e-5,
                phase_rad: 0.0,
            },
            satellite: Satellite {
                mass_kg: 450.0,
                drag_coefficient: 2.2,
                drag_area_m2: std::f64::consts::PI * 0.8 * 0.8,
            },
            tether: Tether {
                length_m: 100.0e3,
                linear_density_kg_per_m: 4.5e-3,
                diameter_m: 2.0e-3,
                elastic_modulus_pa: 4.8e10,
                damping_pa_s: 4.8e10,
                drag_coefficient: 2.2,
                modes: 2,
                breaking_load_n: KEVLAR_2MM_BREAKING_LOAD_N,
            },
            drum: Drum {
                radius_m: 0.3,
                inertia_kg_m2: 4.5,
                locked: false,
            },
            control: Control {
                retrieval_rate_per_s: 1.27e-4,
                gain_alpha_rate: 1.0,
                gain_beta_rate: 1.0,
                gain_alpha: 1.0,
                gain_beta: 1.0,
                final_reel_rate_m_per_s: 1.0,
                final_rate_gain_per_s: 0.01,
            },
            thrusters: Thrusters {
                inplane: true,
                outofplane: true,
                axial: true,
                zeta: 10.0,
                inplane_threshold_rad: -0.35,
                outofplane_threshold_rad: 0.35,
                side_limit_n: 5.0,
                axial_thrust_n: 2.0,
                axial_tension_threshold_n: 2.0,
            },
            initial: Initial {
                length_m: 100.0e3,
                length_rate_m_per_s: 0.0,
                alpha_rad: -0.1,
                beta_rad: 0.1,
                alpha_rate_rad_per_s: 0.0,
                beta_rate_rad_per_s: 0.0,
                modes: InitialModes::Static,
            },
            environment: Environment {
                gravity: GravityModel::Gradient,
                density_scale: 1.0,
            },
            events: Events {
                completion_length_m: 9.0,
                wrapup_limit_rad: std::f64::consts::FRAC_PI_2,
                time_limit_s: 40.0 * 3600.0,
                stop_at_slack: true,
                tension_station: TensionStation::Exit,
                tension_model: TensionModel::Momentum,
                at_tether_end: TetherEndAction::Brake,
                min_satellite_altitude_m: 100.0e3,
            },
            solver: Solver {
                method: Method::Dopri5,
                rtol: 1e-6,
                atol: 1e-8,
                max_step_s: 600.0,
                event_tol_s: 1e-6,
                max_steps: 5_000_000,
            },
        }
    }

    /// Figs. 1–4 dashed curves: as [`Params::paper_thrust`] with all three thrusters off.
    pub fn paper_tension_only() -> Self {
        let mut p = Self::paper_thrust();
        p.thrusters.inplane = false;
        p.thrusters.outofplane = false;
        p.thrusters.axial = false;
        p
    }

    /// Figs. 6–9: as [`Params::paper_thrust`] with ε = 2.00×10⁻⁴ s⁻¹.
    pub fn paper_fast() -> Self {
        let mut p = Self::paper_thrust();
        p.control.retrieval_rate_per_s = 2.0e-4;
        p
    }

    /// Stationkeeping: drum locked at 100 km, drag and thrusters as in the paper case but all
    /// thrusters off, starting at α = β = 0, 12 h limit. Used to check the end-of-stationkeeping
    /// angles: α librates about the drag equilibrium (time mean −0.051 rad at 233 km), β
    /// responds to the rotating atmosphere (amplitude 0.0042 rad); the paper quotes about −0.05
    /// and 0.004 rad.
    pub fn stationkeeping() -> Self {
        let mut p = Self::paper_tension_only();
        p.drum.locked = true;
        p.initial.alpha_rad = 0.0;
        p.initial.beta_rad = 0.0;
        p.events.time_limit_s = 12.0 * 3600.0;
        p
    }

    /// Checks every range; the error names the dotted key. Long because it is a table, one
    /// (key, value, range) row per parameter, then the ranges that depend on other parameters.
    pub fn validate(&self) -> Result<(), ParamError> {
        use std::f64::consts::{FRAC_PI_2, PI};
        let p = self;
        let mut checks: Vec<(&str, f64, RangeKind)> = vec![
            (
                "orbit.altitude_m",
                p.orbit.altitude_m,
                RangeKind::Closed(150e3, 2000e3),
            ),
            (
                "orbit.earth_radius_m",
                p.orbit.earth_radius_m,
                RangeKind::Closed(6.0e6, 7.0e6),
            ),
            (
                "orbit.mu_m3_per_s2",
                p.orbit.mu_m3_per_s2,
                RangeKind::Closed(3.0e14, 5.0e14),
            ),
            (
                "orbit.earth_rate_rad_per_s",
                p.orbit.earth_rate_rad_per_s,
                RangeKind::Closed(0.0, 1e-3),
            ),
            (
                "orbit.phase_rad",
                p.orbit.phase_rad,
                RangeKind::Closed(-2.0 * PI, 2.0 * PI),
            ),
            (
                "satellite.mass_kg",
                p.satellite.mass_kg,
                RangeKind::OpenClosed(0.0, 1e5),
            ),
            (
                "satellite.drag_coefficient",
                p.satellite.drag_coefficient,
                RangeKind::Closed(0.0, 5.0),
            ),
            (
                "satellite.drag_area_m2",
                p.satellite.drag_area_m2,
                RangeKind::Closed(0.0, 100.0),
            ),
            (
                "tether.length_m",
                p.tether.length_m,
                RangeKind::OpenClosed(0.0, 1e6),
            ),
            (
                "tether.linear_density_kg_per_m",
                p.tether.linear_density_kg_per_m,
                RangeKind::OpenClosed(0.0, 1.0),
            ),
            (
                "tether.diameter_m",
                p.tether.diameter_m,
                RangeKind::OpenClosed(0.0, 0.1),
            ),
            (
                "tether.elastic_modulus_pa",
                p.tether.elastic_modulus_pa,
                RangeKind::OpenClosed(0.0, 1e12),
            ),
            (
                "tether.damping_pa_s",
                p.tether.damping_pa_s,
                RangeKind::Closed(0.0, 1e13),
            ),
            (
                "tether.drag_coefficient",
                p.tether.drag_coefficient,
                RangeKind::Closed(0.0, 5.0),
            ),
            (
                "drum.radius_m",
                p.drum.radius_m,
                RangeKind::OpenClosed(0.0, 10.0),
            ),
            (
                "drum.inertia_kg_m2",
                p.drum.inertia_kg_m2,
                RangeKind::Closed(0.0, 1e4),
            ),
            (
                "control.retrieval_rate_per_s",
                p.control.retrieval_rate_per_s,
                RangeKind::Closed(0.0, 1e-2),
            ),
            (
                "control.gain_alpha_rate",
                p.control.gain_alpha_rate,
                RangeKind::Closed(-100.0, 100.0),
            ),
            (
                "control.gain_beta_rate",
                p.control.gain_beta_rate,
                RangeKind::Closed(-100.0, 100.0),
            ),
            (
                "control.gain_alpha",
                p.control.gain_alpha,
                RangeKind::Closed(-100.0, 100.0),
            ),
            (
                "control.gain_beta",
                p.control.gain_beta,
                RangeKind::Closed(-100.0, 100.0),
            ),
            (
                "control.final_reel_rate_m_per_s",
                p.control.final_reel_rate_m_per_s,
                RangeKind::Closed(0.0, 10.0),
            ),
            (
                "control.final_rate_gain_per_s",
                p.control.final_rate_gain_per_s,
                RangeKind::Closed(0.0, 1.0),
            ),
            (
                "thrusters.zeta",
                p.thrusters.zeta,
                RangeKind::Closed(0.0, 100.0),
            ),
            (
                "thrusters.inplane_threshold_rad",
                p.thrusters.inplane_threshold_rad,
                RangeKind::Closed(-FRAC_PI_2, 0.0),
            ),
            (
                "thrusters.outofplane_threshold_rad",
                p.thrusters.outofplane_threshold_rad,
                RangeKind::Closed(0.0, FRAC_PI_2),
            ),
            (
                "thrusters.side_limit_n",
                p.thrusters.side_limit_n,
                RangeKind::Closed(0.0, 1e3),
            ),
            (
                "thrusters.axial_thrust_n",
                p.thrusters.axial_thrust_n,
                RangeKind::Closed(0.0, 1e3),
            ),
            (
                "thrusters.axial_tension_threshold_n",
                p.thrusters.axial_tension_threshold_n,
                RangeKind::Closed(0.0, 1e4),
            ),
            (
                "initial.length_rate_m_per_s",
                p.initial.length_rate_m_per_s,
                RangeKind::Closed(-100.0, 100.0),
            ),
            (
                "initial.alpha_rad",
                p.initial.alpha_rad,
                RangeKind::Open(-FRAC_PI_2, FRAC_PI_2),
            ),
            (
                "initial.beta_rad",
                p.initial.beta_rad,
                RangeKind::Open(-FRAC_PI_2, FRAC_PI_2),
            ),
            (
                "initial.alpha_rate_rad_per_s",
                p.initial.alpha_rate_rad_per_s,
                RangeKind::Closed(-0.1, 0.1),
            ),
            (
                "initial.beta_rate_rad_per_s",
                p.initial.beta_rate_rad_per_s,
                RangeKind::Closed(-0.1, 0.1),
            ),
            (
                "environment.density_scale",
                p.environment.density_scale,
                RangeKind::Closed(0.0, 100.0),
            ),
            (
                "events.wrapup_limit_rad",
                p.events.wrapup_limit_rad,
                RangeKind::OpenClosed(0.0, FRAC_PI_2),
            ),
            (
                "events.time_limit_s",
                p.events.time_limit_s,
                RangeKind::OpenClosed(0.0, 1e7),
            ),
            ("solver.rtol", p.solver.rtol, RangeKind::Closed(1e-14, 1e-2)),
            ("solver.atol", p.solver.atol, RangeKind::Closed(1e-16, 1.0)),
            (
                "solver.max_step_s",
                p.solver.max_step_s,
                RangeKind::OpenClosed(0.0, 1e5),
            ),
            (
                "solver.event_tol_s",
                p.solver.event_tol_s,
                RangeKind::Closed(1e-12, 10.0),
            ),
        ];
        checks.push((
            "tether.breaking_load_n",
            p.tether.breaking_load_n,
            RangeKind::OpenClosed(0.0, 1e9),
        ));
        checks.push((
            "events.min_satellite_altitude_m",
            p.events.min_satellite_altitude_m,
            RangeKind::ClosedOpen(0.0, p.orbit.altitude_m),
        ));
        checks.push((
            "initial.length_m",
            p.initial.length_m,
            RangeKind::OpenClosed(p.events.completion_length_m.max(0.0), p.tether.length_m),
        ));
        checks.push((
            "events.completion_length_m",
            p.events.completion_length_m,
            RangeKind::Open(0.0, p.initial.length_m),
        ));
        for (key, value, range) in checks {
            range.check(key, value)?;
        }
        if !(1..=MAX_MODES).contains(&p.tether.modes) {
            return Err(ParamError {
                key: "tether.modes".into(),
                value: p.tether.modes.to_string(),
                expected: format!("an integer from 1 to {MAX_MODES}"),
            });
        }
        if !(1..=MAX_STEPS_LIMIT).contains(&p.solver.max_steps) {
            return Err(ParamError {
                key: "solver.max_steps".into(),
                value: p.solver.max_steps.to_string(),
                expected: format!("an integer from 1 to {MAX_STEPS_LIMIT}"),
            });
        }
        Ok(())
    }
}

/// Largest supported number of longitudinal modes ν.
pub const MAX_MODES: usize = 8;

/// Largest accepted `solver.max_steps`: 1e9 steps of the cheapest method are hours of
/// computing, so a larger budget is a typing error rather than a request.
pub const MAX_STEPS_LIMIT: u64 = 1_000_000_000;

enum RangeKind {
    Closed(f64, f64),
    Open(f64, f64),
    OpenClosed(f64, f64),
    ClosedOpen(f64, f64),
}

impl RangeKind {
    fn check(&self, key: &str, v: f64) -> Result<(), ParamError> {
        let (ok, expected) = match *self {
            RangeKind::Closed(a, b) => (v >= a && v <= b, format!("a finite number in [{a}, {b}]")),
            RangeKind::Open(a, b) => (v > a && v < b, format!("a finite number in ({a}, {b})")),
            RangeKind::OpenClosed(a, b) => {
                (v > a && v <= b, format!("a finite number in ({a}, {b}]"))
            }
            RangeKind::ClosedOpen(a, b) => {
                (v >= a && v < b, format!("a finite number in [{a}, {b})"))
            }
        };
        if ok && v.is_finite() {
            Ok(())
        } else {
            Err(ParamError {
                key: key.into(),
                value: v.to_string(),
                expected,
            })
        }
    }
}

/// Documentation of one parameter key.
#[derive(Debug, Clone, Copy)]
pub struct ParamDoc {
    /// Dotted key.
    pub key: &'static str,
    /// Unit (SI), or "-" for dimensionless, "" for flags and choices.
    pub unit: &'static str,
    /// Meaning and valid range.
    pub meaning: &'static str,
    /// Where the default comes from.
    pub source: &'static str,
}

macro_rules! docs {
    ($( $key:literal, $unit:literal, $meaning:literal, $source:literal; )*) => {
        &[ $( ParamDoc { key: $key, unit: $unit, meaning: $meaning, source: $source }, )* ]
    };
}

/// Per-key documentation: unit, meaning with range, and the source of the default value.
pub const PARAM_DOCS: &[ParamDoc] = docs! {
    "orbit.altitude_m", "m", "altitude of the drum centre D* (circular polar orbit), 150e3..2000e3", "chosen in 220e3..300e3 (TSS-1 flew at 296 km; a 100 km downward deployment to ~130 km puts the Shuttle near 230 km): 233 km gives the paper's stationkeeping angles -0.05 and 0.004 rad at 100 km (docs/model.md sec. 6)";
    "orbit.earth_radius_m", "m", "Earth equatorial radius", "WGS-84";
    "orbit.mu_m3_per_s2", "m^3/s^2", "Earth gravitational parameter mu; omega = sqrt(mu/R^3)", "WGS-84";
    "orbit.earth_rate_rad_per_s", "rad/s", "Earth rotation rate Omega, 0..1e-3 (0: non-rotating atmosphere)", "sidereal rate, IERS";
    "orbit.phase_rad", "rad", "orbit phase omega*t at t = 0 (0: over the pole)", "paper: angle polar axis to E*D* is omega*t";
    "satellite.mass_kg", "kg", "satellite mass m, (0, 1e5]", "paper Sec. II: 450-kg satellite";
    "satellite.drag_coefficient", "-", "satellite drag coefficient C_D, 0..5", "free-molecular sphere with diffuse reflection, 2.0..2.6 (Cook 1965); 2.2";
    "satellite.drag_area_m2", "m^2", "satellite drag area A_S, 0..100", "TSS satellite: 1.6 m sphere (pi*0.8^2); range 1.5..1.7 m";
    "tether.length_m", "m", "total tether length L (wound + deployed), (0, 1e6]", "paper: 100 km retrieval";
    "tether.linear_density_kg_per_m", "kg/m", "tether linear density rho, (0, 1]", "2 mm solid Kevlar (1440 kg/m^3): 4.5 kg/km; range 3 (braided) .. 8.2 (TSS-1 conducting tether) kg/km";
    "tether.diameter_m", "m", "tether diameter d (A_T = pi d^2/4), (0, 0.1]", "2 mm Kevlar tether; range 1.5..2.54 mm (TSS-1: 2.54 mm)";
    "tether.elastic_modulus_pa", "Pa", "Young's modulus E, (0, 1e12]", "EA = 1.5e5 N on 2 mm: braided Kevlar 29/49 (fibre 83/135 GPa) at 24..72 GPa effective";
    "tether.damping_pa_s", "Pa*s", "Kelvin-Voigt coefficient F (stress = E*strain + F*strain rate), 0..1e13", "F/E = 1 s: about 2.5% damping of mode 1 (range 0.2..5 s, 0.5..12%)";
    "tether.drag_coefficient", "-", "tether normal drag coefficient c_d, 0..5", "free-molecular cylinder with diffuse reflection, 2.0..2.6 (Cook 1965); 2.2";
    "tether.modes", "-", "number of longitudinal modes nu, 1..8", "convergence study in docs/model.md";
    "tether.breaking_load_n", "N", "breaking load: a tension above it at either end ends the run (outcome tether_broken), (0, 1e9]", "[Choice] Kevlar 29 yarn tensile strength 2920 MPa (DuPont, Kevlar Aramid Fiber Technical Guide) x solid 2 mm section 3.14e-6 m^2 = 9.17 kN (docs/model.md sec. 6)";
    "drum.radius_m", "m", "drum radius r, (0, 10]", "estimate (TSS-class reel); only J/r^2 enters the model";
    "drum.inertia_kg_m2", "kg*m^2", "drum axial inertia J, 0..1e4", "estimate: J/r^2 = 50 kg, range 0..200 kg (the wound tether is already in rho*L)";
    "drum.locked", "", "true: deployed length held (stationkeeping), torque law unused", "false for retrieval";
    "control.retrieval_rate_per_s", "1/s", "retrieval rate epsilon of l_c = l0 exp(-eps t), 0..1e-2", "paper: 1.27 (Figs. 1-5), 2.00 (Figs. 6-9), read as 1e-4 1/s (docs/model.md sec. 4)";
    "control.gain_alpha_rate", "-", "gain on omega*alpha_dot in Eq. (28), -100..100", "paper prints 1";
    "control.gain_beta_rate", "-", "gain on omega*beta_dot in Eq. (28), -100..100", "paper prints 1";
    "control.gain_alpha", "-", "gain on omega^2*alpha in Eq. (28), -100..100", "paper prints 1";
    "control.gain_beta", "-", "gain on omega^2*beta in Eq. (28), -100..100", "paper prints 1";
    "control.final_reel_rate_m_per_s", "m/s", "reel-in speed once the axial thruster is on, 0..10 (0: keep Eq. 29)", "paper: 1 m/s";
    "control.final_rate_gain_per_s", "1/s", "gain k_v of the terminal reel-speed servo du1/dt = k_v(-v_f - u1), 0..1 (0: track a length ramp with the full law)", "chosen: 100 s time constant with the axial thrust fed forward: 1 m/s within about 5 min while the force step at the switch stays small enough not to ring the tether modes (0.02 dips the tension to 0.8 N, 0.03 to 0.3 N); the paper does not say how it was commanded";
    "thrusters.inplane", "", "in-plane side thruster available", "paper";
    "thrusters.outofplane", "", "out-of-plane side thruster available", "paper";
    "thrusters.axial", "", "tether-aligned thruster available", "paper";
    "thrusters.zeta", "-", "damping factor zeta of Eqs. (30)-(31), 0..100", "paper: 10.0";
    "thrusters.inplane_threshold_rad", "rad", "in-plane thruster latches on when alpha first reaches this, -pi/2..0", "paper: -0.35";
    "thrusters.outofplane_threshold_rad", "rad", "out-of-plane thruster latches on when |beta| first reaches this, 0..pi/2", "paper: 0.35";
    "thrusters.side_limit_n", "N", "saturation of each physical side force, 0..1e3", "paper: 5 N";
    "thrusters.axial_thrust_n", "N", "tether-aligned thrust once on, 0..1e3", "paper: 2 N";
    "thrusters.axial_tension_threshold_n", "N", "axial thruster latches on when the natural tension first falls below this, 0..1e4", "paper: 2 N";
    "initial.length_m", "m", "initial deployed length l0 (also l_c(0)), (completion length, tether length]", "paper: 100 km";
    "initial.length_rate_m_per_s", "m/s", "initial reel rate u1 (negative reels in), -100..100", "end of stationkeeping: 0";
    "initial.alpha_rad", "rad", "initial in-plane angle, (-pi/2, pi/2)", "paper: -0.1";
    "initial.beta_rad", "rad", "initial out-of-plane angle, (-pi/2, pi/2)", "paper: 0.1";
    "initial.alpha_rate_rad_per_s", "rad/s", "initial in-plane rate, -0.1..0.1", "0";
    "initial.beta_rate_rad_per_s", "rad/s", "initial out-of-plane rate, -0.1..0.1", "0";
    "initial.modes", "", "initial modal coordinates: static (equilibrium) or zero", "static";
    "environment.gravity", "", "gradient (Eq. 11) or inverse_square (exact central gravity)", "paper: gradient";
    "environment.density_scale", "-", "scale on the Vallado Table 8-4 density, 0..100 (0: drag off)", "1: the mean table; plausible 0.5..2 (solar cycle); the paper's SAO model is unavailable";
    "events.completion_length_m", "m", "retrieval complete at this deployed length, (0, initial length)", "paper: 9 m";
    "events.wrapup_limit_rad", "rad", "wrap-up when |alpha| or |beta| passes this, (0, pi/2]", "pi/2";
    "events.time_limit_s", "s", "time limit, (0, 1e7]", "40 h";
    "events.stop_at_slack", "", "stop the run at slack (tension <= 0)", "paper: dashed curves end at slack";
    "events.tension_station", "", "exit (drum end) or satellite: where slack and the 2 N switch read the tension", "exit (docs/model.md)";
    "events.tension_model", "", "momentum (balance of deployed tether + satellite) or modal (strain); also the tension compared with the breaking load", "momentum: converged (docs/model.md)";
    "events.at_tether_end", "", "brake (the drum stops when the whole tether is out, holds while the law pays out, releases on reel-in) or stop (end the run, outcome tether_end)", "brake: what a deployer's drum does when it is empty (docs/model.md sec. 4)";
    "events.min_satellite_altitude_m", "m", "the run ends (outcome altitude_floor) when the satellite's altitude falls below this, [0, orbit altitude)", "[Choice] 100 km, the Karman line (FAI): below it drag heating and orbital decay of the satellite make the model meaningless (docs/model.md sec. 4)";
    "solver.method", "", "dopri5, dop853, ark436 (IMEX) or exprk43 (exponential)", "work-precision study in docs/model.md";
    "solver.rtol", "-", "relative tolerance, 1e-14..1e-2", "convergence study in docs/model.md";
    "solver.atol", "-", "absolute tolerance on the scaled state, 1e-16..1", "convergence study in docs/model.md";
    "solver.max_step_s", "s", "largest step, (0, 1e5]", "600 s";
    "solver.event_tol_s", "s", "event-time location tolerance, 1e-12..10", "1e-6 s";
    "solver.max_steps", "-", "step budget per run, 1..1e9", "5e6";
};

/// Looks up the documentation of a key.
pub fn param_doc(key: &str) -> Option<&'static ParamDoc> {
    PARAM_DOCS.iter().find(|d| d.key == key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate() {
        for p in PRESETS {
            (p.build)()
                .validate()
                .unwrap_or_else(|e| panic!("{}: {e}", p.name));
        }
    }

    #[test]
    fn out_of_range_names_key() {
        let mut p = Params::paper_thrust();
        p.tether.modes = 0;
        assert_eq!(p.validate().unwrap_err().key, "tether.modes");
        let mut p = Params::paper_thrust();
        p.satellite.mass_kg = -1.0;
        assert_eq!(p.validate().unwrap_err().key, "satellite.mass_kg");
        let mut p = Params::paper_thrust();
        p.satellite.mass_kg = f64::NAN;
        assert_eq!(p.validate().unwrap_err().key, "satellite.mass_kg");
        let mut p = Params::paper_thrust();
        p.thrusters.inplane_threshold_rad = 0.35;
        assert_eq!(
            p.validate().unwrap_err().key,
            "thrusters.inplane_threshold_rad"
        );
        let mut p = Params::paper_thrust();
        p.initial.length_m = 2.0e5;
        assert_eq!(p.validate().unwrap_err().key, "initial.length_m");
        let mut p = Params::paper_thrust();
        p.tether.breaking_load_n = -1.0;
        assert_eq!(p.validate().unwrap_err().key, "tether.breaking_load_n");
        // The documented range of the step budget is the checked one (1..=1e9).
        for (steps, ok) in [
            (0, false),
            (1, true),
            (MAX_STEPS_LIMIT, true),
            (MAX_STEPS_LIMIT + 1, false),
        ] {
            let mut p = Params::paper_thrust();
            p.solver.max_steps = steps;
            assert_eq!(p.validate().is_ok(), ok, "max_steps = {steps}");
        }
        assert!(param_doc("solver.max_steps")
            .unwrap()
            .meaning
            .ends_with("1..1e9"));
        let mut p = Params::paper_thrust();
        p.events.min_satellite_altitude_m = 250.0e3;
        assert_eq!(
            p.validate().unwrap_err().key,
            "events.min_satellite_altitude_m"
        );
    }
}
