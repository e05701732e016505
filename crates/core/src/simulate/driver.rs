//! The driver of one run: the initial latches and immediate terminations, the loop that hands
//! the stepper, the scaled system and the tracker to the event locator, what each located
//! event does (terminate, latch a thruster, stop or release the drum brake) with the restart
//! of the integrator after it, and the summary's totals at the end.

use super::events::Event;
use super::extremes::Extremes;
use super::tracker::{Interrupt, Tracker};
use super::trajectory::RowKind;
use super::{empty_summary, Outcome, RunOptions, ScaledSystem, Summary, Trajectory};
use crate::model::{AxialLatch, Model, Outputs, SidePiece};
use crate::ode::{AnyStepper, EventLocator, OdeError, OdeSystem, StepperOptions, StopReason};
use crate::ode::{Stepper, Tolerances};
use crate::params::TetherEndAction;
use crate::state::StateLayout;

/// How a run ended, when it has ended: its outcome and time [s].
type Terminal = Option<(Outcome, f64)>;

/// The time step [s] of the probe that tells which way a side thruster's demand moves when it
/// sits exactly on a kink at a restart ([`Driver::demand_trend`]).
const TREND_PROBE_S: f64 = 1e-6;

/// Most events the driver acts on at one instant before it ends the run as failed: each
/// switch there (a latch, a kink, a drum stop, a release) is acted on once, so more than a
/// few in a row at the same time means two of them undo each other (a loop that would
/// otherwise run until the step budget is used up).
const MAX_EVENTS_AT_ONE_INSTANT: u32 = 64;

/// The demands d₁, d₂ of the side thrusters [N] in `out`.
fn demands(out: &Outputs) -> [f64; 2] {
    [out.thrust_inplane_demand_n, out.thrust_outofplane_demand_n]
}

/// How [`Driver::restart_stepper`] chooses the integrator's first step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Restart {
    /// From the automatic estimate: at t = 0, and after a drum stop, a release or the axial
    /// switch, which jump the forcing of the longitudinal modes and ring them (a first step
    /// small enough for the locator and the tracker to follow the ringing from its start).
    Estimated,
    /// The step the controller proposed last: after a side thruster's latch or kink, which
    /// leave the time scale of the solution as it was.
    KeepingStep,
}

/// The state of one run between events.
pub(super) struct Driver<'m> {
    model: &'m Model,
    sys: ScaledSystem<'m>,
    stepper: AnyStepper,
    loc: EventLocator,
    tr: Tracker<'m>,
    summary: Summary,
    /// Time of `yi` [s].
    t: f64,
    /// Internal state at `t`.
    yi: Vec<f64>,
}

impl<'m> Driver<'m> {
    pub(super) fn new(model: &'m Model, opts: &RunOptions) -> Self {
        let p = &model.params;
        let n = model.dim();
        let sopts = StepperOptions {
            tol: Tolerances {
                rtol: p.solver.rtol,
                atol: p.solver.atol,
            },
            h_init: None,
            h_max: p.solver.max_step_s,
            h_min: 1e-10,
            max_steps: p.solver.max_steps,
        };
        Driver {
            model,
            sys: ScaledSystem::new(model),
            stepper: AnyStepper::new(p.solver.method, n, sopts),
            loc: EventLocator::new(n, Event::ALL.len()),
            tr: Tracker::new(model, opts),
            summary: empty_summary(p.initial.length_m),
            t: 0.0,
            yi: vec![0.0; n],
        }
    }

    /// Runs to the end: the event locator integrates until an event, the time limit, a stop
    /// (cancellation, wall clock) or a failure; each event is acted on and the search goes on.
    pub(super) fn run(mut self) -> (Summary, Option<Trajectory>) {
        let mut terminal = self.start();
        let p = &self.model.params;
        // Events in a row at one instant, and that instant.
        let mut repeats = (0u32, f64::NAN);
        while terminal.is_none() {
            let found = self.loc.solve_until(
                &mut self.stepper,
                &mut self.sys,
                p.events.time_limit_s,
                p.solver.event_tol_s,
                &mut self.tr,
            );
            match found {
                Ok(StopReason::RootFound { index, t }) => {
                    let e = Event::from_index(index);
                    repeats = if t == repeats.1 {
                        (repeats.0 + 1, t)
                    } else {
                        (1, t)
                    };
                    if repeats.0 > MAX_EVENTS_AT_ONE_INSTANT {
                        self.t = t;
                        let msg = format!(
                            "{MAX_EVENTS_AT_ONE_INSTANT} events in a row at t = {t} s, the last \
                             {e:?}: the switches undo one another without time advancing"
                        );
                        self.fail(t, msg);
                        break;
                    }
                    terminal = self.at_event(e, t);
                }
                Ok(StopReason::TstopReached) => {
                    self.sync_to_stepper();
                    terminal = Some((Outcome::Timeout, self.t));
                }
                Ok(StopReason::Interrupted) => {
                    self.sync_to_stepper();
                    self.interrupted();
                    break;
                }
                Err(e) => {
                    self.sync_to_stepper();
                    self.failed(e);
                    break;
                }
            }
        }
        self.finish(terminal)
    }

    /// Moves the driver's point to the stepper's (the end of its last step, or its restart).
    fn sync_to_stepper(&mut self) {
        self.t = Stepper::<ScaledSystem>::t(&self.stepper);
        self.yi
            .copy_from_slice(Stepper::<ScaledSystem>::y(&self.stepper));
    }

    /// Evaluates the event values at (`t`, `yi`) after a latch or state change; they are the
    /// start of the locator's next search.
    fn refresh(&mut self) {
        self.loc
            .restart(&mut self.sys, &mut self.tr, self.t, &self.yi);
    }

    /// The event function of `e` at the current point (as of the last [`Self::refresh`]).
    fn g(&self, e: Event) -> f64 {
        self.loc.start_values()[e.index()]
    }

    /// The initial state, the latches and the drum brake already met at t = 0, the start row
    /// and the immediate terminations.
    fn start(&mut self) -> Terminal {
        let y0 = self.model.initial_state();
        self.sys.to_internal(&y0, &mut self.yi);
        self.refresh();
        self.latch_passed_thresholds(false);
        self.tr.ext.track(self.model, &self.tr.yp, &self.sys.out);
        self.push_row(RowKind::Start);
        if let Some(end) = self.already_met() {
            return Some(end);
        }
        if self.g(Event::TetherEnd) <= 0.0 && self.paying_out_at_start() {
            if let Some(o) = self.tether_end() {
                return Some((o, 0.0));
            }
        }
        self.restart_stepper(Restart::Estimated);
        None
    }

    /// Restarts the integrator at the current point, its largest step set for the latches
    /// now on ([`Self::max_step_s`]) and its step budget to what is left of the run's
    /// `solver.max_steps` (the stepper counts attempts only since its last reset, and a run
    /// may restart at every latch). After a switch its first step is the one its controller
    /// proposed last ([`Stepper::restart`]).
    fn restart_stepper(&mut self, kind: Restart) {
        let h_max = self.max_step_s();
        let stats = Stepper::<ScaledSystem>::stats(&self.stepper);
        let used = stats.steps + stats.rejected;
        let left = self.model.params.solver.max_steps.saturating_sub(used);
        Stepper::<ScaledSystem>::set_max_step(&mut self.stepper, h_max);
        Stepper::<ScaledSystem>::set_step_budget(&mut self.stepper, left);
        match kind {
            Restart::Estimated => self.stepper.reset(&mut self.sys, self.t, &self.yi),
            Restart::KeepingStep => self.stepper.restart(&mut self.sys, self.t, &self.yi),
        }
    }

    /// `solver.max_step_s`, and while the brake holds at most half a period of the fastest
    /// mode ([`Model::fastest_mode_period_s`]). **[Choice]** (docs/model.md §4, *Steps while
    /// the brake holds*): the drum stop rings the modes, and the hold ends when the brake's
    /// load, which carries them at an amplitude as large as its mean, falls through −1 N;
    /// the event locator sees that load at the step's start, midpoint and end, so with the
    /// probes a quarter period apart each half-swing of the load is sampled twice. A method
    /// whose steps the modes do not limit (exprk43: 90 s steps against an 18 s mode) would
    /// otherwise step over the release.
    fn max_step_s(&self) -> f64 {
        let limit = self.model.params.solver.max_step_s;
        if self.sys.latches.brake {
            limit.min(0.5 * self.model.fastest_mode_period_s())
        } else {
            limit
        }
    }

    /// Latches every thruster whose threshold is already passed at the current point, again
    /// until none is left (one thruster's force moves the tension that the axial threshold
    /// reads), and settles the side pieces; `record` adds a trajectory row per latch (not at
    /// the start, whose row shows them).
    fn latch_passed_thresholds(&mut self, record: bool) {
        const ON: [(Event, RowKind); 3] = [
            (Event::InplaneOn, RowKind::InplaneOn),
            (Event::OutofplaneOn, RowKind::OutofplaneOn),
            (Event::AxialOn, RowKind::AxialOn),
        ];
        loop {
            let due = ON.map(|(e, _)| self.g(e) <= 0.0);
            if !due.contains(&true) {
                break;
            }
            for ((e, _), due) in ON.iter().zip(due) {
                if due {
                    self.latch(*e);
                }
            }
            self.refresh();
            self.settle_side_pieces();
            for ((_, kind), due) in ON.iter().zip(due) {
                if due && record {
                    self.push_row(*kind);
                }
            }
        }
        self.settle_side_pieces();
    }

    /// A slack, wrap-up, altitude floor or breaking load already met at the current point
    /// (as of the last `refresh`): the run's end, or for a slack that does not stop the run
    /// its record. The locator sees only crossings along a step; an action at an event can
    /// move a function past its zero at once (the axial thrust switching on drops the
    /// tension by more than its threshold, the drum stop's impact load raises it), so the
    /// start and every restart check here.
    fn already_met(&mut self) -> Terminal {
        if self.g(Event::Slack) <= 0.0 {
            self.tr.ext.track(self.model, &self.tr.yp, &self.sys.out);
            if let Some(end) = self.slack() {
                return Some(end);
            }
        }
        if self.g(Event::WrapupAlpha) <= 0.0 || self.g(Event::WrapupBeta) <= 0.0 {
            return Some((Outcome::Wrapup, self.t));
        }
        self.floor_or_break().map(|o| (o, self.t))
    }

    /// Altitude floor or breaking load already passed at the current point.
    fn floor_or_break(&self) -> Option<Outcome> {
        if self.g(Event::AltitudeFloor) <= 0.0 {
            Some(Outcome::AltitudeFloor)
        } else if self.g(Event::TetherBreak) <= 0.0 {
            Some(Outcome::TetherBroken)
        } else {
            None
        }
    }

    /// At t = 0 with the whole tether out: is the reel paying out (u₁ > 0, or u₁ = 0 and
    /// u̇₁ ≥ 0)? Then the brake engages at once.
    fn paying_out_at_start(&mut self) -> bool {
        let iu = self.model.layout().reel_rate();
        let mut dy = vec![0.0; self.yi.len()];
        self.sys.rhs(self.t, &self.yi, &mut dy);
        let u1 = self.yi[iu];
        u1 > 0.0 || (u1 == 0.0 && dy[iu] >= 0.0)
    }

    /// Ends the run after the tracker asked to stop: `failed` when cancelled, `timeout` when
    /// the wall-clock budget ran out.
    fn interrupted(&mut self) {
        match self.tr.interrupt {
            Some(Interrupt::WallLimit(limit)) => self.out_of_budget(format!(
                "wall-clock limit of {limit} s reached at t = {} s",
                self.t
            )),
            Some(Interrupt::Cancelled) | None => {
                self.fail(self.t, format!("cancelled at t = {} s", self.t));
            }
        }
    }

    /// Ends the run on an integrator error: `timeout` when the step budget is used up,
    /// `failed` otherwise.
    fn failed(&mut self, e: OdeError) {
        match e {
            OdeError::TooManySteps { t, .. } => self.out_of_budget(format!(
                "step budget solver.max_steps = {} used up at t = {t} s",
                self.model.params.solver.max_steps
            )),
            e => {
                let msg = self.explain_failure(e.to_string(), self.t == 0.0);
                self.fail(self.t, msg);
            }
        }
    }

    /// Ends the run as `timeout` because its wall-clock or step budget ran out.
    fn out_of_budget(&mut self, msg: String) {
        self.summary.outcome = Outcome::Timeout;
        self.summary.error = Some(msg);
        self.summary.end_time_s = self.t;
    }

    /// A failure message, with the violated constraint of the initial state when the run
    /// fails before its first accepted step.
    fn explain_failure(&self, msg: String, at_start: bool) -> String {
        if !at_start {
            return msg;
        }
        match self.model.initial_state_problem() {
            Some(why) => format!("{msg}: the initial state is not usable: {why}"),
            None => msg,
        }
    }

    fn fail(&mut self, t: f64, msg: String) {
        self.summary.outcome = Outcome::Failed;
        self.summary.error = Some(msg);
        self.summary.end_time_s = t;
    }

    /// A trajectory row at the current point (as of the last evaluation).
    fn push_row(&mut self, kind: RowKind) {
        self.tr.push_row(kind, self.t, &self.sys.out);
    }

    /// Moves to the located event at `tr` and acts on it; restarts the integrator there
    /// unless the run ends.
    fn at_event(&mut self, e: Event, tr: f64) -> Terminal {
        let rings_before = self.rings_modes_latches();
        Stepper::<ScaledSystem>::interpolate(&self.stepper, tr, &mut self.yi);
        self.t = tr;
        self.refresh();
        if e != Event::TetherEnd {
            self.tr.ext.track(self.model, &self.tr.yp, &self.sys.out);
        }
        let terminal = match e {
            Event::Completion => {
                self.summary.retrieval_time_s = Some(tr);
                Some(Outcome::Completed)
            }
            Event::Slack => return self.slack(),
            Event::WrapupAlpha | Event::WrapupBeta => Some(Outcome::Wrapup),
            Event::AltitudeFloor => Some(Outcome::AltitudeFloor),
            Event::TetherBreak => Some(Outcome::TetherBroken),
            Event::TetherEnd => self.tether_end(),
            Event::BrakeRelease => {
                self.release_brake();
                None
            }
            // A kink of a side thruster's law: the next piece, in `settle_side_pieces` below.
            Event::InplaneDemandLow
            | Event::InplaneDemandZero
            | Event::InplaneDemandHigh
            | Event::OutofplaneDemandLow
            | Event::OutofplaneDemandZero
            | Event::OutofplaneDemandHigh => None,
            // A threshold: its function is at or past zero here, so the restart below latches
            // it (with any other threshold already passed) and records its row.
            Event::InplaneOn | Event::OutofplaneOn | Event::AxialOn => None,
        };
        if terminal.is_some() {
            return terminal.map(|o| (o, tr));
        }
        // After a kink, a latch, a drum stop or release (the last two jump u₁ and with it the
        // tension and the demands): what the new latches and state already meet here.
        self.latch_passed_thresholds(true);
        if let Some(end) = self.already_met() {
            return Some(end);
        }
        // A drum stop, a release or the axial switch jumps the modes' forcing and rings them.
        let rings = matches!(e, Event::TetherEnd | Event::BrakeRelease)
            || self.rings_modes_latches() != rings_before;
        self.restart_stepper(if rings {
            Restart::Estimated
        } else {
            Restart::KeepingStep
        });
        None
    }

    /// The latches whose switching jumps the forcing of the longitudinal modes: the axial
    /// thruster and the drum brake.
    fn rings_modes_latches(&self) -> (bool, bool) {
        (self.sys.latches.axial.is_some(), self.sys.latches.brake)
    }

    /// Holds each latched side thruster, until the next restart, to the piece of its law
    /// ([`SidePiece`]) that the demand is on at the current point (as of the last `refresh`);
    /// a demand exactly on a kink (a located root may land on it) takes the piece on the side
    /// it moves to. Re-evaluates the event functions if anything changed. Every restart of
    /// the integrator passes here, so a step never sees a kink of the law.
    fn settle_side_pieces(&mut self) {
        let limit = self.model.params.thrusters.side_limit_n;
        let on = [self.sys.latches.inplane, self.sys.latches.outofplane];
        let here = demands(&self.sys.out);
        let mut evaluated_elsewhere = false;
        let mut changed = false;
        for (i, (on, d)) in on.into_iter().zip(here).enumerate() {
            if !on {
                continue;
            }
            let piece = if let Some(piece) = SidePiece::containing(d, limit) {
                piece
            } else if let Some((below, above)) = SidePiece::meeting_at(d, limit) {
                evaluated_elsewhere = true;
                if self.demand_trend(i) >= 0.0 {
                    above
                } else {
                    below
                }
            } else {
                continue; // NaN: the run fails at its next step.
            };
            changed |= piece != self.sys.latches.side_pieces[i];
            self.sys.latches.side_pieces[i] = piece;
        }
        if changed || evaluated_elsewhere {
            self.refresh();
        }
    }

    /// How demand `i` changes from the current point: its value after one Euler step of
    /// [`TREND_PROBE_S`] along the flow minus its value here (leaves other outputs in
    /// `sys.out`; the caller refreshes).
    fn demand_trend(&mut self, i: usize) -> f64 {
        let mut f = vec![0.0; self.yi.len()];
        self.sys.rhs(self.t, &self.yi, &mut f);
        let d0 = demands(&self.sys.out)[i];
        let y1: Vec<f64> = (self.yi.iter().zip(&f))
            .map(|(y, f)| y + TREND_PROBE_S * f)
            .collect();
        self.sys.rhs(self.t + TREND_PROBE_S, &y1, &mut f);
        demands(&self.sys.out)[i] - d0
    }

    /// Slack at the current point: ends the run (`events.stop_at_slack`), or is recorded and
    /// switched off. A slack that does not stop the run changes nothing in the right-hand
    /// side, so the integrator is not restarted: the locator goes on searching the rest of the
    /// current step from the slack.
    fn slack(&mut self) -> Terminal {
        if self.summary.slack_time_s.is_none() {
            self.summary.slack_time_s = Some(self.t);
            self.summary.slack_length_m = Some(self.tr.yp[StateLayout::LENGTH]);
        }
        if self.model.params.events.stop_at_slack {
            return Some((Outcome::Slack, self.t));
        }
        self.tr.slack_seen = true;
        self.refresh();
        None
    }

    /// Switches a thruster latch on at the current point.
    fn latch(&mut self, e: Event) {
        let t = self.t;
        match e {
            Event::InplaneOn => {
                self.sys.latches.inplane = true;
                self.summary.first_fire_inplane_s = Some(t);
            }
            Event::OutofplaneOn => {
                self.sys.latches.outofplane = true;
                self.summary.first_fire_outofplane_s = Some(t);
            }
            _ => {
                let length_m = self.tr.yp[StateLayout::LENGTH];
                self.sys.latches.axial = Some(AxialLatch {
                    since_s: t,
                    length_m,
                });
                self.summary.first_fire_axial_s = Some(t);
                self.summary.axial_on_length_m = Some(length_m);
            }
        }
    }

    /// The whole tether is out at the current point: end the run (`stop`) or stop the drum
    /// with the brake (`brake`), releasing it at once if the law already commands reel-in.
    fn tether_end(&mut self) -> Option<Outcome> {
        let model = self.model;
        self.summary.tether_end_count += 1;
        self.summary.first_tether_end_s.get_or_insert(self.t);
        self.sys.to_physical(&self.yi, &mut self.tr.yp);
        match model.params.events.at_tether_end {
            TetherEndAction::Stop => {
                // The located point lies within the event tolerance past the end.
                let yp = &mut self.tr.yp;
                yp[StateLayout::LENGTH] = yp[StateLayout::LENGTH].min(model.params.tether.length_m);
                self.sys.to_internal(&self.tr.yp, &mut self.yi);
                self.refresh();
                self.tr.ext.track(model, &self.tr.yp, &self.sys.out);
                Some(Outcome::TetherEnd)
            }
            TetherEndAction::Brake => {
                let stop = model.apply_drum_stop(&mut self.tr.yp);
                self.summary.brake_energy_lost_j += stop.energy_lost_j;
                self.sys.to_internal(&self.tr.yp, &mut self.yi);
                self.sys.latches.brake = true;
                self.refresh();
                self.tr.ext.track(model, &self.tr.yp, &self.sys.out);
                self.push_row(RowKind::TetherEnd);
                if self.g(Event::BrakeRelease) <= 0.0 {
                    self.release_brake();
                }
                // The impact load may break the tether or the stop may end the run at once.
                self.floor_or_break()
            }
        }
    }

    /// Releases the brake; the held reel is at rest (u₁ = 0 exactly, whatever an IMEX
    /// method's split did to the unused u₁ component during the hold).
    fn release_brake(&mut self) {
        let iu = self.model.layout().reel_rate();
        self.yi[iu] = 0.0;
        self.sys.latches.brake = false;
        self.refresh();
        self.push_row(RowKind::BrakeRelease);
    }

    /// The final row and the summary's totals.
    fn finish(mut self, terminal: Terminal) -> (Summary, Option<Trajectory>) {
        if let Some((outcome, tt)) = terminal {
            self.summary.outcome = outcome;
            self.summary.end_time_s = tt;
        }
        let end_time_s = self.summary.end_time_s;
        let mut d = vec![0.0; self.yi.len()];
        self.sys.rhs(end_time_s, &self.yi, &mut d);
        self.sys.to_physical(&self.yi, &mut self.tr.yp);
        let yp = &self.tr.yp;
        let ended_finite =
            self.summary.outcome != Outcome::Failed || yp.iter().all(|v| v.is_finite());
        if ended_finite {
            self.tr.push_row(RowKind::End, end_time_s, &self.sys.out);
        }
        self.totals();
        (self.summary, self.tr.traj)
    }

    /// The summary's final state, impulses, work counters and extremes.
    fn totals(&mut self) {
        let sl = self.model.layout();
        let (s, yp) = (&mut self.summary, &self.tr.yp);
        s.final_length_m = yp[sl.length()];
        s.impulse_inplane_n_s = yp[sl.impulse_inplane()];
        s.impulse_outofplane_n_s = yp[sl.impulse_outofplane()];
        s.impulse_axial_n_s = yp[sl.impulse_axial()];
        s.total_impulse_n_s =
            s.impulse_inplane_n_s + s.impulse_outofplane_n_s + s.impulse_axial_n_s;
        let stats = Stepper::<ScaledSystem>::stats(&self.stepper);
        s.steps = stats.steps;
        s.rejected_steps = stats.rejected;
        s.rhs_evals = self.sys.evals;
        let x = &self.tr.ext;
        s.min_tension_n = Extremes::finite_or_nan(x.min_tension_n);
        s.max_tension_n = Extremes::finite_or_nan(x.max_tension_n);
        s.max_abs_alpha_rad = x.max_abs_alpha_rad;
        s.max_abs_beta_rad = x.max_abs_beta_rad;
        s.max_length_m = Extremes::finite_or_nan(x.max_length_m);
        s.min_satellite_altitude_m = Extremes::finite_or_nan(x.min_satellite_altitude_m);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{simulate, RunOptions, WALL_CHECK_STEPS};
    use crate::params::Params;
    use crate::Outcome;
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;

    /// A run whose cancellation flag is already set stops before its first step, as `failed`
    /// saying so, with the start and end rows of its trajectory.
    #[test]
    fn cancelled_before_the_first_step() {
        let opts = RunOptions {
            cancel: Some(Arc::new(AtomicBool::new(true))),
            sample_interval_s: Some(100.0),
            ..RunOptions::default()
        };
        let (s, tr) = simulate(&Params::paper_thrust(), &opts).expect("valid preset");
        assert_eq!(s.outcome, Outcome::Failed);
        assert_eq!(s.error.as_deref(), Some("cancelled at t = 0 s"));
        assert_eq!((s.steps, s.end_time_s), (0, 0.0));
        assert_eq!(tr.expect("asked for").len(), 2);
    }

    /// `solver.max_steps` bounds the attempts of the whole run, not of one segment between
    /// restarts: paper-thrust restarts at each thruster latch, and a budget one attempt short
    /// of what the run takes ends it as `timeout`, while the exact count completes it.
    #[test]
    fn the_step_budget_covers_the_whole_run_across_restarts() {
        let opts = RunOptions::default();
        let mut p = Params::paper_thrust();
        let (full, _) = simulate(&p, &opts).expect("valid preset");
        assert_eq!(full.outcome, Outcome::Completed);
        let attempts = full.steps + full.rejected_steps;
        p.solver.max_steps = attempts;
        let (exact, _) = simulate(&p, &opts).expect("valid");
        assert_eq!(exact.outcome, Outcome::Completed);
        assert_eq!(exact.steps + exact.rejected_steps, attempts);
        p.solver.max_steps = attempts - 1;
        let (short, _) = simulate(&p, &opts).expect("valid");
        assert_eq!(short.outcome, Outcome::Timeout);
        assert_eq!(short.steps + short.rejected_steps, attempts - 1);
        let msg = short.error.expect("error text");
        assert!(
            msg.starts_with(&format!(
                "step budget solver.max_steps = {} used up at t = ",
                attempts - 1
            )),
            "{msg}"
        );
    }

    /// A zero wall-clock budget is found used up at the first read of the clock, which comes
    /// before step number `WALL_CHECK_STEPS`: the run ends as `timeout` after one step fewer.
    #[test]
    fn wall_clock_budget_is_read_every_wall_check_steps() {
        let opts = RunOptions {
            wall_limit_s: Some(0.0),
            ..RunOptions::default()
        };
        let (s, _) = simulate(&Params::paper_thrust(), &opts).expect("valid preset");
        assert_eq!(s.outcome, Outcome::Timeout);
        assert_eq!(s.steps, u64::from(WALL_CHECK_STEPS) - 1);
        let msg = s.error.expect("error text");
        assert!(
            msg.starts_with("wall-clock limit of 0 s reached at t = "),
            "{msg}"
        );
    }
}
