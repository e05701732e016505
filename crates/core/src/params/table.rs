//! The one parameter table: for every dotted key of [`Params`] its unit, typed range, meaning,
//! the source of its default and its accessor (get and set on `Params`), followed by the short
//! list of rules that relate one key's range to other keys. [`Params::validate`], the
//! documentation `tether config` prints and the generated docs/parameters.md are all read from
//! here, so a range is written once.

use super::{
    GravityModel, InitialModes, Method, ParamError, Params, TensionModel, TensionStation,
    TetherEndAction, MAX_MODES, MAX_STEPS_LIMIT,
};

/// An interval of finite reals; each end is closed (included) or open.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Whether `lo` itself is valid.
    pub lo_closed: bool,
    /// Whether `hi` itself is valid.
    pub hi_closed: bool,
}

impl Interval {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Self::new(lo, true, hi, true)
    }
    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64) -> Self {
        Self::new(lo, false, hi, false)
    }
    /// `(lo, hi]`.
    pub const fn open_closed(lo: f64, hi: f64) -> Self {
        Self::new(lo, false, hi, true)
    }
    /// `[lo, hi)`.
    pub const fn closed_open(lo: f64, hi: f64) -> Self {
        Self::new(lo, true, hi, false)
    }
    const fn new(lo: f64, lo_closed: bool, hi: f64, hi_closed: bool) -> Self {
        Interval {
            lo,
            hi,
            lo_closed,
            hi_closed,
        }
    }

    /// Whether `v` is finite and inside.
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_closed {
            v >= self.lo
        } else {
            v > self.lo
        };
        let below = if self.hi_closed {
            v <= self.hi
        } else {
            v < self.hi
        };
        v.is_finite() && above && below
    }

    /// The interval as written in errors and docs, e.g. `(0, 1e5]`.
    pub fn text(&self) -> String {
        format!(
            "{}{}, {}{}",
            if self.lo_closed { '[' } else { '(' },
            number_text(self.lo),
            number_text(self.hi),
            if self.hi_closed { ']' } else { ')' }
        )
    }

    /// `Ok` if `v` is inside, else the error naming `key`.
    pub fn check(&self, key: &str, v: f64) -> Result<(), ParamError> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(ParamError {
                key: key.into(),
                value: short_text(v),
                expected: format!("a finite number in {}", self.text()),
            })
        }
    }
}

/// A bound as text: multiples of π by name, otherwise the shorter of the plain and the
/// exponent notation (both read back to the same `f64`).
fn number_text(x: f64) -> String {
    use std::f64::consts::PI;
    for (k, name) in [(0.5, "pi/2"), (1.0, "pi"), (2.0, "2*pi")] {
        if x == k * PI {
            return name.to_string();
        }
        if x == -k * PI {
            return format!("-{name}");
        }
    }
    short_text(x)
}

/// `x` as the shorter of its plain and its exponent notation (both read back to the same
/// `f64`): an offending 1e300 is named as such, not as 301 digits.
pub(crate) fn short_text(x: f64) -> String {
    let plain = x.to_string();
    let exp = format!("{x:e}");
    if exp.len() < plain.len() {
        exp
    } else {
        plain
    }
}

/// The type, valid values and accessor of one key.
#[derive(Debug, Clone, Copy)]
pub enum Kind {
    /// A real number in `range`.
    Real {
        /// Valid values (relational rules may narrow it).
        range: Interval,
        /// Reads the key.
        get: fn(&Params) -> f64,
        /// Writes the key.
        set: fn(&mut Params, f64),
    },
    /// An integer from `min` to `max`, both included.
    Int {
        /// Smallest valid value.
        min: u64,
        /// Largest valid value.
        max: u64,
        /// Reads the key.
        get: fn(&Params) -> u64,
        /// Writes the key (saturating at the field's largest value).
        set: fn(&mut Params, u64),
    },
    /// `true` or `false`.
    Flag {
        /// Reads the key.
        get: fn(&Params) -> bool,
        /// Writes the key.
        set: fn(&mut Params, bool),
    },
    /// One of `names` (the TOML spelling of an enum's variants).
    Choice {
        /// Every valid name.
        names: &'static [&'static str],
        /// Reads the key as its name.
        get: fn(&Params) -> &'static str,
        /// Writes the key from a name; false (and nothing written) for an unknown name.
        set: fn(&mut Params, &str) -> bool,
    },
}

/// The value of one key, of any kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value<'a> {
    /// Of a [`Kind::Real`] key.
    Real(f64),
    /// Of a [`Kind::Int`] key.
    Int(u64),
    /// Of a [`Kind::Flag`] key.
    Flag(bool),
    /// Of a [`Kind::Choice`] key.
    Choice(&'a str),
}

/// One row of the parameter table.
#[derive(Debug, Clone, Copy)]
pub struct Param {
    /// Dotted key, e.g. `tether.modes`.
    pub key: &'static str,
    /// Unit (SI), or "-" for dimensionless, "" for flags and choices.
    pub unit: &'static str,
    /// Type, valid values and accessor.
    pub kind: Kind,
    /// Meaning (the range is [`Param::range_text`]).
    pub meaning: &'static str,
    /// Where the default comes from.
    pub source: &'static str,
}

impl Param {
    /// The valid values as text, including the relational rules on this key, e.g.
    /// `(0, 1e6]; also in (events.completion_length_m, tether.length_m]`.
    pub fn range_text(&self) -> String {
        let mut text = match self.kind {
            Kind::Real { range, .. } => range.text(),
            Kind::Int { min, max, .. } => format!("{min} to {max}"),
            Kind::Flag { .. } => "true or false".to_string(),
            Kind::Choice { names, .. } => names_text(names),
        };
        for rule in RELATIONS {
            if rule.key == self.key {
                text.push_str(&format!("; also in {}", rule.text));
            } else if rule.mentions(self.key) {
                text.push_str(&format!("; and {} in {}", rule.key, rule.text));
            }
        }
        text
    }

    /// What a valid value looks like, as an error message says it.
    pub fn expected(&self) -> String {
        match self.kind {
            Kind::Real { range, .. } => format!("a finite number in {}", range.text()),
            Kind::Int { min, max, .. } => format!("an integer from {min} to {max}"),
            Kind::Flag { .. } => "true or false".to_string(),
            Kind::Choice { names, .. } => format!("one of {}", names_text(names)),
        }
    }

    /// Reads this key of `p`.
    pub fn get(&self, p: &Params) -> Value<'static> {
        match self.kind {
            Kind::Real { get, .. } => Value::Real(get(p)),
            Kind::Int { get, .. } => Value::Int(get(p)),
            Kind::Flag { get, .. } => Value::Flag(get(p)),
            Kind::Choice { get, .. } => Value::Choice(get(p)),
        }
    }

    /// Writes this key of `p` (no range check: that is [`Params::validate`]'s job). An error for
    /// a value of another kind or an unknown choice; `p` is then unchanged.
    pub fn set(&self, p: &mut Params, v: Value<'_>) -> Result<(), ParamError> {
        let ok = match (self.kind, v) {
            (Kind::Real { set, .. }, Value::Real(x)) => {
                set(p, x);
                true
            }
            (Kind::Int { set, .. }, Value::Int(i)) => {
                set(p, i);
                true
            }
            (Kind::Flag { set, .. }, Value::Flag(b)) => {
                set(p, b);
                true
            }
            (Kind::Choice { set, .. }, Value::Choice(name)) => set(p, name),
            _ => false,
        };
        if ok {
            Ok(())
        } else {
            Err(ParamError {
                key: self.key.into(),
                value: v.text(),
                expected: self.expected(),
            })
        }
    }

    /// `Ok` if this key of `p` is in its own range (the relational rules are separate).
    pub fn check(&self, p: &Params) -> Result<(), ParamError> {
        match self.kind {
            Kind::Real { range, get, .. } => range.check(self.key, get(p)),
            Kind::Int { min, max, get, .. } if !(min..=max).contains(&get(p)) => Err(ParamError {
                key: self.key.into(),
                value: get(p).to_string(),
                expected: self.expected(),
            }),
            // A flag or an enum cannot hold an invalid value.
            _ => Ok(()),
        }
    }
}

impl Value<'_> {
    /// The value as text (choices unquoted).
    pub fn text(&self) -> String {
        match self {
            Value::Real(x) => short_text(*x),
            Value::Int(i) => i.to_string(),
            Value::Flag(b) => b.to_string(),
            Value::Choice(s) => s.to_string(),
        }
    }
}

fn names_text(names: &[&str]) -> String {
    match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => names.join(""),
    }
}

/// A rule that narrows one key's range by the values of other keys.
#[derive(Debug, Clone, Copy)]
pub struct Relation {
    /// The key whose range it narrows (a [`Kind::Real`] key of [`PARAMS`]).
    pub key: &'static str,
    /// The interval in terms of the other keys, e.g. `[0, orbit.altitude_m)`.
    pub text: &'static str,
    /// The interval for given parameters.
    pub bounds: fn(&Params) -> Interval,
}

impl Relation {
    /// Whether the interval's text names `key` as one of its ends.
    pub fn mentions(&self, key: &str) -> bool {
        self.text
            .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '.'))
            .any(|word| word == key)
    }

    /// `Ok` if the key's value of `p` is inside the interval the other keys give.
    pub fn check(&self, p: &Params) -> Result<(), ParamError> {
        match param(self.key).map(|row| row.kind) {
            Some(Kind::Real { get, .. }) => (self.bounds)(p).check(self.key, get(p)),
            // Every rule names a real key (`tests::every_rule_names_a_real_key`).
            _ => Ok(()),
        }
    }
}

/// The cross-key rules, checked after every key's own range, in this order.
pub const RELATIONS: &[Relation] = &[
    Relation {
        key: "events.min_satellite_altitude_m",
        text: "[0, orbit.altitude_m)",
        bounds: |p| Interval::closed_open(0.0, p.orbit.altitude_m),
    },
    Relation {
        key: "initial.length_m",
        text: "(events.completion_length_m, tether.length_m]",
        bounds: |p| Interval::open_closed(p.events.completion_length_m.max(0.0), p.tether.length_m),
    },
];

/// An integer field of [`Params`] (`usize` or `u64`) as the table's `u64`.
trait IntField: Copy {
    fn to_u64(self) -> u64;
    fn from_u64(v: u64) -> Self;
}

impl IntField for u64 {
    fn to_u64(self) -> u64 {
        self
    }
    fn from_u64(v: u64) -> Self {
        v
    }
}

impl IntField for usize {
    fn to_u64(self) -> u64 {
        u64::try_from(self).unwrap_or(u64::MAX)
    }
    fn from_u64(v: u64) -> Self {
        usize::try_from(v).unwrap_or(usize::MAX)
    }
}

/// The dotted key of a field path.
macro_rules! key {
    ($sec:ident . $field:ident) => {
        concat!(stringify!($sec), ".", stringify!($field))
    };
}

/// A real-valued row: `real!(section.field, "unit", range, "meaning", "source")`.
macro_rules! real {
    ($sec:ident . $field:ident, $unit:literal, $range:expr, $meaning:literal, $source:literal) => {
        Param {
            key: key!($sec.$field),
            unit: $unit,
            kind: Kind::Real {
                range: $range,
                get: |p| p.$sec.$field,
                set: |p, v| p.$sec.$field = v,
            },
            meaning: $meaning,
            source: $source,
        }
    };
}

/// An integer row: `int!(section.field, "unit", min, max, "meaning", "source")`.
macro_rules! int {
    ($sec:ident . $field:ident, $unit:literal, $min:expr, $max:expr, $meaning:literal, $source:literal) => {
        Param {
            key: key!($sec.$field),
            unit: $unit,
            kind: Kind::Int {
                min: $min,
                max: $max,
                get: |p| IntField::to_u64(p.$sec.$field),
                set: |p, v| p.$sec.$field = IntField::from_u64(v),
            },
            meaning: $meaning,
            source: $source,
        }
    };
}

/// A flag row: `flag!(section.field, "meaning", "source")`.
macro_rules! flag {
    ($sec:ident . $field:ident, $meaning:literal, $source:literal) => {
        Param {
            key: key!($sec.$field),
            unit: "",
            kind: Kind::Flag {
                get: |p| p.$sec.$field,
                set: |p, v| p.$sec.$field = v,
            },
            meaning: $meaning,
            source: $source,
        }
    };
}

/// A choice row: `choice!(section.field, Enum { Variant = "name", ... }, "meaning", "source")`.
/// The getter's `match` is exhaustive, so a variant missing here does not compile.
macro_rules! choice {
    ($sec:ident . $field:ident, $ty:ident { $($var:ident = $name:literal),+ $(,)? },
     $meaning:literal, $source:literal) => {
        Param {
            key: key!($sec.$field),
            unit: "",
            kind: Kind::Choice {
                names: &[$($name),+],
                get: |p| match p.$sec.$field { $($ty::$var => $name),+ },
                set: |p, s| match s {
                    $($name => {
                        p.$sec.$field = $ty::$var;
                        true
                    })+
                    _ => false,
                },
            },
            meaning: $meaning,
            source: $source,
        }
    };
}

use std::f64::consts::{FRAC_PI_2, PI};

/// Every parameter key, in the order of the [`Params`] tree (a test keeps the two in step).
pub const PARAMS: &[Param] = &[
    real!(orbit.altitude_m, "m", Interval::closed(150e3, 2000e3),
        "altitude of the drum centre D* (circular polar orbit)",
        "chosen in 220e3..300e3 (TSS-1 flew at 296 km; a 100 km downward deployment to ~130 km puts the Shuttle near 230 km): 233 km gives the paper's stationkeeping angles -0.05 and 0.004 rad at 100 km (docs/model.md sec. 6)"),
    real!(orbit.earth_radius_m, "m", Interval::closed(6.0e6, 7.0e6),
        "Earth equatorial radius", "WGS-84"),
    real!(orbit.mu_m3_per_s2, "m^3/s^2", Interval::closed(3.0e14, 5.0e14),
        "Earth gravitational parameter mu; omega = sqrt(mu/R^3)", "WGS-84"),
    real!(orbit.earth_rate_rad_per_s, "rad/s", Interval::closed(0.0, 1e-3),
        "Earth rotation rate Omega (0: non-rotating atmosphere)", "sidereal rate, IERS"),
    real!(orbit.phase_rad, "rad", Interval::closed(-2.0 * PI, 2.0 * PI),
        "orbit phase omega*t at t = 0 (0: over the pole)",
        "paper: angle polar axis to E*D* is omega*t"),
    real!(satellite.mass_kg, "kg", Interval::open_closed(0.0, 1e5),
        "satellite mass m", "paper Sec. II: 450-kg satellite"),
    real!(satellite.drag_coefficient, "-", Interval::closed(0.0, 5.0),
        "satellite drag coefficient C_D",
        "free-molecular sphere with diffuse reflection, 2.0..2.6 (Cook 1965); 2.2"),
    real!(satellite.drag_area_m2, "m^2", Interval::closed(0.0, 100.0),
        "satellite drag area A_S", "TSS satellite: 1.6 m sphere (pi*0.8^2); range 1.5..1.7 m"),
    real!(tether.length_m, "m", Interval::open_closed(0.0, 1e6),
        "total tether length L (wound + deployed)", "paper: 100 km retrieval"),
    real!(tether.linear_density_kg_per_m, "kg/m", Interval::open_closed(0.0, 1.0),
        "tether linear density rho",
        "2 mm solid Kevlar (1440 kg/m^3): 4.5 kg/km; range 3 (braided) .. 8.2 (TSS-1 conducting tether) kg/km"),
    real!(tether.diameter_m, "m", Interval::open_closed(0.0, 0.1),
        "tether diameter d (A_T = pi d^2/4)", "2 mm Kevlar tether; range 1.5..2.54 mm (TSS-1: 2.54 mm)"),
    real!(tether.elastic_modulus_pa, "Pa", Interval::open_closed(0.0, 1e12),
        "Young's modulus E",
        "EA = 1.5e5 N on 2 mm: braided Kevlar 29/49 (fibre 83/135 GPa) at 24..72 GPa effective"),
    real!(tether.damping_pa_s, "Pa*s", Interval::closed(0.0, 1e13),
        "Kelvin-Voigt coefficient F (stress = E*strain + F*strain rate)",
        "F/E = 1 s: about 2.5% damping of mode 1 (range 0.2..5 s, 0.5..12%)"),
    real!(tether.drag_coefficient, "-", Interval::closed(0.0, 5.0),
        "tether normal drag coefficient c_d",
        "free-molecular cylinder with diffuse reflection, 2.0..2.6 (Cook 1965); 2.2"),
    int!(tether.modes, "-", 1, MAX_MODES as u64,
        "number of longitudinal modes nu", "convergence study in docs/model.md"),
    real!(tether.breaking_load_n, "N", Interval::open_closed(0.0, 1e9),
        "breaking load: a tension above it at either end ends the run (outcome tether_broken)",
        "[Choice] Kevlar 29 yarn tensile strength 2920 MPa (DuPont, Kevlar Aramid Fiber Technical Guide) x solid 2 mm section 3.14e-6 m^2 = 9.17 kN (docs/model.md sec. 6)"),
    real!(drum.radius_m, "m", Interval::open_closed(0.0, 10.0),
        "drum radius r", "estimate (TSS-class reel); only J/r^2 enters the model"),
    real!(drum.inertia_kg_m2, "kg*m^2", Interval::closed(0.0, 1e4),
        "drum axial inertia J",
        "estimate: J/r^2 = 50 kg, range 0..200 kg (the wound tether is already in rho*L)"),
    flag!(drum.locked, "true: deployed length held (stationkeeping), torque law unused",
        "false for retrieval"),
    real!(control.retrieval_rate_per_s, "1/s", Interval::closed(0.0, 1e-2),
        "retrieval rate epsilon of l_c = l0 exp(-eps t)",
        "paper: 1.27 (Figs. 1-5), 2.00 (Figs. 6-9), read as 1e-4 1/s (docs/model.md sec. 4)"),
    real!(control.gain_alpha_rate, "-", Interval::closed(-100.0, 100.0),
        "gain on omega*alpha_dot in Eq. (28)", "paper prints 1"),
    real!(control.gain_beta_rate, "-", Interval::closed(-100.0, 100.0),
        "gain on omega*beta_dot in Eq. (28)", "paper prints 1"),
    real!(control.gain_alpha, "-", Interval::closed(-100.0, 100.0),
        "gain on omega^2*alpha in Eq. (28)", "paper prints 1"),
    real!(control.gain_beta, "-", Interval::closed(-100.0, 100.0),
        "gain on omega^2*beta in Eq. (28)", "paper prints 1"),
    real!(control.final_reel_rate_m_per_s, "m/s", Interval::closed(0.0, 10.0),
        "reel-in speed once the axial thruster is on (0: keep Eq. 29)", "paper: 1 m/s"),
    real!(control.final_rate_gain_per_s, "1/s", Interval::closed(0.0, 1.0),
        "gain k_v of the terminal reel-speed servo du1/dt = k_v(-v_f - u1) (0: track a length ramp with the full law)",
        "chosen: 100 s time constant with the axial thrust fed forward: 1 m/s within about 5 min while the force step at the switch stays small enough not to ring the tether modes (0.02 dips the tension to 0.8 N, 0.03 to 0.3 N); the paper does not say how it was commanded"),
    flag!(thrusters.inplane, "in-plane side thruster available", "paper"),
    flag!(thrusters.outofplane, "out-of-plane side thruster available", "paper"),
    flag!(thrusters.axial, "tether-aligned thruster available", "paper"),
    real!(thrusters.zeta, "-", Interval::closed(0.0, 100.0),
        "damping factor zeta of Eqs. (30)-(31)", "paper: 10.0"),
    real!(thrusters.inplane_threshold_rad, "rad", Interval::closed(-FRAC_PI_2, 0.0),
        "in-plane thruster latches on when alpha first reaches this", "paper: -0.35"),
    real!(thrusters.outofplane_threshold_rad, "rad", Interval::closed(0.0, FRAC_PI_2),
        "out-of-plane thruster latches on when |beta| first reaches this", "paper: 0.35"),
    real!(thrusters.side_limit_n, "N", Interval::closed(0.0, 1e3),
        "saturation of each physical side force", "paper: 5 N"),
    real!(thrusters.axial_thrust_n, "N", Interval::closed(0.0, 1e3),
        "tether-aligned thrust once on", "paper: 2 N"),
    real!(thrusters.axial_tension_threshold_n, "N", Interval::closed(0.0, 1e4),
        "axial thruster latches on when the natural tension first falls below this", "paper: 2 N"),
    real!(initial.length_m, "m", Interval::open_closed(0.0, 1e6),
        "initial deployed length l0 (also l_c(0))", "paper: 100 km"),
    real!(initial.length_rate_m_per_s, "m/s", Interval::closed(-100.0, 100.0),
        "initial reel rate u1 (negative reels in)", "end of stationkeeping: 0"),
    real!(initial.alpha_rad, "rad", Interval::open(-FRAC_PI_2, FRAC_PI_2),
        "initial in-plane angle", "paper: -0.1"),
    real!(initial.beta_rad, "rad", Interval::open(-FRAC_PI_2, FRAC_PI_2),
        "initial out-of-plane angle", "paper: 0.1"),
    real!(initial.alpha_rate_rad_per_s, "rad/s", Interval::closed(-0.1, 0.1),
        "initial in-plane rate", "0"),
    real!(initial.beta_rate_rad_per_s, "rad/s", Interval::closed(-0.1, 0.1),
        "initial out-of-plane rate", "0"),
    choice!(initial.modes, InitialModes { Static = "static", Zero = "zero" },
        "initial modal coordinates: static (equilibrium) or zero", "static"),
    choice!(environment.gravity, GravityModel { Gradient = "gradient", InverseSquare = "inverse_square" },
        "gradient (Eq. 11) or inverse_square (exact central gravity)", "paper: gradient"),
    real!(environment.density_scale, "-", Interval::closed(0.0, 100.0),
        "scale on the Vallado Table 8-4 density (0: drag off)",
        "1: the mean table; plausible 0.5..2 (solar cycle); the paper's SAO model is unavailable"),
    real!(events.completion_length_m, "m", Interval::open(0.0, 1e6),
        "retrieval complete at this deployed length", "paper: 9 m"),
    real!(events.wrapup_limit_rad, "rad", Interval::open_closed(0.0, FRAC_PI_2),
        "wrap-up when |alpha| or |beta| passes this", "pi/2"),
    real!(events.time_limit_s, "s", Interval::open_closed(0.0, 1e7), "time limit", "40 h"),
    flag!(events.stop_at_slack, "stop the run at slack (tension <= 0)",
        "paper: dashed curves end at slack"),
    choice!(events.tension_station, TensionStation { Exit = "exit", Satellite = "satellite" },
        "exit (drum end) or satellite: where slack and the 2 N switch read the tension",
        "exit (docs/model.md)"),
    choice!(events.tension_model, TensionModel { Momentum = "momentum", Modal = "modal" },
        "momentum (balance of deployed tether + satellite) or modal (strain); also the tension compared with the breaking load",
        "momentum: converged (docs/model.md)"),
    choice!(events.at_tether_end, TetherEndAction { Brake = "brake", Stop = "stop" },
        "brake (the drum stops when the whole tether is out, holds while the law pays out, releases on reel-in) or stop (end the run, outcome tether_end)",
        "brake: what a deployer's drum does when it is empty (docs/model.md sec. 4)"),
    real!(events.min_satellite_altitude_m, "m", Interval::closed_open(0.0, 2000e3),
        "the run ends (outcome altitude_floor) when the satellite's altitude falls below this",
        "[Choice] 100 km, the Karman line (FAI): below it drag heating and orbital decay of the satellite make the model meaningless (docs/model.md sec. 4)"),
    choice!(solver.method, Method { Dopri5 = "dopri5", Dop853 = "dop853", Ark436 = "ark436", ExpRk43 = "exprk43", Adams = "adams" },
        "integration method (ark436: IMEX additive Runge-Kutta; exprk43: exponential Runge-Kutta; adams: variable-order Adams-Bashforth-Moulton)",
        "work-precision study in docs/model.md"),
    real!(solver.rtol, "-", Interval::closed(1e-14, 1e-2),
        "relative tolerance", "convergence study in docs/model.md"),
    real!(solver.atol, "-", Interval::closed(1e-16, 1.0),
        "absolute tolerance on the scaled state", "convergence study in docs/model.md"),
    real!(solver.max_step_s, "s", Interval::open_closed(0.0, 1e5),
        "largest step (while the drum brake holds, also at most half the fastest mode's period: docs/model.md §4)", "600 s"),
    real!(solver.event_tol_s, "s", Interval::closed(1e-12, 10.0),
        "event-time location tolerance", "1e-6 s"),
    int!(solver.max_steps, "-", 1, MAX_STEPS_LIMIT, "step budget per run", "5e6"),
];

/// Looks up the row of a dotted key.
pub fn param(key: &str) -> Option<&'static Param> {
    PARAMS.iter().find(|row| row.key == key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rule_names_a_real_key() {
        for rule in RELATIONS {
            assert!(
                matches!(param(rule.key).map(|r| r.kind), Some(Kind::Real { .. })),
                "rule on `{}`",
                rule.key
            );
        }
    }

    #[test]
    fn an_offending_value_is_named_in_its_shorter_notation() {
        let range = Interval::open_closed(0.0, 1e6);
        for (x, text) in [
            (1e300, "1e300"),
            (-5.0, "-5"),
            (-2.5e-320, "-2.5e-320"),
            (f64::NAN, "NaN"),
        ] {
            let e = range.check("initial.length_m", x).unwrap_err();
            assert_eq!(e.value, text);
            assert_eq!(
                e.value.parse::<f64>().map(f64::to_bits),
                Ok(x.to_bits()),
                "{x}"
            );
        }
    }

    #[test]
    fn bounds_read_back_and_pi_is_named() {
        for x in [
            150e3, 2000e3, 1e-14, 1e-16, 0.01, 6378137.0, 3.0e14, 1e9, -100.0,
        ] {
            assert_eq!(number_text(x).parse::<f64>(), Ok(x), "{x}");
        }
        assert_eq!(
            Interval::open(-FRAC_PI_2, FRAC_PI_2).text(),
            "(-pi/2, pi/2)"
        );
        assert_eq!(
            Interval::closed(-2.0 * PI, 2.0 * PI).text(),
            "[-2*pi, 2*pi]"
        );
        assert_eq!(Interval::open_closed(0.0, 1e5).text(), "(0, 1e5]");
    }

    #[test]
    fn ends_are_open_or_closed_as_written() {
        let r = Interval::closed_open(0.0, 1.0);
        assert!(r.contains(0.0) && !r.contains(1.0) && r.contains(0.5));
        let r = Interval::open_closed(0.0, 1.0);
        assert!(!r.contains(0.0) && r.contains(1.0));
        assert!(!Interval::closed(0.0, f64::INFINITY).contains(f64::INFINITY));
        assert!(!Interval::closed(0.0, 1.0).contains(f64::NAN));
    }
}
