//! The parameters the paper leaves out, with their plausible ranges and sources (the
//! sensitivity table varies each to both ends), and the modelling choices shown for context.

use tether_core::Params;

/// A parameter the paper leaves out, with its plausible range.
pub(super) struct Unknown {
    /// What it is.
    pub(super) name: &'static str,
    /// Dotted key(s) it sets.
    pub(super) key: &'static str,
    /// Display unit.
    pub(super) unit: &'static str,
    /// SI value × factor = displayed value.
    pub(super) factor: f64,
    /// Ends of the plausible range (SI).
    pub(super) lo: f64,
    pub(super) hi: f64,
    /// Current value (SI) from a parameter set.
    pub(super) get: fn(&Params) -> f64,
    /// Sets the value (SI).
    pub(super) set: fn(&mut Params, f64),
    /// Where the range comes from.
    pub(super) source: &'static str,
}

pub(super) fn tether_area(p: &Params) -> f64 {
    std::f64::consts::PI * p.tether.diameter_m.powi(2) / 4.0
}

/// The unknowns of `docs/model.md` §6, in that order.
pub(super) const UNKNOWNS: &[Unknown] = &[
    Unknown {
        name: "Shuttle (drum) altitude",
        key: "orbit.altitude_m",
        unit: "km",
        factor: 1e-3,
        lo: 220e3,
        hi: 300e3,
        get: |p| p.orbit.altitude_m,
        set: |p, v| p.orbit.altitude_m = v,
        source: "TSS-1 was planned at 296 km and TSS-1R flew at 291x299 km; a 100-km downward \
                 deployment to a satellite at about 130 km (the TSS-2 plan) puts the Shuttle \
                 near 230 km; below 220 km the satellite dips under 120 km",
    },
    Unknown {
        name: "atmosphere density scale",
        key: "environment.density_scale",
        unit: "",
        factor: 1.0,
        lo: 0.5,
        hi: 2.0,
        get: |p| p.environment.density_scale,
        set: |p, v| p.environment.density_scale = v,
        source: "solar-cycle spread of thermospheric density at 130-230 km about a mean \
                 exponential model; the paper's SAO Skyhook model is not available",
    },
    Unknown {
        name: "tether linear density",
        key: "tether.linear_density_kg_per_m",
        unit: "kg/km",
        factor: 1e3,
        lo: 3.0e-3,
        hi: 8.2e-3,
        get: |p| p.tether.linear_density_kg_per_m,
        set: |p, v| p.tether.linear_density_kg_per_m = v,
        source: "2 mm Kevlar (1440 kg/m3): 4.5 kg/km solid, about 3 kg/km braided; the TSS-1 \
                 conducting tether (2.54 mm, copper core) about 8.2 kg/km",
    },
    Unknown {
        name: "tether diameter (drag only, EA held)",
        key: "tether.diameter_m",
        unit: "mm",
        factor: 1e3,
        lo: 1.5e-3,
        hi: 2.54e-3,
        get: |p| p.tether.diameter_m,
        set: |p, v| {
            let ea = p.tether.elastic_modulus_pa * tether_area(p);
            p.tether.diameter_m = v;
            p.tether.elastic_modulus_pa = ea / tether_area(p);
        },
        source: "a thinner strength-member-only Kevlar line (assumed lower end) to the flown \
                 TSS tether (2.4-2.54 mm)",
    },
    Unknown {
        name: "tether axial stiffness EA",
        key: "tether.elastic_modulus_pa",
        unit: "kN",
        factor: 1e-3,
        lo: 0.75e5,
        hi: 2.3e5,
        get: |p| p.tether.elastic_modulus_pa * tether_area(p),
        set: |p, v| p.tether.elastic_modulus_pa = v / tether_area(p),
        source: "Kevlar 29/49 fibre modulus 83/135 GPa times fill and braid efficiency: \
                 24-72 GPa on the 2 mm section",
    },
    Unknown {
        name: "tether damping F/E",
        key: "tether.damping_pa_s",
        unit: "s",
        factor: 1.0,
        lo: 0.2,
        hi: 5.0,
        get: |p| p.tether.damping_pa_s / p.tether.elastic_modulus_pa,
        set: |p, v| p.tether.damping_pa_s = v * p.tether.elastic_modulus_pa,
        source: "assumed: damping ratio of the first longitudinal mode 0.5-12 % \
                 (omega_1 = 0.05 rad/s)",
    },
    Unknown {
        name: "tether drag coefficient",
        key: "tether.drag_coefficient",
        unit: "",
        factor: 1.0,
        lo: 2.0,
        hi: 2.6,
        get: |p| p.tether.drag_coefficient,
        set: |p, v| p.tether.drag_coefficient = v,
        source: "free-molecular cylinder normal to the flow, diffuse reflection (Cook 1965)",
    },
    Unknown {
        name: "satellite drag coefficient",
        key: "satellite.drag_coefficient",
        unit: "",
        factor: 1.0,
        lo: 2.0,
        hi: 2.6,
        get: |p| p.satellite.drag_coefficient,
        set: |p, v| p.satellite.drag_coefficient = v,
        source: "free-molecular sphere, diffuse reflection (Cook 1965)",
    },
    Unknown {
        name: "satellite drag area",
        key: "satellite.drag_area_m2",
        unit: "m2",
        factor: 1.0,
        lo: 1.767,
        hi: 2.270,
        get: |p| p.satellite.drag_area_m2,
        set: |p, v| p.satellite.drag_area_m2 = v,
        source: "the TSS satellite is a 1.6 m sphere; +-0.1 m assumed",
    },
    Unknown {
        name: "drum inertia J/r^2",
        key: "drum.inertia_kg_m2",
        unit: "kg",
        factor: 1.0,
        lo: 0.0,
        hi: 200.0,
        get: |p| p.drum.inertia_kg_m2 / p.drum.radius_m.powi(2),
        set: |p, v| p.drum.inertia_kg_m2 = v * p.drum.radius_m.powi(2),
        source: "estimate: an empty reel of 0.3 m radius, 0-18 kg m2 (the wound tether's \
                 inertia is already in rho*L)",
    },
];

/// A modelling choice shown for context (not a physical unknown).
pub(super) struct Choice {
    /// What changes.
    pub(super) name: &'static str,
    /// Applies it.
    pub(super) apply: fn(&mut Params),
}

pub(super) const CHOICES: &[Choice] = &[
    Choice {
        name: "slack and 2 N switch read at the satellite",
        apply: |p| p.events.tension_station = tether_core::params::TensionStation::Satellite,
    },
    Choice {
        name: "slack and 2 N switch from the modal strain",
        apply: |p| p.events.tension_model = tether_core::params::TensionModel::Modal,
    },
    Choice {
        name: "inverse-square gravity",
        apply: |p| p.environment.gravity = tether_core::params::GravityModel::InverseSquare,
    },
    Choice {
        name: "modes start at zero (unstretched)",
        apply: |p| p.initial.modes = tether_core::params::InitialModes::Zero,
    },
    Choice {
        name: "nu = 4 longitudinal modes",
        apply: |p| p.tether.modes = 4,
    },
];
