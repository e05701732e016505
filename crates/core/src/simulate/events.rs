//! The events of a retrieval: the [`Event`] enum (its index is the event's slot in the event
//! locator), the direction in which each event function crosses, and the event functions
//! themselves ([`event_values`]) at a physical state with the model's outputs there.

use crate::model::{Latches, Model, Outputs, SidePiece};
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
    /// The in-plane law's demand d₁ (F₁ before its clamp) crosses −`thrusters.side_limit_n`:
    /// g = d₁ + limit, either direction. This and the next two are the kinks of F₁ and of the
    /// impulse rate |F₁| (the clamp's corners and the zero of |·|), which no step should
    /// straddle: a step across one loses the integrator's order, and across a fast reversal
    /// (d₁ sweeps from −limit to +limit in well under a step when the reel rate is large) it
    /// misses the notch in |F₁| altogether. Each crosses once in a monotone sweep, so the
    /// locator sees it at the probe points. The integrator restarts on it; nothing else
    /// changes.
    InplaneDemandLow,
    /// d₁ crosses 0 (|F₁| has its kink there): g = d₁, either direction.
    InplaneDemandZero,
    /// d₁ crosses +limit: g = d₁ − limit, either direction.
    InplaneDemandHigh,
    /// As [`Event::InplaneDemandLow`] for the out-of-plane demand d₂.
    OutofplaneDemandLow,
    /// As [`Event::InplaneDemandZero`] for d₂.
    OutofplaneDemandZero,
    /// As [`Event::InplaneDemandHigh`] for d₂.
    OutofplaneDemandHigh,
}

/// The kink events of each side thruster (in-plane, out-of-plane), at demand = −limit, 0 and
/// +limit: the one list that [`Event::is_thrust_kink`] and the event functions read.
pub const THRUST_KINKS: [[Event; 3]; 2] = [
    [
        Event::InplaneDemandLow,
        Event::InplaneDemandZero,
        Event::InplaneDemandHigh,
    ],
    [
        Event::OutofplaneDemandLow,
        Event::OutofplaneDemandZero,
        Event::OutofplaneDemandHigh,
    ],
];

/// Number of [`Event`]s.
pub(super) const N_EV: usize = 17;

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
        Event::InplaneDemandLow,
        Event::InplaneDemandZero,
        Event::InplaneDemandHigh,
        Event::OutofplaneDemandLow,
        Event::OutofplaneDemandZero,
        Event::OutofplaneDemandHigh,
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
            e if e.is_thrust_kink() => Direction::Either,
            _ => Direction::Falling,
        }
    }

    /// A kink of a side thruster's force (the integrator only restarts there): one of
    /// [`THRUST_KINKS`].
    pub const fn is_thrust_kink(self) -> bool {
        let mut i = 0;
        while i < THRUST_KINKS.len() {
            let mut k = 0;
            while k < 3 {
                if THRUST_KINKS[i][k] as usize == self as usize {
                    return true;
                }
                k += 1;
            }
            i += 1;
        }
        false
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
    thrust_kink_values(th.side_limit_n, latches, out, g);
}

/// The kink functions of the side thrusters (demand minus each of [`SidePiece::kinks`]:
/// demand + limit, demand, demand − limit; 1 while a thruster is off) into their slots of `g`.
fn thrust_kink_values(limit: f64, latches: &Latches, out: &Outputs, g: &mut [f64]) {
    let thrusters = [
        (latches.inplane, out.thrust_inplane_demand_n),
        (latches.outofplane, out.thrust_outofplane_demand_n),
    ];
    for ((on, demand), events) in thrusters.into_iter().zip(THRUST_KINKS) {
        for (e, kink) in events.into_iter().zip(SidePiece::kinks(limit)) {
            g[e.index()] = if on { demand - kink } else { 1.0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;

    /// The three kink functions of a latched side thruster are d + limit, d and d − limit
    /// (zero at the clamp's corners and at |F|'s kink), and 1 while the thruster is off.
    #[test]
    fn thrust_kinks_are_the_clamp_corners_and_the_zero_of_the_demand() {
        let model = Model::new(&Params::paper_thrust());
        let lim = model.params.thrusters.side_limit_n;
        let y = model.initial_state();
        let out = Outputs {
            thrust_inplane_demand_n: -0.25 * lim,
            thrust_outofplane_demand_n: 3.0 * lim,
            ..Outputs::default()
        };
        let mut g = [0.0; N_EV];
        let on = Latches {
            inplane: true,
            outofplane: true,
            ..Latches::default()
        };
        event_values(&model, &on, &y, &out, false, &mut g);
        let kink = |e: Event| g[e.index()];
        assert_eq!(kink(Event::InplaneDemandLow), 0.75 * lim);
        assert_eq!(kink(Event::InplaneDemandZero), -0.25 * lim);
        assert_eq!(kink(Event::InplaneDemandHigh), -1.25 * lim);
        assert_eq!(kink(Event::OutofplaneDemandLow), 4.0 * lim);
        assert_eq!(kink(Event::OutofplaneDemandZero), 3.0 * lim);
        assert_eq!(kink(Event::OutofplaneDemandHigh), 2.0 * lim);
        event_values(&model, &Latches::default(), &y, &out, false, &mut g);
        let kinks: Vec<Event> = Event::ALL
            .into_iter()
            .filter(|e| e.is_thrust_kink())
            .collect();
        assert_eq!(kinks, THRUST_KINKS.concat(), "the six kinks, in slot order");
        for e in kinks {
            assert_eq!(g[e.index()], 1.0, "{e:?} while off");
            assert_eq!(e.direction(), Direction::Either, "{e:?}");
        }
    }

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
