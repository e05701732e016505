//! Event location on the dense output, the one event path of the crate: the production
//! driver (`simulate::run_model`) and the unit tests below call the same [`EventLocator`].
//!
//! [`EventLocator::solve_until`] steps an integrator until `t_stop`, the first crossing of an
//! event function, or a stop asked for by the caller. What the caller supplies is an
//! [`EventHandler`]: the event functions (evaluated with `&mut` access to the system, so they
//! may use the system's physical state and outputs), one [`Direction`] per event, a check
//! before each step and a hook after each accepted step (trajectory samples, extremes). The
//! free function [`solve_until`] wraps a closure and a slice of directions as a handler.
//!
//! Per accepted step `[t_prev, t]` the locator evaluates the event functions at the step's
//! midpoint and at its end ([`Probe::StepMid`], [`Probe::StepEnd`]); with the values at the
//! start of the step ([`Probe::Start`]) that gives two sub-intervals. The handler may add one
//! more point inside the step ([`EventHandler::interior_probe`], [`Probe::Interior`]): where
//! its own search found an event function past its zero between probes that do not show it
//! (a dip that crosses and recrosses within half a step), and the locator refines where a
//! dip is plausible ([`EventLocator::solve_until`], [`Direction::may_hide_crossing`]). For
//! each event in index order, the first sub-interval whose end values cross in the event's
//! direction is the bracket; an event whose bracket starts at or after an earlier event's
//! root is skipped; the others are located by [`root::illinois`] to `t_tol` ([`Probe::Search`] evaluations) and the
//! earliest root wins. A root is returned on the far side of its crossing.
//!
//! Restart after a latch: the caller `reset`s the stepper at the event and calls
//! [`EventLocator::restart`] with the new state (the values there become the start of the next
//! search) before calling `solve_until` again. Calling `solve_until` again *without* a reset
//! continues the search from the last root inside the same step.

use super::{root, OdeError, OdeSystem, Stepper};
use std::ops::ControlFlow;

/// Which sign changes of an event function count as an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// From negative to non-negative.
    Rising,
    /// From positive to non-positive.
    Falling,
    /// Either of the above.
    Either,
    /// As [`Direction::Falling`], and also from exactly zero to negative: a function that
    /// starts on its zero (a run that starts on a boundary) and leaves it to the far side.
    FallingOrLeavingZero,
}

impl Direction {
    /// True when an event function going from `g0` to `g1` crosses in this direction.
    pub fn crossed(self, g0: f64, g1: f64) -> bool {
        let rising = g0 < 0.0 && g1 >= 0.0;
        let falling = g0 > 0.0 && g1 <= 0.0;
        match self {
            Direction::Rising => rising,
            Direction::Falling => falling,
            Direction::Either => rising || falling,
            Direction::FallingOrLeavingZero => falling || (g0 == 0.0 && g1 < 0.0),
        }
    }

    /// True when a function with values `g0`, `g1` at two neighbouring probe points, both on
    /// the side it leaves when it crosses in this direction, changes between them by more
    /// than its distance to zero at the nearer one: a dip through zero and back next to that
    /// point is then as large as the change itself. The locator probes near such a pair when
    /// the nearer point is also where the function turned back from zero (a sampled minimum
    /// of |g|, see [`EventLocator::solve_until`]).
    pub fn may_hide_crossing(self, g0: f64, g1: f64) -> bool {
        self.all_on_leaving_side(&[g0, g1]) && g0.abs().min(g1.abs()) < (g1 - g0).abs()
    }

    /// True when every value of `g` is strictly on the side a function leaves when it crosses
    /// in this direction (above zero for `Falling`, below for `Rising`, either for `Either`,
    /// the same side throughout).
    fn all_on_leaving_side(self, g: &[f64]) -> bool {
        let above = g.iter().all(|&v| v > 0.0);
        let below = g.iter().all(|&v| v < 0.0);
        match self {
            Direction::Rising => below,
            Direction::Falling | Direction::FallingOrLeavingZero => above,
            Direction::Either => above || below,
        }
    }

    /// Where a smooth function with values `g` at three consecutive probe times `t`, all on
    /// the side it leaves when it crosses in this direction, may dip through zero and back
    /// between the outer two: the vertex of the parabola through `|g|` when it lies between
    /// them below zero. A grazing touch that no probe catches and across which no pair of
    /// probes changes by more than its distance to zero (so [`Self::may_hide_crossing`]
    /// says nothing) shows this way: |β| passing its thruster threshold by 2×10⁻⁵ rad for
    /// 10 s, inside a 32 s step whose probes read 2.9×10⁻⁵, 3.4×10⁻⁵ and 4.6×10⁻⁴ rad.
    pub fn may_graze(self, t: [f64; 3], g: [f64; 3]) -> Option<f64> {
        if !self.all_on_leaving_side(&g) {
            return None;
        }
        root::parabola_vertex(t, g.map(f64::abs))
            .filter(|&(tv, gv)| gv < 0.0 && tv > t[0] && tv < t[2])
            .map(|(tv, _)| tv)
    }
}

/// Why [`solve_until`] returned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StopReason {
    /// The stepper reached `t_stop` (exactly) without an event.
    TstopReached,
    /// Event function `index` crossed zero. `t` is within `t_tol` AFTER the crossing (the
    /// event function already has its post-crossing sign, or is zero, at `t`) and lies in the
    /// stepper's last step, so `interpolate(t)` gives the state there.
    RootFound {
        /// Index of the event function.
        index: usize,
        /// Located event time (s).
        t: f64,
    },
    /// The handler's [`EventHandler::before_step`] asked to stop; the stepper is where the
    /// previous call left it (the end of its last step, or the last root).
    Interrupted,
}

/// Where the locator evaluates the event functions, so that a handler can keep what it needs
/// of an evaluation (the outputs at the step's midpoint, say) without evaluating again.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Probe {
    /// The point a search starts from: the stepper's start, the end of a step without events,
    /// a root the search continues from, or a point given to [`EventLocator::restart`].
    Start,
    /// The midpoint of the searched part of the step (interpolated).
    StepMid,
    /// The end of the step (the stepper's own state).
    StepEnd,
    /// An iterate of the root finder (interpolated).
    Search,
    /// A point inside the step added to the midpoint: the one the handler asked for
    /// ([`EventHandler::interior_probe`]) or one of the locator's refinements
    /// ([`Direction::may_hide_crossing`]); interpolated.
    Interior,
}

/// The part of an accepted step the per-step hook is told about.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSpan {
    /// Start of the searched part [s]: the step's start, or the root the search continued
    /// from.
    pub t_start: f64,
    /// End of the step [s].
    pub t_end: f64,
    /// The earliest located root in the span, or `t_end` when there is none [s].
    pub t_upto: f64,
    /// Whether an event was located in the span (at `t_upto`).
    pub event: bool,
}

/// What [`EventLocator::solve_until`] needs from its caller.
pub trait EventHandler<S: OdeSystem + ?Sized> {
    /// The direction of each event function (its length is the number of events).
    fn directions(&self) -> &[Direction];
    /// Writes every event function at (`t`, `y`) into `g`; `at` says which point this is.
    fn values(&mut self, sys: &mut S, at: Probe, t: f64, y: &[f64], g: &mut [f64]);
    /// Called before each step attempt; `Break` ends the search with
    /// [`StopReason::Interrupted`]. The default never stops.
    fn before_step(&mut self) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
    /// Called after the midpoint and end probes of each searched span `[t_lo, t_hi]`, before
    /// its crossings are looked for: a time strictly inside the span where the handler's own
    /// search found an event function past its zero although the probes do not show it (a
    /// dip that crosses and recrosses between two probes), or `None`. The locator evaluates
    /// the event functions there as one more probe point. `stepper.interpolate` is valid on
    /// the span. The default asks for none.
    fn interior_probe<St: Stepper<S> + ?Sized>(
        &mut self,
        sys: &mut S,
        stepper: &St,
        t_lo: f64,
        t_hi: f64,
    ) -> Option<f64> {
        let _ = (sys, stepper, t_lo, t_hi);
        None
    }
    /// Called after the search of each accepted step (or of the rest of one), before an event
    /// in it is returned; `stepper.interpolate` is valid on the span. The default does nothing.
    fn after_step<St: Stepper<S> + ?Sized>(&mut self, sys: &mut S, stepper: &St, span: StepSpan) {
        let _ = (sys, stepper, span);
    }
}

/// Preallocated scratch for [`EventLocator::solve_until`]; construct once per (dimension,
/// number of events). No call allocates.
///
/// It also remembers the last root it returned, so that calling `solve_until` again WITHOUT
/// resetting the stepper continues the search from that root inside the same step (further
/// events in the step are then found in order). Normally the caller interpolates at the root,
/// `reset`s the stepper there, calls [`EventLocator::restart`] and `solve_until` again.
#[derive(Clone, Debug)]
pub struct EventLocator {
    n_events: usize,
    /// Event values at the start of the search (`start_t`, or the stepper's step start).
    g_start: Vec<f64>,
    g_mid: Vec<f64>,
    g_end: Vec<f64>,
    /// Values at the added interior points ([`Probe::Interior`]), [`MAX_ADDED`] slots.
    g_added: Vec<f64>,
    /// Slots of `g_added` in use in the current span.
    n_added: usize,
    /// Per event function: whether |g| fell over the last sub-interval of the previous
    /// searched span (so that its end, the next span's start, may be where g turned back from
    /// zero); false after a restart.
    approach: Vec<bool>,
    g_tmp: Vec<f64>,
    y_tmp: Vec<f64>,
    /// Time at which `g_start` was set by `restart`, until the next search uses it.
    start_t: Option<f64>,
    /// (t_prev, t, t_root) of the last returned root.
    resume: Option<(f64, f64, f64)>,
}

impl EventLocator {
    /// Allocates scratch for a state of length `dim` and `n_events` event functions.
    pub fn new(dim: usize, n_events: usize) -> Self {
        EventLocator {
            n_events,
            g_start: vec![0.0; n_events],
            g_mid: vec![0.0; n_events],
            g_end: vec![0.0; n_events],
            g_added: vec![0.0; MAX_ADDED * n_events],
            n_added: 0,
            approach: vec![false; n_events],
            g_tmp: vec![0.0; n_events],
            y_tmp: vec![0.0; dim],
            start_t: None,
            resume: None,
        }
    }

    /// Number of event functions this locator was built for.
    pub fn n_events(&self) -> usize {
        self.n_events
    }

    /// The event values at the point the next search starts from (after [`Self::restart`]:
    /// those at its point).
    pub fn start_values(&self) -> &[f64] {
        &self.g_start
    }

    /// Evaluates the event functions at (`t`, `y`) ([`Probe::Start`]) as the start of the next
    /// search. Call it after every change at `t` of the state or of what the event functions
    /// depend on (a latch), and after `reset`ting the stepper at `t`; the next `solve_until`
    /// then uses these values instead of evaluating the stepper's start again.
    pub fn restart<S, H>(&mut self, sys: &mut S, handler: &mut H, t: f64, y: &[f64])
    where
        S: OdeSystem + ?Sized,
        H: EventHandler<S> + ?Sized,
    {
        handler.values(sys, Probe::Start, t, y, &mut self.g_start);
        self.approach.fill(false);
        self.start_t = Some(t);
    }

    /// Integrates from the stepper's current state until `t_stop`, the first root of any event
    /// function (crossing in its direction), or a stop asked for by the handler. Roots are
    /// located on the dense output to `t_tol` seconds (see the module documentation).
    ///
    /// * Crossings are detected by sign changes between the probe points of each accepted
    ///   step (a zero at the starting point counts only for
    ///   [`Direction::FallingOrLeavingZero`]). Two crossings of the same function between
    ///   two probe points cancel; the locator adds points where that is plausible (the
    ///   handler's [`EventHandler::interior_probe`], and at a sampled minimum of |g| next to
    ///   which g changes by more than its distance to zero, the vertex of the parabola
    ///   through it and its neighbours, up to [`MAX_ADDED`] points per step), but a dip
    ///   narrower than the probe spacing elsewhere is still missed, so keep `h_max` below the
    ///   shortest expected sign interval. If several functions cross in one step, the
    ///   earliest root is returned.
    /// * The stepper is left at the end of the step containing the root, so
    ///   `interpolate(t_root)` is valid.
    ///
    /// # Panics
    /// If `handler.directions().len()` differs from [`Self::n_events`].
    pub fn solve_until<S, St, H>(
        &mut self,
        stepper: &mut St,
        sys: &mut S,
        t_stop: f64,
        t_tol: f64,
        handler: &mut H,
    ) -> Result<StopReason, OdeError>
    where
        S: OdeSystem + ?Sized,
        St: Stepper<S> + ?Sized,
        H: EventHandler<S> + ?Sized,
    {
        assert_eq!(
            handler.directions().len(),
            self.n_events,
            "one direction per event"
        );
        if let Some(found) = self.continue_step(stepper, sys, t_tol, handler) {
            return Ok(found);
        }
        loop {
            if stepper.t() >= t_stop {
                return Ok(StopReason::TstopReached);
            }
            if handler.before_step().is_break() {
                return Ok(StopReason::Interrupted);
            }
            stepper.step(sys, t_stop)?;
            if !stepper.y().iter().all(|v| v.is_finite()) {
                return Err(OdeError::NonFinite {
                    t: stepper.t_prev(),
                });
            }
            let (t_lo, t_hi) = (stepper.t_prev(), stepper.t());
            if let Some(found) = self.search(stepper, sys, t_tol, handler, t_lo) {
                return Ok(found);
            }
            handler.values(sys, Probe::Start, t_hi, stepper.y(), &mut self.g_start);
        }
    }

    /// The start of a `solve_until` call: the values where the search starts (unless
    /// `restart` gave them), and the search of the rest of the current step when the call
    /// continues from the last root without a reset.
    fn continue_step<S, St, H>(
        &mut self,
        stepper: &St,
        sys: &mut S,
        t_tol: f64,
        handler: &mut H,
    ) -> Option<StopReason>
    where
        S: OdeSystem + ?Sized,
        St: Stepper<S> + ?Sized,
        H: EventHandler<S> + ?Sized,
    {
        let from = match self.resume.take() {
            Some((tp, t, tr)) if tp == stepper.t_prev() && t == stepper.t() && tr < t => Some(tr),
            _ => None,
        };
        let t0 = from.unwrap_or(stepper.t());
        if self.start_t.take() != Some(t0) {
            let y0: &[f64] = match from {
                Some(tr) => {
                    stepper.interpolate(tr, &mut self.y_tmp);
                    &self.y_tmp
                }
                None => stepper.y(),
            };
            handler.values(sys, Probe::Start, t0, y0, &mut self.g_start);
        }
        let t_lo = from?;
        let found = self.search(stepper, sys, t_tol, handler, t_lo);
        if found.is_none() {
            handler.values(
                sys,
                Probe::Start,
                stepper.t(),
                stepper.y(),
                &mut self.g_start,
            );
        }
        found
    }

    /// Searches `[t_lo, stepper.t()]` (inside the stepper's last step; `g_start` holds the
    /// values at `t_lo`), calls the per-step hook, and returns the earliest root.
    fn search<S, St, H>(
        &mut self,
        stepper: &St,
        sys: &mut S,
        t_tol: f64,
        handler: &mut H,
        t_lo: f64,
    ) -> Option<StopReason>
    where
        S: OdeSystem + ?Sized,
        St: Stepper<S> + ?Sized,
        H: EventHandler<S> + ?Sized,
    {
        let t_hi = stepper.t();
        let t_mid = 0.5 * (t_lo + t_hi);
        // The midpoint first: a system that caches its last evaluations then still holds the
        // step end (which the stepper itself evaluated) afterwards.
        stepper.interpolate(t_mid, &mut self.y_tmp);
        handler.values(sys, Probe::StepMid, t_mid, &self.y_tmp, &mut self.g_mid);
        handler.values(sys, Probe::StepEnd, t_hi, stepper.y(), &mut self.g_end);
        self.n_added = 0;
        let mut probes = Probes::new(&[(t_lo, Slot::Start), (t_mid, Slot::Mid), (t_hi, Slot::End)]);
        let interior = handler
            .interior_probe(sys, stepper, t_lo, t_hi)
            .filter(|&tx| tx > t_lo && tx < t_hi && tx != t_mid);
        if let Some(tx) = interior {
            let at = if tx < t_mid { 1 } else { 2 };
            self.probe_added(stepper, sys, handler, &mut probes, at, tx);
        }
        // Most steps: no added probe and no function crossing or near one, so there is
        // nothing to refine or to search (the same answer the two would give, found cheaply).
        let quiet = probes.len == 3 && self.quiet_span(handler.directions());
        let first = if quiet {
            None
        } else {
            self.refine(stepper, sys, t_tol, handler, &mut probes);
            self.earliest_root(stepper, sys, t_tol, handler, &probes)
        };
        let pts = probes.points();
        let (s0, s1) = (pts[pts.len() - 2].1, pts[pts.len() - 1].1);
        for k in 0..self.n_events {
            self.approach[k] = self.values_at(s1)[k].abs() < self.values_at(s0)[k].abs();
        }
        let span = StepSpan {
            t_start: t_lo,
            t_end: t_hi,
            t_upto: first.map_or(t_hi, |(_, t)| t),
            event: first.is_some(),
        };
        handler.after_step(sys, stepper, span);
        let (index, t) = first?;
        self.resume = Some((stepper.t_prev(), t_hi, t));
        Some(StopReason::RootFound { index, t })
    }

    /// Evaluates the event functions at `t` (interpolated) into the next free added slot and
    /// inserts the point at position `at` of `probes`.
    fn probe_added<S, St, H>(
        &mut self,
        stepper: &St,
        sys: &mut S,
        handler: &mut H,
        probes: &mut Probes,
        at: usize,
        t: f64,
    ) where
        S: OdeSystem + ?Sized,
        St: Stepper<S> + ?Sized,
        H: EventHandler<S> + ?Sized,
    {
        let i = self.n_added;
        self.n_added += 1;
        let n = self.n_events;
        stepper.interpolate(t, &mut self.y_tmp);
        let g = &mut self.g_added[i * n..(i + 1) * n];
        handler.values(sys, Probe::Interior, t, &self.y_tmp, g);
        probes.insert(at, (t, Slot::Added(i)));
    }

    /// Adds probe points where some event function may cross and come back unseen, earliest
    /// first: at a sampled minimum of |g_k| (a probe point whose neighbours are farther from
    /// zero; the span's start when g_k was approaching zero at the end of the previous span,
    /// `approach`; the span's end always) next to which g_k changes by more than its distance
    /// to zero ([`Direction::may_hide_crossing`]), the next probe goes to the vertex of the
    /// parabola through that point and its neighbours (where a smooth dip has its bottom),
    /// or to the midpoint towards the nearer neighbour at the span's ends. Stops when no point
    /// is suspect before the first sub-interval that shows a crossing, or [`MAX_ADDED`]
    /// points are in use. No probe closer than `t_tol` to an existing one.
    fn refine<S, St, H>(
        &mut self,
        stepper: &St,
        sys: &mut S,
        t_tol: f64,
        handler: &mut H,
        probes: &mut Probes,
    ) where
        S: OdeSystem + ?Sized,
        St: Stepper<S> + ?Sized,
        H: EventHandler<S> + ?Sized,
    {
        while self.n_added < MAX_ADDED {
            let Some(t) = self.next_refinement(handler.directions(), probes, t_tol) else {
                return;
            };
            let at = probes
                .points()
                .iter()
                .position(|p| p.0 > t)
                .unwrap_or(probes.len);
            self.probe_added(stepper, sys, handler, probes, at, t);
        }
    }

    /// True when no event function crosses between the span's start, midpoint and end, and
    /// none changes between two of them by more than its distance to zero
    /// ([`Direction::may_hide_crossing`]): then [`Self::refine`] adds no point and
    /// [`Self::earliest_root`] finds none.
    fn quiet_span(&self, dirs: &[Direction]) -> bool {
        let (gs, gm, ge) = (&self.g_start, &self.g_mid, &self.g_end);
        (0..self.n_events).all(|k| quiet(dirs[k], [gs[k], gm[k], ge[k]]))
    }

    /// The earliest refinement point of [`Self::refine`], if any.
    fn next_refinement(&self, dirs: &[Direction], probes: &Probes, t_tol: f64) -> Option<f64> {
        let pts = probes.points();
        let last = pts.len() - 1;
        let rows = self.rows(probes);
        let rows = &rows[..=last];
        let mut best: Option<f64> = None;
        let mut g = [0.0; 3 + MAX_ADDED];
        for k in 0..self.n_events {
            for (gj, row) in g.iter_mut().zip(rows) {
                *gj = row[k];
            }
            let candidate = refinement_of(dirs[k], self.approach[k], &g[..=last], pts, t_tol);
            if let Some(t) = candidate.filter(|t| best.is_none_or(|b| *t < b)) {
                best = Some(t);
            }
        }
        // Nothing after the end of the first sub-interval that shows a crossing matters.
        let horizon = || {
            (0..last)
                .find(|&w| (0..self.n_events).any(|k| dirs[k].crossed(rows[w][k], rows[w + 1][k])))
                .map_or(pts[last].0, |w| pts[w + 1].0)
        };
        best.filter(|t| *t < horizon())
    }

    /// The values at every probe point of `probes`, in time order (slots past its length
    /// repeat the last point).
    fn rows(&self, probes: &Probes) -> [&[f64]; 3 + MAX_ADDED] {
        let pts = probes.points();
        std::array::from_fn(|j| self.values_at(pts[j.min(pts.len() - 1)].1))
    }

    /// The values of the probe point `slot`.
    fn values_at(&self, slot: Slot) -> &[f64] {
        let n = self.n_events;
        match slot {
            Slot::Start => &self.g_start,
            Slot::Mid => &self.g_mid,
            Slot::Added(i) => &self.g_added[i * n..(i + 1) * n],
            Slot::End => &self.g_end,
        }
    }

    /// The earliest crossing over the sub-intervals between the probe points `probes`.
    fn earliest_root<S, St, H>(
        &mut self,
        stepper: &St,
        sys: &mut S,
        t_tol: f64,
        handler: &mut H,
        probes: &Probes,
    ) -> Option<(usize, f64)>
    where
        S: OdeSystem + ?Sized,
        St: Stepper<S> + ?Sized,
        H: EventHandler<S> + ?Sized,
    {
        let pts = probes.points();
        // The root searches write these while `rows` reads the probe values.
        let (mut y_tmp, mut g_tmp) = (
            std::mem::take(&mut self.y_tmp),
            std::mem::take(&mut self.g_tmp),
        );
        let rows = self.rows(probes);
        let rows = &rows[..pts.len()];
        let crossed_in = |k: usize, dir: Direction| {
            (0..pts.len() - 1).find(|&w| dir.crossed(rows[w][k], rows[w + 1][k]))
        };
        let mut first: Option<(usize, f64)> = None;
        for k in 0..self.n_events {
            let Some(w) = crossed_in(k, handler.directions()[k]) else {
                continue;
            };
            let ((lo, _), (hi, _)) = (pts[w], pts[w + 1]);
            if first.is_some_and(|(_, tf)| tf <= lo) {
                continue;
            }
            let (g_lo, g_hi) = (rows[w][k], rows[w + 1][k]);
            let dir = handler.directions()[k];
            let mut f = |tau: f64| {
                stepper.interpolate(tau, &mut y_tmp);
                handler.values(sys, Probe::Search, tau, &y_tmp, &mut g_tmp);
                g_tmp[k]
            };
            let (lo, g_lo) = match dir {
                Direction::FallingOrLeavingZero if g_lo == 0.0 => {
                    leaving_side(&mut f, lo, hi, t_tol)
                }
                _ => (lo, g_lo),
            };
            let root = root::illinois(f, lo, g_lo, hi, g_hi, t_tol);
            if first.is_none_or(|(_, tf)| root < tf) {
                first = Some((k, root));
            }
        }
        self.y_tmp = y_tmp;
        self.g_tmp = g_tmp;
        first
    }
}

/// Fraction of its bracket after a zero start at which [`leaving_side`] looks.
const LEAVING_PROBE: f64 = 1e-3;

/// For a [`Direction::FallingOrLeavingZero`] function exactly on its zero at `lo` and at or
/// below it at `hi`: the bracket's start, or, when the function first leaves its zero to the
/// positive side (a reel released at the drum stop moves in, then comes back out to the
/// tether's end), a point just after it (at [`LEAVING_PROBE`] of the bracket, at least
/// `t_tol`) with its positive value, so that the root is where it crosses back rather than
/// the start again (which would restart the run at the same instant, and again).
fn leaving_side(f: &mut impl FnMut(f64) -> f64, lo: f64, hi: f64, t_tol: f64) -> (f64, f64) {
    let near = lo + (LEAVING_PROBE * (hi - lo)).max(t_tol).min(0.5 * (hi - lo));
    let g_near = f(near);
    if g_near > 0.0 {
        (near, g_near)
    } else {
        (lo, 0.0)
    }
}

/// One function's part of [`EventLocator::quiet_span`]: with values `g` at a span's start,
/// midpoint and end it neither crosses in direction `d` nor may hide a crossing.
fn quiet(d: Direction, [a, b, c]: [f64; 3]) -> bool {
    // Whatever the direction: one strict sign throughout and changes no larger than the
    // distance to zero (what nearly every function shows in nearly every step).
    let far = a * b > 0.0
        && b * c > 0.0
        && a.abs().min(b.abs()) >= (b - a).abs()
        && b.abs().min(c.abs()) >= (c - b).abs();
    far || !(d.crossed(a, b)
        || d.crossed(b, c)
        || d.may_hide_crossing(a, b)
        || d.may_hide_crossing(b, c)
        || d.may_graze([0.0, 0.5, 1.0], [a, b, c]).is_some())
}

/// The earliest refinement point of one event function with values `g` at the probe times
/// `pts` (see [`EventLocator::refine`]); `approach`: it was approaching zero at the span's
/// start.
fn refinement_of(
    dir: Direction,
    approach: bool,
    g: &[f64],
    pts: &[(f64, Slot)],
    t_tol: f64,
) -> Option<f64> {
    let last = g.len() - 1;
    let clear = |t: f64| pts.iter().all(|p| (p.0 - t).abs() > t_tol);
    // A grazing touch between three consecutive points: its vertex.
    let mut best: Option<f64> = None;
    for j in 1..last {
        let (t3, g3) = (
            [pts[j - 1].0, pts[j].0, pts[j + 1].0],
            [g[j - 1], g[j], g[j + 1]],
        );
        if let Some(t) = dir.may_graze(t3, g3).filter(|&t| clear(t)) {
            if best.is_none_or(|b| t < b) {
                best = Some(t);
            }
        }
    }
    // Most functions change by less than their distance to zero everywhere: nothing to do.
    let mut hides = [false; 2 + MAX_ADDED];
    for j in 0..last {
        hides[j] = dir.may_hide_crossing(g[j], g[j + 1]);
    }
    if !hides[..last].contains(&true) {
        return best;
    }
    for i in 0..=last {
        let before = if i == 0 {
            approach
        } else {
            g[i - 1].abs() > g[i].abs()
        };
        let after = i == last || g[i + 1].abs() > g[i].abs();
        let suspect = (i > 0 && hides[i - 1]) || (i < last && hides[i]);
        if !(before && after && suspect) {
            continue;
        }
        let t = if i > 0 && i < last {
            let (t0, t1, t2) = (pts[i - 1].0, pts[i].0, pts[i + 1].0);
            root::parabola_vertex([t0, t1, t2], [g[i - 1], g[i], g[i + 1]].map(f64::abs))
                .map(|(v, _)| v)
                .filter(|v| *v > t0 && *v < t2)
                .unwrap_or(
                    0.5 * (t1
                        + if g[i - 1].abs() < g[i + 1].abs() {
                            t0
                        } else {
                            t2
                        }),
                )
        } else if i == 0 {
            0.5 * (pts[0].0 + pts[1].0)
        } else {
            0.5 * (pts[last - 1].0 + pts[last].0)
        };
        if clear(t) && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    }
    best
}

/// Interior points the locator may add to a span besides its midpoint: the handler's
/// ([`EventHandler::interior_probe`]) and the refinements ([`EventLocator::refine`]).
pub const MAX_ADDED: usize = 5;

/// Which buffer of the locator holds a probe point's event values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slot {
    Start,
    Mid,
    Added(usize),
    End,
}

/// The probe points of one searched span in time order (start, midpoint, end and up to
/// [`MAX_ADDED`] added points).
struct Probes {
    pts: [(f64, Slot); 3 + MAX_ADDED],
    len: usize,
}

impl Probes {
    fn new(points: &[(f64, Slot)]) -> Self {
        let mut pts = [(0.0, Slot::Start); 3 + MAX_ADDED];
        pts[..points.len()].copy_from_slice(points);
        Probes {
            pts,
            len: points.len(),
        }
    }

    fn points(&self) -> &[(f64, Slot)] {
        &self.pts[..self.len]
    }

    /// Inserts `p` at position `at` (the caller keeps the times in order).
    fn insert(&mut self, at: usize, p: (f64, Slot)) {
        self.pts.copy_within(at..self.len, at + 1);
        self.pts[at] = p;
        self.len += 1;
    }
}

/// An [`EventHandler`] from a closure `events(sys, t, y, g)` and a slice of directions.
struct FnHandler<'d, G> {
    directions: &'d [Direction],
    events: G,
}

impl<S, G> EventHandler<S> for FnHandler<'_, G>
where
    S: OdeSystem + ?Sized,
    G: FnMut(&mut S, f64, &[f64], &mut [f64]),
{
    fn directions(&self) -> &[Direction] {
        self.directions
    }
    fn values(&mut self, sys: &mut S, _at: Probe, t: f64, y: &[f64], g: &mut [f64]) {
        (self.events)(sys, t, y, g);
    }
}

/// [`EventLocator::solve_until`] with the event functions as a closure: `events(sys, t, y, g)`
/// writes all event functions `g_k(t, y)` into `g` (`g.len() == directions.len() ==
/// locator.n_events()`).
///
/// # Panics
/// If `directions.len()` differs from `locator.n_events()`.
pub fn solve_until<S, St, G>(
    stepper: &mut St,
    sys: &mut S,
    t_stop: f64,
    directions: &[Direction],
    t_tol: f64,
    events: G,
    locator: &mut EventLocator,
) -> Result<StopReason, OdeError>
where
    S: OdeSystem + ?Sized,
    St: Stepper<S> + ?Sized,
    G: FnMut(&mut S, f64, &[f64], &mut [f64]),
{
    let mut handler = FnHandler { directions, events };
    locator.solve_until(stepper, sys, t_stop, t_tol, &mut handler)
}

#[cfg(test)]
mod tests {
    use super::super::test_problems::{FreeFall, HarmonicOscillator};
    use super::super::{Dop853, Dopri5, ExpRk43, StepperOptions};
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn directions_count_the_documented_sign_changes() {
        use Direction::*;
        // (g0, g1) -> [Rising, Falling, Either, FallingOrLeavingZero]
        let table = [
            ((-1.0, 1.0), [true, false, true, false]),
            ((-1.0, 0.0), [true, false, true, false]),
            ((1.0, -1.0), [false, true, true, true]),
            ((1.0, 0.0), [false, true, true, true]),
            ((0.0, -1.0), [false, false, false, true]),
            ((0.0, 1.0), [false, false, false, false]),
            ((1.0, 2.0), [false, false, false, false]),
            ((f64::NAN, -1.0), [false, false, false, false]),
        ];
        for ((g0, g1), want) in table {
            let got = [Rising, Falling, Either, FallingOrLeavingZero].map(|d| d.crossed(g0, g1));
            assert_eq!(got, want, "g0 = {g0}, g1 = {g1}");
        }
    }

    #[test]
    fn leaving_zero_is_an_event_at_the_start_only_for_its_direction() {
        // v = -sin t starts on its zero and falls; it next falls through zero at t = 2π
        // (exact). FallingOrLeavingZero reports the start, Falling the crossing at 2π.
        for (dir, expected) in [
            (Direction::FallingOrLeavingZero, 0.0),
            (Direction::Falling, 2.0 * PI),
        ] {
            let mut sys = HarmonicOscillator::new(1.0);
            let mut st = Dop853::new(2, StepperOptions::with_tol(1e-10, 1e-10));
            let y0 = sys.y0();
            st.reset(&mut sys, 0.0, &y0);
            let mut loc = EventLocator::new(2, 1);
            let ev = |_: &mut HarmonicOscillator, _: f64, y: &[f64], g: &mut [f64]| g[0] = y[1];
            let r = solve_until(&mut st, &mut sys, 10.0, &[dir], 1e-12, ev, &mut loc).unwrap();
            let StopReason::RootFound { index: 0, t } = r else {
                panic!("{dir:?}: {r:?}")
            };
            assert!((t - expected).abs() < 1e-8, "{dir:?}: {t}");
        }
    }

    #[test]
    fn a_function_that_leaves_its_zero_upwards_first_is_found_where_it_falls_back() {
        // exprk43 integrates the oscillator exactly, so one step may span 8 s. g = sin t starts
        // on its zero, rises, and falls through zero at t = π; the step's first bracket
        // [0, 4] (probes at 0, 4, 8: sin 4 < 0) shows only 0 → negative. The event is at π,
        // not at the start (a reel released at the drum stop moves in before it comes back
        // out: reporting the start restarted the run at the same instant, again and again).
        // g = −sin t, which leaves its zero downwards at once, is still reported at the start
        // (with a 2 s step, whose midpoint sees it below zero).
        for (sign, h, expected) in [(1.0, 8.0, PI), (-1.0, 2.0, 0.0)] {
            let mut sys = HarmonicOscillator::new(1.0);
            let mut opts = StepperOptions::with_tol(1e-10, 1e-10);
            opts.h_init = Some(h);
            let mut st = ExpRk43::new(2, opts);
            let y0 = sys.y0();
            st.reset(&mut sys, 0.0, &y0);
            let mut loc = EventLocator::new(2, 1);
            let ev =
                |_: &mut HarmonicOscillator, _: f64, y: &[f64], g: &mut [f64]| g[0] = -sign * y[1];
            let dir = [Direction::FallingOrLeavingZero];
            let r = solve_until(&mut st, &mut sys, 20.0, &dir, 1e-12, ev, &mut loc).unwrap();
            let StopReason::RootFound { index: 0, t } = r else {
                panic!("sign {sign}: {r:?}")
            };
            assert!((t - expected).abs() < 1e-8, "sign {sign}: {t}");
            let step = Stepper::<HarmonicOscillator>::t(&st);
            assert_eq!(
                step, h,
                "sign {sign}: the first step was not the one asked for"
            );
        }
    }

    /// A handler that records every probe and every span, and can stop after some steps.
    struct Recorder {
        directions: Vec<Direction>,
        probes: Vec<(Probe, f64)>,
        spans: Vec<StepSpan>,
        stop_after_steps: usize,
    }

    impl Recorder {
        fn new(directions: Vec<Direction>) -> Self {
            Recorder {
                directions,
                probes: Vec::new(),
                spans: Vec::new(),
                stop_after_steps: usize::MAX,
            }
        }
    }

    impl EventHandler<HarmonicOscillator> for Recorder {
        fn directions(&self) -> &[Direction] {
            &self.directions
        }
        fn values(
            &mut self,
            _: &mut HarmonicOscillator,
            at: Probe,
            t: f64,
            y: &[f64],
            g: &mut [f64],
        ) {
            self.probes.push((at, t));
            g[0] = y[0];
        }
        fn before_step(&mut self) -> ControlFlow<()> {
            if self.spans.len() >= self.stop_after_steps {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        }
        fn after_step<St: Stepper<HarmonicOscillator> + ?Sized>(
            &mut self,
            _: &mut HarmonicOscillator,
            stepper: &St,
            span: StepSpan,
        ) {
            assert_eq!(span.t_end, stepper.t());
            self.spans.push(span);
        }
    }

    /// x = cos t from t = 0 on Dopri5 (tolerance 1e-9), one falling event on x, a recorder.
    fn recorded_oscillator() -> (HarmonicOscillator, Dopri5, EventLocator, Recorder) {
        let mut sys = HarmonicOscillator::new(1.0);
        let mut st = Dopri5::new(2, StepperOptions::with_tol(1e-9, 1e-9));
        let y0 = sys.y0();
        st.reset(&mut sys, 0.0, &y0);
        let loc = EventLocator::new(2, 1);
        (sys, st, loc, Recorder::new(vec![Direction::Falling]))
    }

    /// The hook sees every accepted step once, in order and without gaps, up to the event
    /// (x = cos t falls through 0 at π/2, exact); each step is probed at its start, midpoint
    /// and end, in that order, before any root-finder iterate.
    #[test]
    fn hook_sees_every_step_and_the_probes_come_in_order() {
        let (mut sys, mut st, mut loc, mut h) = recorded_oscillator();
        let r = loc
            .solve_until(&mut st, &mut sys, 10.0, 1e-12, &mut h)
            .unwrap();
        let StopReason::RootFound { index: 0, t } = r else {
            panic!("{r:?}")
        };
        assert!((t - PI / 2.0).abs() < 1e-9, "{t}");
        let steps = Stepper::<HarmonicOscillator>::stats(&st).steps as usize;
        assert_eq!(h.spans.len(), steps);
        assert_eq!(h.spans[0].t_start, 0.0);
        for w in h.spans.windows(2) {
            assert_eq!(w[0].t_end, w[1].t_start);
            assert!(!w[0].event && w[0].t_upto == w[0].t_end);
        }
        let last = h.spans[steps - 1];
        assert!(last.event && last.t_upto == t && last.t_start < t && t <= last.t_end);
        // Per step: Start (the first from the stepper's start, later the previous step end),
        // StepMid, StepEnd; Search iterates only in the last step.
        let mut k = 0;
        for (i, span) in h.spans.iter().enumerate() {
            let mid = 0.5 * (span.t_start + span.t_end);
            assert_eq!(h.probes[k], (Probe::Start, span.t_start), "step {i}");
            assert_eq!(h.probes[k + 1], (Probe::StepMid, mid), "step {i}");
            assert_eq!(h.probes[k + 2], (Probe::StepEnd, span.t_end), "step {i}");
            k += 3;
            if i + 1 < steps {
                continue;
            }
            // Refinement probes may come before the root finder's iterates.
            let rest = &h.probes[k..];
            assert!(rest
                .iter()
                .all(|p| matches!(p.0, Probe::Search | Probe::Interior)));
            assert!(h.probes.len() > k, "the root was located by iteration");
        }
    }

    #[test]
    fn before_step_break_interrupts_without_stepping() {
        let (mut sys, mut st, mut loc, mut h) = recorded_oscillator();
        h.stop_after_steps = 3;
        let r = loc
            .solve_until(&mut st, &mut sys, 10.0, 1e-12, &mut h)
            .unwrap();
        assert_eq!(r, StopReason::Interrupted);
        assert_eq!(Stepper::<HarmonicOscillator>::stats(&st).steps, 3);
        assert_eq!(h.spans.len(), 3);
        assert_eq!(Stepper::<HarmonicOscillator>::t(&st), h.spans[2].t_end);
    }

    /// A bouncing ball, the driver's pattern of a latch: the event set depends on state the
    /// handler switches at an event (here: whether the ball has bounced), the state jumps at
    /// the event (restart), and a non-terminal event that changes nothing continues without a
    /// reset. Free fall from h0 = 100 m, g = 9.81 m/s²: impact at t₁ = √(2h₀/g) with speed
    /// g t₁, bounce with restitution e = 0.5, apex at t₁ + e t₁, next impact at t₁ + 2 e t₁
    /// (exact; the solution is quadratic, so the dense output is exact too).
    #[test]
    fn restart_after_a_latch_and_continue_after_a_passive_event() {
        struct Ball {
            bounced: bool,
        }
        impl EventHandler<FreeFall> for Ball {
            fn directions(&self) -> &[Direction] {
                &[Direction::Falling, Direction::Falling]
            }
            fn values(&mut self, _: &mut FreeFall, _: Probe, _: f64, y: &[f64], g: &mut [f64]) {
                g[0] = y[0];
                g[1] = if self.bounced { y[1] } else { 1.0 };
            }
        }
        let (e, mut sys) = (0.5, FreeFall::new(9.81, 100.0));
        let t1 = sys.impact_time();
        // First steps of 20 s (the solution is quadratic, so they are accepted): the step
        // after the bounce holds both the apex and the next impact.
        let mut opts = StepperOptions::with_tol(1e-10, 1e-10);
        opts.h_init = Some(20.0);
        let mut st = Dop853::new(2, opts);
        let y0 = sys.y0();
        st.reset(&mut sys, 0.0, &y0);
        let mut loc = EventLocator::new(2, 2);
        let mut ball = Ball { bounced: false };
        let solve = |loc: &mut EventLocator,
                     st: &mut Dop853,
                     sys: &mut FreeFall,
                     ball: &mut Ball| {
            match loc.solve_until(st, sys, 100.0, 1e-12, ball).unwrap() {
                StopReason::RootFound { index, t } => (index, t),
                other => panic!("{other:?}"),
            }
        };
        let (k, t) = solve(&mut loc, &mut st, &mut sys, &mut ball);
        assert!(k == 0 && (t - t1).abs() < 1e-9, "impact {k} {t} vs {t1}");
        let mut y = [0.0; 2];
        Stepper::<FreeFall>::interpolate(&st, t, &mut y);
        y = [0.0, -e * y[1]];
        ball.bounced = true;
        st.reset(&mut sys, t, &y);
        loc.restart(&mut sys, &mut ball, t, &y);
        let (k, t_apex) = solve(&mut loc, &mut st, &mut sys, &mut ball);
        let steps_at_apex = Stepper::<FreeFall>::stats(&st).steps;
        assert!(
            k == 1 && (t_apex - (t1 + e * t1)).abs() < 1e-8,
            "apex {k} {t_apex}"
        );
        let (k, t2) = solve(&mut loc, &mut st, &mut sys, &mut ball);
        assert!(
            k == 0 && (t2 - (t1 + 2.0 * e * t1)).abs() < 1e-8,
            "impact {k} {t2}"
        );
        // The next impact was found by continuing in the step of the apex.
        assert_eq!(Stepper::<FreeFall>::stats(&st).steps, steps_at_apex);
    }

    #[test]
    fn a_quiet_span_is_one_the_refinement_and_the_root_search_leave_alone() {
        // The fast path of `search` must give what the slow one would: for every direction and
        // many value triples (exact zeros, tiny and large values, both signs), a triple called
        // quiet has no crossing in either half and no refinement point, whatever `approach`.
        use Direction::*;
        let vals = [
            -3.0, -1.0, -0.4, -1e-300, 0.0, 1e-300, 0.3, 0.9, 1.0, 1.1, 2.5, 7.0,
        ];
        let pts = [(0.0, Slot::Start), (0.5, Slot::Mid), (1.0, Slot::End)];
        let mut quiet_count = 0;
        for d in [Rising, Falling, Either, FallingOrLeavingZero] {
            for &a in &vals {
                for &b in &vals {
                    for &c in &vals {
                        if !quiet(d, [a, b, c]) {
                            continue;
                        }
                        quiet_count += 1;
                        assert!(!d.crossed(a, b) && !d.crossed(b, c), "{d:?} {a} {b} {c}");
                        for approach in [false, true] {
                            let r = refinement_of(d, approach, &[a, b, c], &pts, 1e-9);
                            assert!(r.is_none(), "{d:?} {a} {b} {c}: {r:?}");
                        }
                    }
                }
            }
        }
        // The test sees both sides: some triples are quiet, most of this grid is not.
        assert!(
            quiet_count > 100 && quiet_count < 4 * 12 * 12 * 12 / 2,
            "{quiet_count}"
        );
    }

    #[test]
    fn may_hide_crossing_needs_the_leaving_side_and_a_change_larger_than_the_distance() {
        use Direction::*;
        // (g0, g1) -> [Rising, Falling, Either, FallingOrLeavingZero]
        let table = [
            ((0.5, 2.0), [false, true, true, true]),
            ((2.0, 0.5), [false, true, true, true]),
            ((2.0, 3.0), [false, false, false, false]),
            ((-0.5, -2.0), [true, false, true, false]),
            ((-2.0, -3.0), [false, false, false, false]),
            ((-0.5, 2.0), [false, false, false, false]),
            ((0.0, 2.0), [false, false, false, false]),
        ];
        for ((g0, g1), want) in table {
            let got = [Rising, Falling, Either, FallingOrLeavingZero]
                .map(|d| d.may_hide_crossing(g0, g1));
            assert_eq!(got, want, "({g0}, {g1})");
        }
    }

    #[test]
    fn may_graze_finds_the_vertex_of_a_dip_through_zero_between_three_points() {
        use Direction::*;
        // g = (t - 7)² - 4 touches -4 at t = 7 between probes at 0, 16, 32 that all read
        // positive, and no pair changes by more than its distance to zero on the near side.
        let g = |t: f64| (t - 7.0) * (t - 7.0) / 16.0 - 0.25;
        let t = [0.0, 16.0, 32.0];
        let v = Falling.may_graze(t, t.map(g)).expect("a grazing dip");
        assert!((v - 7.0).abs() < 1e-12, "{v}");
        assert_eq!(Either.may_graze(t, t.map(g)), Some(v));
        assert_eq!(
            Rising.may_graze(t, t.map(g)),
            None,
            "the side it does not leave"
        );
        assert_eq!(Rising.may_graze(t, t.map(|t| -g(t))), Some(v));
        // Staying clear of zero, a vertex outside the points, a sign change, a concave arc.
        assert_eq!(Falling.may_graze(t, t.map(|t| g(t) + 0.3)), None);
        assert_eq!(
            Falling.may_graze([10.0, 16.0, 32.0], [10.0, 16.0, 32.0].map(g)),
            None
        );
        assert_eq!(Falling.may_graze(t, [1.0, -0.1, 2.0]), None);
        assert_eq!(Falling.may_graze(t, [1.0, 2.0, 1.0]), None);
    }

    /// A free fall from 10⁶ m with Dop853 reset to take a first step of 10 s (accepted whole:
    /// the solution is quadratic), and its initial state.
    fn one_long_step() -> (FreeFall, Dop853, [f64; 2]) {
        let mut sys = FreeFall::new(9.81, 1e6);
        let mut opts = StepperOptions::with_tol(1e-10, 1e-10);
        opts.h_init = Some(10.0);
        let mut st = Dop853::new(2, opts);
        let y0 = sys.y0();
        st.reset(&mut sys, 0.0, &y0);
        (sys, st, y0)
    }

    /// g(t) = (t − 3)² − 1/4 over one 10 s step of a free fall (quadratic, so Dop853 takes it
    /// whole): positive at the probes t = 0, 5, 10 (8.75, 3.75, 48.75) but below zero on
    /// (2.5, 3.5). The midpoint is a sampled minimum of |g| and g changes by more than 3.75
    /// next to it, so the locator probes t = 2.5 and finds the first root, exactly there.
    #[test]
    fn a_dip_through_zero_between_the_probes_is_found_next_to_a_sampled_minimum() {
        let (mut sys, mut st, _) = one_long_step();
        let mut loc = EventLocator::new(2, 1);
        let dip = |_: &mut FreeFall, t: f64, _: &[f64], g: &mut [f64]| {
            g[0] = (t - 3.0).powi(2) - 0.25;
        };
        let r = solve_until(
            &mut st,
            &mut sys,
            10.0,
            &[Direction::Falling],
            1e-12,
            dip,
            &mut loc,
        );
        match r.unwrap() {
            StopReason::RootFound { index: 0, t } => assert!((t - 2.5).abs() < 1e-12, "{t}"),
            other => panic!("the dip was missed: {other:?}"),
        }
        assert_eq!(Stepper::<FreeFall>::stats(&st).steps, 1);
    }

    /// The same dip moved off the sampled minimum: g(t) = (t − 7)² − 1/4 is 48.75, 3.75, 8.75
    /// at the probes, the midpoint is again the sampled minimum, and the root at 6.5 is found.
    /// A function moving away from zero (g = t + 1e-3, its start nearest zero but not a
    /// sampled minimum after a restart) adds no probe.
    #[test]
    fn refinement_follows_the_sampled_minimum_and_spares_departures() {
        struct Count {
            interior: u32,
            shift: f64,
        }
        impl EventHandler<FreeFall> for Count {
            fn directions(&self) -> &[Direction] {
                &[Direction::Falling, Direction::Falling]
            }
            fn values(&mut self, _: &mut FreeFall, at: Probe, t: f64, _: &[f64], g: &mut [f64]) {
                self.interior += u32::from(at == Probe::Interior);
                g[0] = (t - self.shift).powi(2) - 0.25;
                g[1] = t + 1e-3;
            }
        }
        for (shift, root) in [(7.0, 6.5), (30.0, f64::NAN)] {
            let (mut sys, mut st, y0) = one_long_step();
            let mut loc = EventLocator::new(2, 2);
            let mut h = Count { interior: 0, shift };
            loc.restart(&mut sys, &mut h, 0.0, &y0);
            let r = loc
                .solve_until(&mut st, &mut sys, 10.0, 1e-12, &mut h)
                .unwrap();
            if root.is_nan() {
                // (t − 30)² − 1/4 falls from 899.75 to 399.75: no sampled minimum inside.
                assert_eq!(r, StopReason::TstopReached);
                assert_eq!(h.interior, 0, "no probe for a departure from zero");
            } else {
                match r {
                    StopReason::RootFound { index: 0, t } => assert!((t - root).abs() < 1e-12),
                    other => panic!("{other:?}"),
                }
            }
        }
    }
}
