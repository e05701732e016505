//! Trajectory extremes of one retrieval — tensions, angles, deployed length, satellite altitude
//! — taken at every accepted step end, every located event and interior points of every
//! accepted step on the integrator's dense output (so a dip between steps is not missed).
//!
//! Which interior points: the state-only quantities (length, angles, altitude) are read from the
//! interpolant at ¼, ½ and ¾ of each step (no right-hand-side evaluation); the tensions need the
//! model's right-hand side and are evaluated at the step midpoint (one evaluation per accepted
//! step), and where a new lowest control tension or highest station tension is plausible inside
//! the step (from the parabola through its start, midpoint and end tensions, or a tension still
//! falling, or rising, at its start), it is located by golden-section search on the dense
//! output, and a step longer than half the fastest mode's period whose modal tensions ring is
//! scanned first (`tracker.rs`, `search_tension_dip`). tests/paper.rs compares the paper cases'
//! extremes with trajectories sampled every 0.25 s; tests/physics.rs dispersed cases with a
//! tight reference.

use crate::model::{Model, Outputs};

/// Running extremes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremes {
    /// Minimum of the control tension (`events.tension_station`, `events.tension_model`) [N].
    pub min_tension_n: f64,
    /// Maximum tension over both stations (drum exit and satellite, `events.tension_model`) [N].
    pub max_tension_n: f64,
    /// Maximum |α| [rad].
    pub max_abs_alpha_rad: f64,
    /// Maximum |β| [rad].
    pub max_abs_beta_rad: f64,
    /// Maximum deployed (unstretched) length ℓ [m].
    pub max_length_m: f64,
    /// Minimum satellite altitude [m].
    pub min_satellite_altitude_m: f64,
}

impl Default for Extremes {
    fn default() -> Self {
        Extremes {
            min_tension_n: f64::INFINITY,
            max_tension_n: f64::NEG_INFINITY,
            max_abs_alpha_rad: 0.0,
            max_abs_beta_rad: 0.0,
            max_length_m: f64::NEG_INFINITY,
            min_satellite_altitude_m: f64::INFINITY,
        }
    }
}

impl Extremes {
    /// Takes the state-only quantities at physical state `y`.
    pub fn track_state(&mut self, model: &Model, y: &[f64]) {
        let sl = model.layout();
        self.max_abs_alpha_rad = self.max_abs_alpha_rad.max(y[sl.alpha()].abs());
        self.max_abs_beta_rad = self.max_abs_beta_rad.max(y[sl.beta()].abs());
        self.max_length_m = self.max_length_m.max(y[sl.length()]);
        // A point whose altitude cannot be below the lowest so far whatever its angles leaves
        // the minimum as it is: its two cosines are not needed (most points of a retrieval,
        // whose lowest altitude is at full deployment).
        let d = model.satellite_distance_m(y);
        if model.satellite_altitude_floor_m(d) > self.min_satellite_altitude_m {
            return;
        }
        let h = model.satellite_altitude_at_distance_m(y, d);
        if h.is_finite() {
            self.min_satellite_altitude_m = self.min_satellite_altitude_m.min(h);
        }
    }

    /// Takes the tensions of one right-hand-side evaluation.
    pub fn track_outputs(&mut self, model: &Model, out: &Outputs) {
        let t = model.control_tension(out);
        if t.is_finite() {
            self.min_tension_n = self.min_tension_n.min(t);
        }
        let tmax = model.max_station_tension(out);
        if tmax.is_finite() {
            self.max_tension_n = self.max_tension_n.max(tmax);
        }
    }

    /// Takes everything at one evaluated point.
    pub fn track(&mut self, model: &Model, y: &[f64], out: &Outputs) {
        self.track_state(model, y);
        self.track_outputs(model, out);
    }

    /// An extreme never taken (no finite value) as NaN.
    pub fn finite_or_nan(v: f64) -> f64 {
        if v.is_finite() {
            v
        } else {
            f64::NAN
        }
    }
}
