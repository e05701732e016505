//! The parameter tree of one retrieval: every physical constant, gain, threshold, initial
//! condition and solver setting, plus the named presets of the paper's cases.
//!
//! The tree is plain data (serde derives, no file format): the runner reads and writes it as TOML.
//! Each key's unit, range, meaning, source and accessor are in the one table [`PARAMS`]
//! (`params/table.rs`); [`Params::validate`] checks that table's ranges and its cross-key
//! [`RELATIONS`] and names the offending key.

mod table;

use serde::{Deserialize, Serialize};
pub use table::{param, Interval, Kind, Param, Relation, Value, PARAMS, RELATIONS};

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
                method: Method::ExpRk43,
                rtol: 1e-5,
                atol: 1e-7,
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

    /// Checks every key against its range in [`PARAMS`], then the cross-key [`RELATIONS`];
    /// the error names the first offending dotted key.
    pub fn validate(&self) -> Result<(), ParamError> {
        for row in PARAMS {
            row.check(self)?;
        }
        for rule in RELATIONS {
            rule.check(self)?;
        }
        Ok(())
    }
}

/// Largest supported number of longitudinal modes ν.
pub const MAX_MODES: usize = 8;

/// Largest accepted `solver.max_steps`: 1e9 steps of the cheapest method are hours of
/// computing, so a larger budget is a typing error rather than a request.
pub const MAX_STEPS_LIMIT: u64 = 1_000_000_000;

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

    /// The key `validate` names after `change` to the paper case ("" if it accepts).
    fn refused_key(change: impl FnOnce(&mut Params)) -> String {
        let mut p = Params::paper_thrust();
        change(&mut p);
        p.validate().map_or_else(|e| e.key, |()| String::new())
    }

    /// Fields written directly, not through the table's accessors: the table checks the
    /// field its key names.
    #[test]
    fn out_of_range_names_key() {
        type Change = fn(&mut Params);
        let cases: [(&str, Change); 7] = [
            ("tether.modes", |p| p.tether.modes = 0),
            ("satellite.mass_kg", |p| p.satellite.mass_kg = -1.0),
            ("satellite.mass_kg", |p| p.satellite.mass_kg = f64::NAN),
            ("thrusters.inplane_threshold_rad", |p| {
                p.thrusters.inplane_threshold_rad = 0.35
            }),
            ("initial.length_m", |p| p.initial.length_m = 2.0e5),
            ("tether.breaking_load_n", |p| {
                p.tether.breaking_load_n = -1.0
            }),
            ("events.min_satellite_altitude_m", |p| {
                p.events.min_satellite_altitude_m = 250.0e3
            }),
        ];
        for (key, change) in cases {
            assert_eq!(refused_key(change), key);
        }
        // The documented range of the step budget is the checked one (1..=1e9).
        for (steps, ok) in [
            (0, false),
            (1, true),
            (MAX_STEPS_LIMIT, true),
            (MAX_STEPS_LIMIT + 1, false),
        ] {
            let key = refused_key(|p| p.solver.max_steps = steps);
            assert_eq!(key.is_empty(), ok, "max_steps = {steps}");
        }
        assert_eq!(
            param("solver.max_steps").map(Param::range_text).as_deref(),
            Some("1 to 1000000000")
        );
    }

    /// The values just outside an interval: an open end itself, else the next `f64` outwards.
    fn just_outside(r: Interval) -> [f64; 2] {
        [
            if r.lo_closed { r.lo.next_down() } else { r.lo },
            if r.hi_closed { r.hi.next_up() } else { r.hi },
        ]
    }

    fn refused_naming(p: &Params, key: &str, what: &str) {
        match p.validate() {
            Err(e) => assert_eq!(e.key, key, "{what}: {e}"),
            Ok(()) => panic!("{what}: accepted"),
        }
    }

    #[test]
    fn a_value_just_outside_each_range_is_refused_naming_its_key() {
        let base = Params::paper_thrust();
        for row in PARAMS {
            let mut bad: Vec<Value> = Vec::new();
            match row.kind {
                Kind::Real { range, .. } => {
                    bad.extend(just_outside(range).map(Value::Real));
                    bad.push(Value::Real(f64::NAN));
                }
                Kind::Int { min, max, .. } => {
                    bad.extend(min.checked_sub(1).map(Value::Int));
                    bad.push(Value::Int(max + 1));
                }
                Kind::Choice { .. } => {
                    let mut p = base.clone();
                    let e = row.set(&mut p, Value::Choice("no_such_name"));
                    assert_eq!(e.map_err(|e| e.key), Err(row.key.to_string()));
                    assert_eq!(p, base, "{}: a refused name changed the tree", row.key);
                }
                Kind::Flag { .. } => {}
            }
            for v in bad {
                let mut p = base.clone();
                row.set(&mut p, v).unwrap();
                assert_eq!(row.get(&p).text(), v.text(), "{} reads back", row.key);
                refused_naming(&p, row.key, &format!("{} = {}", row.key, v.text()));
            }
        }
    }

    #[test]
    fn a_value_just_outside_each_relational_range_is_refused_naming_its_key() {
        let base = Params::paper_thrust();
        for rule in RELATIONS {
            let row = param(rule.key).unwrap();
            for x in just_outside((rule.bounds)(&base)) {
                let mut p = base.clone();
                row.set(&mut p, Value::Real(x)).unwrap();
                refused_naming(&p, rule.key, &format!("{} = {x}", rule.key));
            }
        }
    }

    #[test]
    fn every_key_reads_back_what_was_set() {
        let mut p = Params::paper_thrust();
        for row in PARAMS {
            let v = match row.kind {
                Kind::Real { range, .. } => Value::Real(0.5 * (range.lo + range.hi)),
                Kind::Int { max, .. } => Value::Int(max),
                Kind::Flag { get, .. } => Value::Flag(!get(&p)),
                Kind::Choice { names, .. } => Value::Choice(names[names.len() - 1]),
            };
            row.set(&mut p, v).unwrap();
            assert_eq!(row.get(&p), v, "{}", row.key);
        }
    }
}
