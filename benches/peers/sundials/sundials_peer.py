#!/usr/bin/env python3
"""SUNDIALS CVODE peer of `tether`: the numba-compiled model of ../numba_rhs/numba_model.py (an
**independent implementation**, a port of ../scipy_peer.py — not tether-core) integrated by
CVODE (variable-order BDF, Newton with a dense finite-difference Jacobian; or Adams) through
`scikit-sundae` (pip wheel, bundles SUNDIALS), with CVODE's own root finding for tether's seven
event functions (all terminal, direction -1). At a latch the integration restarts from the
event state with the latch on, as tether's driver does.

CVODE calls the right-hand side and the event functions back into Python, which calls the
compiled model: each evaluation pays a Python→numba dispatch (a few µs), which is how a user of
scikit-sundae would run it. Counts are the primary result: `rhs_evals` counts every model
evaluation (CVODE's RHS calls, its finite-difference Jacobian columns, and the event
functions, which need the tension from the model); `steps` are CVODE's internal steps. JIT
compilation is excluded from the timing (a warm-up run first).

Usage:
  sundials_peer.py --preset paper-thrust [--method BDF|Adams] [--rtol 1e-6] [--atol 1e-8]
      [--tether PATH] [--config FILE] [--reps 3]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np
from sksundae.cvode import CVODE

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "numba_rhs"))
import numba_model as nm  # noqa: E402
import scipy_peer  # noqa: E402  (put on sys.path by numba_model)


class Run:
    """One retrieval's state: packed model constants, latches, counters."""

    def __init__(self, P: dict):
        self.P = P
        self.model = scipy_peer.Model(P)
        self.D = nm.pack(self.model)
        self.lat = np.zeros(5)
        self.out = np.zeros(4)
        self.work = np.zeros(nm.WORK_LEN)
        self.g = np.zeros(nm.N_EVENTS)
        self.dz = np.zeros(self.model.dim)
        self.slack_on = True
        self.evals = 0

    def rhs(self, t, z, dz):
        self.evals += 1
        nm.rhs_scaled(t, z, self.lat, self.D, dz, self.out, self.work)

    def events(self, t, z, g):
        self.evals += 1
        nm.rhs_scaled(t, z, self.lat, self.D, self.dz, self.out, self.work)
        nm.event_values(z, self.lat, self.D, self.out, self.slack_on, g)

    def run(self, method="BDF", rtol=1e-6, atol=1e-8):
        P = self.P
        ev = P["events"]
        z = nm.initial_state_scaled(self.model)
        t = 0.0
        self.evals += nm.initial_latches(t, z, self.lat, self.D)
        res = {"outcome": "timeout", "retrieval_time_s": None, "slack_time_s": None, "steps": 0}
        t_end = ev["time_limit_s"]
        def events(t, z, g):
            self.events(t, z, g)

        events.terminal = [True] * nm.N_EVENTS  # every event ends the segment
        events.direction = [-1] * nm.N_EVENTS  # each function crosses from > 0 to <= 0
        solver = CVODE(self.rhs, method=method, rtol=rtol, atol=atol, linsolver="dense",
                       max_step=P["solver"]["max_step_s"], max_num_steps=int(P["solver"]["max_steps"]),
                       eventsfn=events, num_events=nm.N_EVENTS)
        while t < t_end:
            sol = solver.solve(np.array([t, t_end]), z)
            if not sol.success:
                res["outcome"] = "failed"
                res["error"] = sol.message
                break
            hit = sol.t_events is not None and len(sol.t_events) > 0
            res["steps"] += len(sol.t) - 1 - (1 if hit else 0)
            t, z = float(sol.t[-1]), np.array(sol.y[-1])
            if not hit:
                break
            k = int(np.flatnonzero(sol.i_events[-1])[0])
            if k == 0:
                res["outcome"], res["retrieval_time_s"] = "completed", t
                break
            if k == 1:
                res["slack_time_s"] = res["slack_time_s"] or t
                if ev["stop_at_slack"]:
                    res["outcome"] = "slack"
                    break
                self.slack_on = False
            elif nm.apply_event(k, t, z, self.lat):
                res["outcome"] = "wrapup"
                break
        nu = self.model.nu
        res.update({
            "end_time_s": t,
            "final_length_m": float(z[0]),
            "impulse_inplane_n_s": float(z[2 * nu + 6]),
            "impulse_outofplane_n_s": float(z[2 * nu + 7]),
            "impulse_axial_n_s": float(z[2 * nu + 8]),
            "total_impulse_n_s": float(z[2 * nu + 6] + z[2 * nu + 7] + z[2 * nu + 8]),
            "rhs_evals": self.evals,
        })
        return res


def simulate(P: dict, method="BDF", rtol=1e-6, atol=1e-8):
    """One retrieval; the summary dict of scipy_peer plus `wall_s` (set-up excluded)."""
    r = Run(P)
    t0 = time.perf_counter()
    res = r.run(method, rtol, atol)
    res["wall_s"] = time.perf_counter() - t0
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="paper-thrust")
    ap.add_argument("--config", help="parameter TOML, or JSON if it ends in .json (default: `tether config --preset PRESET`)")
    ap.add_argument("--tether", help="tether binary (default $TETHER_BIN or target/release/tether)")
    ap.add_argument("--method", default="BDF", choices=["BDF", "Adams"])
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=1e-8)
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args(argv)
    if not (a.rtol > 0 and a.atol > 0 and a.reps > 0):
        ap.error("--rtol, --atol and --reps must be positive")
    P = scipy_peer.load_params(a.preset, a.config, a.tether)
    simulate(P, a.method, a.rtol, a.atol)  # warm-up: JIT compile not timed
    runs = [simulate(P, a.method, a.rtol, a.atol) for _ in range(a.reps)]
    res = min(runs, key=lambda r: r["wall_s"])
    res.update({"impl": f"cvode-{a.method.lower()}", "preset": a.preset, "method": a.method,
                "rtol": a.rtol, "atol": a.atol, "modes": int(P["tether"]["modes"]),
                "timing": "best of --reps after a warm-up run; set-up and JIT excluded"})
    print(json.dumps(res))


if __name__ == "__main__":
    main()
