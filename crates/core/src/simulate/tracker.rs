//! What a run records between events, as the event locator's [`EventHandler`]: the event
//! functions at each probe point (with the outputs there), and after each accepted step the
//! summary's extremes (step end, interior points, a refined tension dip) and the trajectory
//! samples; before each step the cancellation flag and the wall-clock budget.

use super::events::{event_values, Event};
use super::extremes::Extremes;
use super::trajectory::{RowKind, Trajectory};
use super::{RunOptions, ScaledSystem, WALL_CHECK_STEPS};
use crate::model::{Model, Outputs};
use crate::ode::{root, Direction, EventHandler, Probe, StepSpan, Stepper};
use crate::params::TensionStation;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Why the tracker asked the locator to stop before a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Interrupt {
    /// The cancellation flag was set.
    Cancelled,
    /// The wall-clock limit [s] was used up.
    WallLimit(f64),
}

/// The cancellation flag and the wall-clock budget of one run.
struct Budget {
    cancel: Option<Arc<AtomicBool>>,
    wall_limit_s: Option<f64>,
    wall_start: Instant,
    steps_since_check: u32,
}

impl Budget {
    /// Reads the flag every step and the clock every [`WALL_CHECK_STEPS`] steps.
    fn check(&mut self) -> Option<Interrupt> {
        if self
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            return Some(Interrupt::Cancelled);
        }
        let limit = self.wall_limit_s?;
        self.steps_since_check += 1;
        if self.steps_since_check < WALL_CHECK_STEPS {
            return None;
        }
        self.steps_since_check = 0;
        (self.wall_start.elapsed().as_secs_f64() > limit).then_some(Interrupt::WallLimit(limit))
    }
}

/// Relative width to which the tension-dip search narrows its interval.
const DIP_SEARCH_WIDTH: f64 = 1e-3;

/// How far before a span's start, as a fraction of the span before it, the search for a turn
/// right after the start looks (on the extrapolated dense output): the parabola through the
/// earlier span's start, midpoint and end may have shown it still rising or falling where it
/// had already turned.
const BACK_FRACTION: f64 = 0.25;

/// Points a golden-section search to [`DIP_SEARCH_WIDTH`] evaluates: two, then one per
/// narrowing by 1/φ (15 narrowings reach 1e-3).
const DIP_SEARCH_POINTS: usize = 17;

/// Points per period of the fastest mode at which a span that may hide a whole swing is
/// scanned ([`Tracker::scan`]): the best scanned point is then within a twelfth of a period
/// of the turn, and a sinusoid is unimodal on the sixth of a period either side of it.
const SCAN_POINTS_PER_PERIOD: f64 = 6.0;

/// How many times a span's ringing ([`Tracker::ringing`]) a swing it hides may reach past its
/// lowest value: a residual at the quarter points is a sample of the swing, not its
/// amplitude.
const RINGING_REACH: f64 = 2.0;

/// Relative size [-] (of the span's lowest value, at least 1 N) below which a swing the span
/// may hide is ignored: the accuracy the default method is chosen for (docs/model.md §7), or
/// the solver's `rtol` where that is looser (the solution's own error rings the modes at
/// about that size, and a loosely solved run cannot report its extremes better).
const RINGING_FLOOR: f64 = 1e-4;

/// Most points one scan evaluates (a span of 8 periods of the fastest mode; longer spans are
/// scanned more coarsely).
const SCAN_POINTS_MAX: usize = 48;

/// The tension extremes the dip search locates between probe points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum TensionExtreme {
    /// The lowest control tension (`Extremes::min_tension_n`).
    LowestControl = 0,
    /// The highest tension over both stations (`Extremes::max_tension_n`).
    HighestStation = 1,
}

impl TensionExtreme {
    const BOTH: [Self; 2] = [Self::LowestControl, Self::HighestStation];

    /// What the search minimises [N]: the tension, negated for the highest.
    fn objective(self, model: &Model, out: &Outputs) -> f64 {
        match self {
            Self::LowestControl => model.control_tension(out),
            Self::HighestStation => -model.max_station_tension(out),
        }
    }

    /// The objective of the extreme so far [N].
    fn objective_of_extremes(self, ext: &Extremes) -> f64 {
        match self {
            Self::LowestControl => ext.min_tension_n,
            Self::HighestStation => -ext.max_tension_n,
        }
    }

    /// The objective in the modal tensions `(exit, sat)` [N] of a state
    /// ([`Model::modal_station_tensions`], no evaluation): it follows the modes' ringing,
    /// which is what a long span can hide.
    fn modal_objective(self, model: &Model, (exit, sat): (f64, f64)) -> f64 {
        match self {
            Self::LowestControl => match model.params.events.tension_station {
                TensionStation::Exit => exit,
                TensionStation::Satellite => sat,
            },
            Self::HighestStation => -exit.max(sat),
        }
    }
}

/// The run's event functions and per-step records.
pub(super) struct Tracker<'m> {
    model: &'m Model,
    /// A slack that does not stop the run has been seen (its event function is then off).
    pub(super) slack_seen: bool,
    /// Running extremes.
    pub(super) ext: Extremes,
    /// The trajectory, if asked for.
    pub(super) traj: Option<Trajectory>,
    /// Physical state of the last evaluation through [`EventHandler::values`].
    pub(super) yp: Vec<f64>,
    /// Outputs at the start of the searched span.
    out_start: Outputs,
    /// Outputs at the midpoint of the searched span.
    out_mid: Outputs,
    /// Outputs and physical state at the step end.
    out_end: Outputs,
    /// For each [`TensionExtreme`]: end of the last span its search saw [s], the slope of
    /// its objective there [N/s] (of the parabola through the span's three values) and the
    /// span's width [s].
    last_span: [Option<(f64, f64, f64)>; 2],
    /// The points of the last span's tension-dip search (time, outputs), tracked as extremes
    /// after the span's first event is known (capacity for the longest search: no
    /// allocation).
    dip_points: Vec<(f64, Outputs)>,
    /// Period of the fastest mode [s] ([`Model::fastest_mode_period_s`]): a longer span than
    /// half of it may step over a whole swing of the tensions.
    mode_period_s: f64,
    yp_end: Vec<f64>,
    /// Physical state scratch for the modal tensions at a span's quarter points.
    yp_tmp: Vec<f64>,
    /// Internal state scratch for interpolation.
    y_tmp: Vec<f64>,
    dt_sample: f64,
    next_sample: f64,
    budget: Budget,
    /// Why the last stop was asked for.
    pub(super) interrupt: Option<Interrupt>,
}

impl<'m> Tracker<'m> {
    pub(super) fn new(model: &'m Model, opts: &RunOptions) -> Self {
        let n = model.dim();
        let dt_sample = opts.sample_interval_s.unwrap_or(f64::INFINITY);
        Tracker {
            model,
            slack_seen: false,
            ext: Extremes::default(),
            traj: opts.sample_interval_s.map(|_| Trajectory::new(model.nu)),
            yp: vec![0.0; n],
            out_start: Outputs::default(),
            out_mid: Outputs::default(),
            out_end: Outputs::default(),
            last_span: [None; 2],
            dip_points: Vec::with_capacity(2 * (SCAN_POINTS_MAX + DIP_SEARCH_POINTS)),
            mode_period_s: model.fastest_mode_period_s(),
            yp_end: vec![0.0; n],
            yp_tmp: vec![0.0; n],
            y_tmp: vec![0.0; n],
            dt_sample,
            next_sample: dt_sample,
            budget: Budget {
                cancel: opts.cancel.clone(),
                wall_limit_s: opts.wall_limit_s,
                wall_start: Instant::now(),
                steps_since_check: 0,
            },
            interrupt: None,
        }
    }

    /// A trajectory row at time `t` from the last evaluated physical state and `out`.
    pub(super) fn push_row(&mut self, kind: RowKind, t: f64, out: &Outputs) {
        if let Some(tr) = self.traj.as_mut() {
            tr.push(kind, t, &self.yp, out);
        }
    }

    /// Outputs (in `sys.out`) and physical state (in `self.yp`) at internal state `y`.
    fn evaluate(&mut self, sys: &mut ScaledSystem, t: f64, y: &[f64]) {
        sys.eval_outputs(t, y);
        self.yp.copy_from_slice(&sys.yp);
    }

    /// State-only extremes at ¼, ½ and ¾ of the span and the tensions at its midpoint, for
    /// the points before `t_upto` (the first event, or the span's end).
    fn track_interior<St: Stepper<ScaledSystem<'m>> + ?Sized>(
        &mut self,
        sys: &ScaledSystem,
        stepper: &St,
        span: StepSpan,
    ) {
        let (a, b) = (span.t_start, span.t_end);
        for frac in [0.25, 0.5, 0.75] {
            let ts = a + frac * (b - a);
            if ts >= span.t_upto {
                break;
            }
            stepper.interpolate(ts, &mut self.y_tmp);
            sys.to_physical(&self.y_tmp, &mut self.yp);
            self.ext.track_state(self.model, &self.yp);
            if frac == 0.5 {
                self.ext.track_outputs(self.model, &self.out_mid);
            }
        }
    }

    /// The tension extremes inside the span `[a, b]`, each located by golden-section search on
    /// the dense output ([`Self::search_turn`]) where a new one is plausible: first the lowest
    /// control tension, then the highest station tension. Their points wait in `dip_points`
    /// until the span's first event is known. Returns the time of the lowest tension found
    /// (the slack and the axial switch may cross and recross there), else of the highest
    /// (the breaking load may).
    fn search_tension_dip<St: Stepper<ScaledSystem<'m>> + ?Sized>(
        &mut self,
        sys: &mut ScaledSystem,
        stepper: &St,
        a: f64,
        b: f64,
    ) -> Option<f64> {
        self.dip_points.clear();
        let ringing = self.ringing(sys, stepper, a, b);
        let lowest = self.search_turn(sys, stepper, a, b, TensionExtreme::LowestControl, ringing);
        let highest = self.search_turn(sys, stepper, a, b, TensionExtreme::HighestStation, ringing);
        let inside = |t: &f64| *t > a && *t < b;
        lowest.filter(inside).or(highest.filter(inside))
    }

    /// One extreme `which` inside the span `[a, b]`, to 10⁻³ of the span, so that a turn
    /// between the sample points is not missed. Written for the lowest value (`f` below is
    /// the tension, negated for the highest). Each trigger needs a quadratic estimate of the
    /// turn that comes within the *spread* of the span's three values (largest minus
    /// smallest) of the lowest point so far: a quadratic through three points misses a narrow
    /// or skewed turn by about that much (robustness case 174: a dip to 1.914 N after the axial
    /// switch whose parabola said 2.001 N, against the switch's 2 N; case 1455: a 302.4 N peak
    /// whose parabola said 296.3 N, against an earlier 298.7 N). Both stay rare (a local
    /// extreme near the most extreme so far), so the search costs few evaluations:
    /// - the parabola through `f` at the span's start, midpoint and end has its vertex inside
    ///   the span or within a quarter of it outside (the parabola's vertex is an estimate: a
    ///   load peak 1.7 s before a 13.5 s step's end had its vertex 0.06 s after it), below
    ///   those three values (searched on `[a, b]`);
    /// - `f` is still falling at the span's start and its midpoint is higher, so it turns
    ///   near `a` or in `[a, mid]`, though the parabola of this span alone may put its vertex
    ///   before `a`; searched on `[a − ¼ w, mid]` (w the previous span's width, the part before
    ///   `a` on the extrapolated dense output: the previous span's parabola may have shown `f`
    ///   still falling where it had turned) when the estimate is the vertex of the quadratic
    ///   with the start's value and slope (from the previous span's parabola) through the
    ///   midpoint, or, where the slope is unknown (after a restart or a root), on `[a, mid]`
    ///   when the start itself is the lowest point so far. Points before `a` count as extremes
    ///   but are never handed to the locator (not in its span). A method whose steps the modes
    ///   do not limit (exprk43) steps over the ringing after the axial switch this way (a 13 s
    ///   step from 2.02 N through a 1.67 N dip 2 s in, to 9.6 N) and over the load peaks
    ///   while the brake holds (docs/model.md §4).
    ///
    /// Before both, a span longer than half the fastest mode's period, which may step over a
    /// whole swing of the tension so that its three values show none (robustness case 1606:
    /// a 22 s step across a swing of its 20.4 s fastest mode to 263.3 N, its three values
    /// 255.9, 255.0 and 254.7 N), is scanned ([`Self::scan`]) when the swing the modes'
    /// `ringing` suggests exceeds [`RINGING_FLOOR`] (or `rtol`) and could reach past the best
    /// so far.
    ///
    /// Returns the time of the lowest point found.
    fn search_turn<St: Stepper<ScaledSystem<'m>> + ?Sized>(
        &mut self,
        sys: &mut ScaledSystem,
        stepper: &St,
        a: f64,
        b: f64,
        which: TensionExtreme,
        ringing: Option<[f64; 2]>,
    ) -> Option<f64> {
        let k = which as usize;
        let f = |out: &Outputs| which.objective(self.model, out);
        let (fa, fm, fb) = (f(&self.out_start), f(&self.out_mid), f(&self.out_end));
        let best = which.objective_of_extremes(&self.ext);
        let lowest = fa.min(fm).min(fb);
        let hidden_reach = ringing.map_or(0.0, |r| RINGING_REACH * r[k]);
        let floor = RINGING_FLOOR.max(self.model.params.solver.rtol) * lowest.abs().max(1.0);
        if hidden_reach > floor && lowest - hidden_reach < best {
            // The quadratics below mean nothing across a whole swing: no slope to carry on.
            self.last_span[k] = None;
            return Some(self.scan(sys, stepper, a, b, which));
        }
        let (slope_at_start, back) = match self.last_span[k] {
            Some((t_end, slope, width)) if t_end == a => (Some(slope), BACK_FRACTION * width),
            _ => (None, 0.0),
        };
        self.last_span[k] = Some((b, (fa - 4.0 * fm + 3.0 * fb) / (b - a), b - a));
        let mid = 0.5 * (a + b);
        // A quadratic's extreme through three points misses a narrow or skewed turn by up to
        // about their spread, so it need only come within that of the best so far.
        let spread = fa.max(fm).max(fb) - lowest;
        let may_beat = |estimate: f64| estimate - spread < best;
        // Not convex (or not finite): no interior vertex.
        let vertex_inside =
            root::parabola_vertex([a, mid, b], [fa, fm, fb]).is_some_and(|(vertex, at_vertex)| {
                let margin = 0.25 * (b - a);
                vertex > a - margin
                    && vertex < b + margin
                    && at_vertex < lowest
                    && may_beat(at_vertex)
            });
        if vertex_inside {
            return Some(self.golden_section(
                sys,
                stepper,
                a,
                b,
                DIP_SEARCH_WIDTH * (b - a),
                which,
            ));
        }
        let turn_after_start = fm > fa
            && match slope_at_start {
                Some(slope) if slope < 0.0 => {
                    // f(x) = fa + slope x + c x², through (mid, fm): c > 0.
                    let half = mid - a;
                    let c = (fm - fa - slope * half) / (half * half);
                    may_beat(fa - slope * slope / (4.0 * c))
                }
                Some(_) => false,
                None => fa <= best,
            };
        turn_after_start.then(|| {
            let width = DIP_SEARCH_WIDTH * (b - a);
            self.golden_section(sys, stepper, a - back, mid, width, which)
        })
    }

    /// For a span `[a, b]` longer than half the fastest mode's period: for each
    /// [`TensionExtreme`], how far its objective in the modal tensions (state only, from the
    /// dense output: no evaluation) strays at the span's quarter points from the parabola
    /// through its start, midpoint and end [N]. A trend, however steep, leaves no residual; a
    /// swing the three points cannot see does. `None` for a shorter span, whose three values
    /// resolve a swing.
    fn ringing<St: Stepper<ScaledSystem<'m>> + ?Sized>(
        &mut self,
        sys: &ScaledSystem,
        stepper: &St,
        a: f64,
        b: f64,
    ) -> Option<[f64; 2]> {
        if b - a <= 0.5 * self.mode_period_s {
            return None;
        }
        // At the start, midpoint and end the outputs hold the modal tensions already.
        let modal = |out: &Outputs| (out.tension_exit_modal_n, out.tension_sat_modal_n);
        let (start, mid, end) = (
            modal(&self.out_start),
            modal(&self.out_mid),
            modal(&self.out_end),
        );
        let mut at = |frac: f64| {
            stepper.interpolate(a + frac * (b - a), &mut self.y_tmp);
            sys.to_physical(&self.y_tmp, &mut self.yp_tmp);
            self.model.modal_station_tensions(&self.yp_tmp)
        };
        let tensions = [start, at(0.25), mid, at(0.75), end];
        let v = TensionExtreme::BOTH.map(|w| tensions.map(|t| w.modal_objective(self.model, t)));
        let residual = |[v0, v1, v2, v3, v4]: [f64; 5]| {
            // The parabola through (0, v0), (1/2, v2), (1, v4) at 1/4 and 3/4.
            let quarter = (3.0 * v0 + 6.0 * v2 - v4) / 8.0;
            let three_quarters = (-v0 + 6.0 * v2 + 3.0 * v4) / 8.0;
            (v1 - quarter).abs().max((v3 - three_quarters).abs())
        };
        let r = v.map(residual);
        // Not finite (a blown-up state): no estimate, the locator stops the run anyway.
        r.iter().all(|x| x.is_finite()).then_some(r)
    }

    /// The lowest objective of `which` on `[a, b]`, where the span may hide a whole swing:
    /// the dense output at [`SCAN_POINTS_PER_PERIOD`] points per period of the fastest mode
    /// (at most [`SCAN_POINTS_MAX`]), then a golden-section search about the lowest of those
    /// and the span's ends. Every point goes to `dip_points`. Returns its time.
    fn scan<St: Stepper<ScaledSystem<'m>> + ?Sized>(
        &mut self,
        sys: &mut ScaledSystem,
        stepper: &St,
        a: f64,
        b: f64,
        which: TensionExtreme,
    ) -> f64 {
        let f = |out: &Outputs| which.objective(self.model, out);
        let per_period = (b - a) / self.mode_period_s * SCAN_POINTS_PER_PERIOD;
        let n = (per_period.ceil() as usize).clamp(2, SCAN_POINTS_MAX);
        let dt = (b - a) / n as f64;
        let (f_start, f_end) = (f(&self.out_start), f(&self.out_end));
        let (mut t_best, mut f_best) = if f_start <= f_end {
            (a, f_start)
        } else {
            (b, f_end)
        };
        for j in 1..n {
            let t = a + j as f64 * dt;
            let v = self.objective_at(sys, stepper, t, which);
            if v < f_best {
                (t_best, f_best) = (t, v);
            }
        }
        let (lo, hi) = ((t_best - dt).max(a), (t_best + dt).min(b));
        self.golden_section(sys, stepper, lo, hi, DIP_SEARCH_WIDTH * (b - a), which)
    }

    /// Golden-section search for the lowest objective of `which` on `[lo, hi]` to width
    /// `width`, in at most [`DIP_SEARCH_POINTS`] evaluations; every point it evaluates goes
    /// to `dip_points`. Returns the time of the lowest point.
    fn golden_section<St: Stepper<ScaledSystem<'m>> + ?Sized>(
        &mut self,
        sys: &mut ScaledSystem,
        stepper: &St,
        mut lo: f64,
        mut hi: f64,
        width: f64,
        which: TensionExtreme,
    ) -> f64 {
        const INV_PHI: f64 = 0.618_033_988_749_894_9;
        let mut x1 = hi - INV_PHI * (hi - lo);
        let mut x2 = lo + INV_PHI * (hi - lo);
        let mut f1 = self.objective_at(sys, stepper, x1, which);
        let mut f2 = self.objective_at(sys, stepper, x2, which);
        let mut evaluated = 2;
        let mut best = if f1 < f2 { (x1, f1) } else { (x2, f2) };
        while hi - lo > width && evaluated < DIP_SEARCH_POINTS {
            evaluated += 1;
            if f1 < f2 {
                hi = x2;
                (x2, f2) = (x1, f1);
                x1 = hi - INV_PHI * (hi - lo);
                f1 = self.objective_at(sys, stepper, x1, which);
                if f1 < best.1 {
                    best = (x1, f1);
                }
            } else {
                lo = x1;
                (x1, f1) = (x2, f2);
                x2 = lo + INV_PHI * (hi - lo);
                f2 = self.objective_at(sys, stepper, x2, which);
                if f2 < best.1 {
                    best = (x2, f2);
                }
            }
        }
        best.0
    }

    /// The objective of `which` at time `ts` of the stepper's dense output; the point is kept
    /// in `dip_points`.
    fn objective_at<St: Stepper<ScaledSystem<'m>> + ?Sized>(
        &mut self,
        sys: &mut ScaledSystem,
        stepper: &St,
        ts: f64,
        which: TensionExtreme,
    ) -> f64 {
        stepper.interpolate(ts, &mut self.y_tmp);
        sys.eval_outputs(ts, &self.y_tmp);
        self.dip_points.push((ts, sys.out));
        which.objective(self.model, &sys.out)
    }

    /// Trajectory samples up to `t_upto`.
    fn take_samples<St: Stepper<ScaledSystem<'m>> + ?Sized>(
        &mut self,
        sys: &mut ScaledSystem,
        stepper: &St,
        t_upto: f64,
    ) {
        if self.traj.is_none() {
            return;
        }
        while self.next_sample <= t_upto {
            let ts = self.next_sample;
            let mut y = std::mem::take(&mut self.y_tmp);
            stepper.interpolate(ts, &mut y);
            self.evaluate(sys, ts, &y);
            self.y_tmp = y;
            self.push_row(RowKind::Sample, ts, &sys.out);
            self.next_sample += self.dt_sample;
        }
    }
}

impl<'m> EventHandler<ScaledSystem<'m>> for Tracker<'m> {
    fn directions(&self) -> &[Direction] {
        &Event::DIRECTIONS
    }

    /// The event functions at internal state `y`; also keeps what the per-step hook needs
    /// from the probe points (tension at the start, outputs at the midpoint and the end).
    fn values(&mut self, sys: &mut ScaledSystem<'m>, at: Probe, t: f64, y: &[f64], g: &mut [f64]) {
        self.evaluate(sys, t, y);
        event_values(
            self.model,
            &sys.latches,
            &self.yp,
            &sys.out,
            self.slack_seen,
            g,
        );
        match at {
            Probe::Start => self.out_start = sys.out,
            Probe::StepMid => self.out_mid = sys.out,
            Probe::StepEnd => {
                self.out_end = sys.out;
                self.yp_end.copy_from_slice(&self.yp);
            }
            Probe::Search | Probe::Interior => {}
        }
    }

    /// The lowest point of a tension dip inside the span ([`Self::search_tension_dip`]), when
    /// that search ran: the slack (g = tension) and the axial switch (g = tension − 2 N) may
    /// cross and recross there between the locator's probes, which all show a higher
    /// tension; else the highest point of a load peak, where the breaking load may. The point
    /// is the search's last or nearly last evaluation, so the system's cache usually holds it
    /// and the probe costs no evaluation.
    fn interior_probe<St: Stepper<ScaledSystem<'m>> + ?Sized>(
        &mut self,
        sys: &mut ScaledSystem<'m>,
        stepper: &St,
        t_lo: f64,
        t_hi: f64,
    ) -> Option<f64> {
        self.search_tension_dip(sys, stepper, t_lo, t_hi)
    }

    fn before_step(&mut self) -> ControlFlow<()> {
        self.interrupt = self.budget.check();
        match self.interrupt {
            Some(_) => ControlFlow::Break(()),
            None => ControlFlow::Continue(()),
        }
    }

    /// Extremes inside the span (the tension-dip search's points before the first event, then
    /// the interior points), the trajectory samples up to the first event, and the extremes at
    /// the step end when no event came first.
    fn after_step<St: Stepper<ScaledSystem<'m>> + ?Sized>(
        &mut self,
        sys: &mut ScaledSystem<'m>,
        stepper: &St,
        span: StepSpan,
    ) {
        for (t, out) in &self.dip_points {
            if *t <= span.t_upto {
                self.ext.track_outputs(self.model, out);
            }
        }
        self.dip_points.clear();
        self.track_interior(sys, stepper, span);
        self.take_samples(sys, stepper, span.t_upto);
        if !span.event {
            self.ext.track(self.model, &self.yp_end, &self.out_end);
        }
    }
}
