//! The events of a retrieval: the [`Event`] enum (its index is the event's slot in the event
//! locator), the direction in which each event function crosses, and the event functions
//! themselves ([`event_values`]) at a physical state with the model's outputs there.

use crate::model::{Latches, Model, Outputs};
use crate::ode::Direction;

/// The located events. Each has an event function g ([`event_values`]); the event is a
/// crossing of g from > 0 to ≤ 0 (for [`Event::TetherEnd`] also from 0 to < 0, as a run may
/// start with the whole tether out), located on the dense output to `solver.event_tol_s`.
/// An event that does not apply (a latch already on, a brake already off) has g = 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// Retrieval complete: g = ℓ − `events.completion_length_m`.
    Completion,
    /// Slack: g = control tension.
    Slack,
    /// In-plane wrap-up: g = `events.wrapup_limit_rad` − |α|.
    WrapupAlpha,
    /// Out-of-plane wrap-up: g = `events.wrapup_limit_rad` − |β|.
    WrapupBeta,
    /// Whole tether deployed while the brake is off: g = L − ℓ.
    TetherEnd,
    /// Brake release while it holds: g = brake force + [`BRAKE_RELEASE_HYSTERESIS_N`].
    BrakeRelease,
    /// Satellite below the floor: g = altitude − `events.min_satellite_altitude_m`.
    AltitudeFloor,
    /// Tether breaks: g = `tether.breaking_load_n` − max(exit, satellite tension).
    TetherBreak,
    /// In-plane thruster latches on: g = α − threshold.
    InplaneOn,
    /// Out-of-plane thruster latches on: g = threshold − |β|.
    OutofplaneOn,
    /// Tether-aligned thruster latches on: g = control tension − threshold.
    AxialOn,
}

/// Number of [`Event`]s.
pub(super) const N_EV: usize = 11;

/// The brake releases once the torque law pulls in at least this much harder than the tether
/// pulls out [N]: the hysteresis that keeps a hold from chattering (after a release u̇₁ < 0, so
/// ℓ leaves L before it can come back).
pub const BRAKE_RELEASE_HYSTERESIS_N: f64 = 1.0;

impl Event {
    /// Every event, in index order.
    pub const ALL: [Event; N_EV] = [
        Event::Completion,
        Event::Slack,
        Event::WrapupAlpha,
        Event::WrapupBeta,
        Event::TetherEnd,
        Event::BrakeRelease,
        Event::AltitudeFloor,
        Event::TetherBreak,
        Event::InplaneOn,
        Event::OutofplaneOn,
        Event::AxialOn,
    ];

    /// The event's slot in the event locator's values.
    pub(super) const fn index(self) -> usize {
        self as usize
    }

    /// The event in slot `k` of the event locator's values (`k < N_EV`).
    pub(super) const fn from_index(k: usize) -> Event {
        Event::ALL[k]
    }

    /// Which crossings of g count: from > 0 to ≤ 0, and for [`Event::TetherEnd`] also from 0
    /// to < 0 (a run may start with the whole tether out and pay out from there).
    pub const fn direction(self) -> Direction {
        match self {
            Event::TetherEnd => Direction::FallingOrLeavingZero,
            _ => Direction::Falling,
        }
    }

    /// The direction of every event, in index order.
    pub(super) const DIRECTIONS: [Direction; N_EV] = {
        let mut d = [Direction::Falling; N_EV];
        let mut k = 0;
        while k < N_EV {
            d[k] = Event::ALL[k].direction();
            k += 1;
        }
        d
    };
}

/// Event functions at physical state y with the outputs of the model there, into `g`
/// (indexed by [`Event::index`], length [`N_EV`]).
pub(super) fn event_values(
    model: &Model,
    latches: &Latches,
    y: &[f64],
    out: &Outputs,
    slack_seen: bool,
    g: &mut [f64],
) {
    let p = &model.params;
    let tension = model.control_tension(out);
    let sl = model.layout();
    let (alpha, beta) = (y[sl.alpha()], y[sl.beta()]);
    let off = 1.0;
    let mut set = |e: Event, v: f64| g[e.index()] = v;
    set(
        Event::Completion,
        if p.drum.locked {
            off
        } else {
            y[sl.length()] - p.events.completion_length_m
        },
    );
    set(
        Event::Slack,
        if p.events.stop_at_slack || !slack_seen {
            tension
        } else {
            off
        },
    );
    set(Event::WrapupAlpha, p.events.wrapup_limit_rad - alpha.abs());
    set(Event::WrapupBeta, p.events.wrapup_limit_rad - beta.abs());
    set(
        Event::TetherEnd,
        if p.drum.locked || latches.brake {
            off
        } else {
            p.tether.length_m - y[sl.length()]
        },
    );
    set(
        Event::BrakeRelease,
        if latches.brake {
            out.brake_force_n + BRAKE_RELEASE_HYSTERESIS_N
        } else {
            off
        },
    );
    set(
        Event::AltitudeFloor,
        out.satellite_altitude_m - p.events.min_satellite_altitude_m,
    );
    set(
        Event::TetherBreak,
        p.tether.breaking_load_n - model.max_station_tension(out),
    );
    let th = &p.thrusters;
    set(
        Event::InplaneOn,
        if th.inplane && !latches.inplane {
            alpha - th.inplane_threshold_rad
        } else {
            off
        },
    );
    set(
        Event::OutofplaneOn,
        if th.outofplane && !latches.outofplane {
            th.outofplane_threshold_rad - beta.abs()
        } else {
            off
        },
    );
    set(
        Event::AxialOn,
        if th.axial && latches.axial.is_none() {
            tension - th.axial_tension_threshold_n
        } else {
            off
        },
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The locator's slot k holds `Event::ALL[k]`: the list, the discriminants and
    /// `from_index` agree, and every event is listed once.
    #[test]
    fn event_slots_match_the_enum() {
        for (k, e) in Event::ALL.iter().enumerate() {
            assert_eq!(e.index(), k, "{e:?}");
            assert_eq!(Event::from_index(k), *e);
            assert_eq!(Event::DIRECTIONS[k], e.direction());
        }
        // Only the tether end counts a start on its zero (a run may begin fully deployed).
        let leaving: Vec<_> = Event::ALL
            .into_iter()
            .filter(|e| e.direction() == Direction::FallingOrLeavingZero)
            .collect();
        assert_eq!(leaving, [Event::TetherEnd]);
    }
}
