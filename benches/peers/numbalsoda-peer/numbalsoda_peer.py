#!/usr/bin/env python3
"""numbalsoda peer of `tether`: the numba-compiled model of ../numba_rhs/numba_model.py (an
**independent implementation**, a port of ../scipy_peer.py — not tether-core) integrated by
numbalsoda's LSODA (ODEPACK, Adams/BDF switching) or DOP853 (Hairer), with the whole retrieval —
integrator calls, event search, latches and restarts — inside one `numba.njit` function, so no
Python runs per step. This is how a user would get the most out of numbalsoda.

Events: numbalsoda has **no root finding**. The driver integrates in chunks with output on a
fixed event grid (default 20 s), evaluates tether's seven event functions at each grid point,
and on the first grid interval where one has crossed to <= 0 re-integrates that interval on a
finer grid (32 subintervals a level) until the bracket is shorter than the event tolerance
(`solver.event_tol_s`, 1e-6 s); the event time is the right end of the last bracket. The
limitation: an event function that dips below zero and recovers between two grid points is
missed (tether and CVODE check every step). Latches restart the integration at the event as
tether's driver does. Each grid point costs one RHS evaluation (the tension needs the model);
all evaluations are counted, the ones the integrators make through a counter in the data array
and the driver's own. numbalsoda reports no step counts, so `steps` is null.

Install: `pip install numbalsoda` builds from source and needs gfortran (Debian `gfortran`);
about 40 s here. numba compilation is not timed: the model is cached on disk, the driver is
compiled in every process (~10 s; numba cannot cache functions that hold the C callback's
address): timings are the best of `--reps` runs after one warm-up run.

Usage:
  numbalsoda_peer.py --preset paper-thrust [--method LSODA|DOP853] [--rtol 1e-6] [--atol 1e-8]
      [--grid-s 20] [--chunk-s 2000] [--tether PATH] [--config FILE] [--reps 3]
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time

import numpy as np
from numba import carray, cfunc, njit
from numbalsoda import dop853, lsoda, lsoda_sig

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "numba_rhs"))
import numba_model as nm  # noqa: E402
import scipy_peer  # noqa: E402  (put on sys.path by numba_model)

# Tail of the data array after the packed constants: latches (5), RHS counter, workspace,
# outputs (4).
T_LAT, T_COUNT, T_WORK = 0, 5, 6
T_OUT = T_WORK + nm.WORK_LEN
TAIL = T_OUT + 4
METHODS = {"LSODA": 0, "DOP853": 1}
REFINE = 32
# Step budgets: numbalsoda's LSODA counts steps per output interval, its DOP853 per call. A chunk
# that runs past completion into the singular end of a retrieval (length -> 0) fails fast (or
# returns non-finite states) and is retried shorter.
MXSTEP_LSODA = 500
MXSTEP_DOP853 = 3000


@cfunc(lsoda_sig, error_model="numpy")
def rhs_cfunc(t, z_, dz_, p_):
    nu = int(p_[nm.S_NU])
    n = 2 * nu + 9
    nd = nm.data_len(nu)
    data = carray(p_, (nd + TAIL,))
    z = carray(z_, (n,))
    dz = carray(dz_, (n,))
    data[nd + T_COUNT] += 1.0
    nm.rhs_scaled(t, z, data[nd + T_LAT:nd + T_LAT + 5], data, dz, data[nd + T_OUT:nd + TAIL],
                  data[nd + T_WORK:nd + T_OUT])


RHS_ADDRESS = rhs_cfunc.address


@njit(error_model="numpy")
def integrate(method, z0, t_eval, data, rtol, atol):
    if method == 0:
        zs, ok = lsoda(RHS_ADDRESS, z0, t_eval, data, rtol, atol, MXSTEP_LSODA)
    else:
        zs, ok = dop853(RHS_ADDRESS, z0, t_eval, data, rtol, atol, MXSTEP_DOP853)
    return zs, ok and np.all(np.isfinite(zs))


@njit(error_model="numpy")
def first_crossing(ts, zs, data, nd, slack_on, g, dz, out, work):
    """Index of the first point (after the first) where an event function is <= 0, or -1;
    g holds the event values there."""
    lat = data[nd + T_LAT:nd + T_LAT + 5]
    for i in range(1, ts.shape[0]):
        nm.rhs_scaled(ts[i], zs[i], lat, data, dz, out, work)
        data[nd + T_COUNT] += 1.0
        nm.event_values(zs[i], lat, data, out, slack_on, g)
        for k in range(nm.N_EVENTS):
            if g[k] <= 0.0:
                return i
    return -1


@njit(error_model="numpy")
def locate(method, ta, za, tb, data, nd, rtol, atol, slack_on, event_tol, g, dz, out, work):
    """Shrinks the bracket [ta, tb] of a crossing by re-integrating from (ta, za) on finer grids;
    returns the right end and the state there (g: event values there), or tb = nan on failure."""
    zb = za.copy()
    while True:
        sub = np.linspace(ta, tb, REFINE + 1)
        zs, ok = integrate(method, za, sub, data, rtol, atol)
        if not ok:
            return math.nan, zb
        j = first_crossing(sub, zs, data, nd, slack_on, g, dz, out, work)
        if j < 0:  # the crossing was at tb itself, within round-off of the coarser grid
            j = REFINE
            nm.rhs_scaled(sub[j], zs[j], data[nd + T_LAT:nd + T_LAT + 5], data, dz, out, work)
            nm.event_values(zs[j], data[nd + T_LAT:nd + T_LAT + 5], data, out, slack_on, g)
        ta, tb = sub[j - 1], sub[j]
        za = zs[j - 1].copy()
        zb = zs[j].copy()
        if tb - ta <= event_tol:
            return tb, zb


@njit(error_model="numpy")
def chunk_grid(t, z, lat, data, grid_s, m, t_end):
    """Output grid of the next integrator call: m grid intervals from t, cut at the time limit
    and at a point a little past the completion predicted from the reel speed. The retrieval
    cannot be integrated far past completion (the length reaches zero completion_length / speed
    later, 9 s at 1 m/s, shorter than the event grid), so the last point is placed half that
    margin after the predicted completion. Once the axial thruster is on, the reel-speed servo
    drives the speed to the final rate, so the larger of the two is used."""
    nu = int(data[nm.S_NU])
    ts = t + grid_s * np.arange(m + 1)
    ts[m] = min(ts[m], t_end)
    speed = -z[nu + 3]
    if lat[2] != 0.0:
        speed = max(speed, data[nm.S_VF])
    if data[nm.S_LOCKED] == 0.0 and speed > 0.0:
        lc = data[nm.S_COMPLETE]
        t_stop = t + (z[0] - lc) / speed + 0.5 * lc / speed
        if t_stop < ts[m]:
            k = 0
            while ts[k + 1] < t_stop:
                k += 1
            ts = ts[:k + 2].copy()
            ts[k + 1] = t_stop
    return ts


@njit(error_model="numpy")
def run(method, z0, data, rtol, atol, grid_s, chunk_s, event_tol):
    """One retrieval. Returns (outcome code, end time, retrieval time, slack time, end state);
    outcome: 0 completed, 1 slack, 2 wrap-up, 3 timeout, 4 failed."""
    nu = int(data[nm.S_NU])
    nd = nm.data_len(nu)
    n = z0.shape[0]
    lat = data[nd + T_LAT:nd + T_LAT + 5]
    work = np.empty(nm.WORK_LEN)
    dz = np.empty(n)
    out = np.empty(4)
    g = np.empty(nm.N_EVENTS)
    t = 0.0
    z = z0.copy()
    data[nd + T_COUNT] += nm.initial_latches(t, z, lat, data)
    t_end = data[nm.S_TLIM]
    retrieval = slack = math.nan
    slack_on = True
    per_chunk = max(int(chunk_s / grid_s), 1)
    m = per_chunk
    while t < t_end:
        ts = chunk_grid(t, z, lat, data, grid_s, m, t_end)
        zs, ok = integrate(method, z, ts, data, rtol, atol)
        if not ok:
            # Non-finite state or step budget: retry a shorter chunk, whose grid then still
            # brackets the event that came before the trouble.
            if ts.shape[0] <= 2:
                return 4, t, retrieval, slack, z
            m = max((ts.shape[0] - 1) // 2, 1)
            continue
        m = per_chunk
        i = first_crossing(ts, zs, data, nd, slack_on, g, dz, out, work)
        if i < 0:
            last = ts.shape[0] - 1
            t = ts[last]
            z = zs[last].copy()
            continue
        tb, zb = locate(method, ts[i - 1], zs[i - 1].copy(), ts[i], data, nd, rtol, atol, slack_on,
                        event_tol, g, dz, out, work)
        if math.isnan(tb):
            return 4, t, retrieval, slack, z
        t, z = tb, zb
        k = int(np.argmin(g))
        if k == 0:
            return 0, t, t, slack, z
        if k == 1:
            if math.isnan(slack):
                slack = t
            if data[nm.S_STOP_SLACK] != 0.0:
                return 1, t, retrieval, slack, z
            slack_on = False
            continue
        if nm.apply_event(k, t, z, lat):
            return 2, t, retrieval, slack, z
    return 3, t, retrieval, slack, z


OUTCOMES = ["completed", "slack", "wrapup", "timeout", "failed"]


@contextlib.contextmanager
def stdout_to_stderr():
    """numbalsoda's C integrators print their warnings on file descriptor 1: send them to 2, so
    that the JSON on stdout stays clean."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def prepare(P: dict):
    """(data array with an empty tail, scaled initial state, model) for a parameter tree."""
    model = scipy_peer.Model(P)
    D = nm.pack(model)
    data = np.concatenate([D, np.zeros(TAIL)])
    return data, nm.initial_state_scaled(model), model


def simulate(P: dict, method="LSODA", rtol=1e-6, atol=1e-8, grid_s=20.0, chunk_s=2000.0):
    """One retrieval; returns the summary dict the comparison uses (same keys as scipy_peer),
    with `wall_s` the time of the compiled run alone (set-up in NumPy excluded)."""
    data, z0, model = prepare(P)
    nd = nm.data_len(model.nu)
    with stdout_to_stderr():
        t0 = time.perf_counter()
        code, t_end, t_ret, t_slack, z = run(METHODS[method], z0, data, rtol, atol, grid_s, chunk_s,
                                             P["solver"]["event_tol_s"])
        wall = time.perf_counter() - t0
    nu = model.nu
    imp = z[2 * nu + 6:2 * nu + 9]
    return {
        "outcome": OUTCOMES[code],
        "retrieval_time_s": None if math.isnan(t_ret) else t_ret,
        "slack_time_s": None if math.isnan(t_slack) else t_slack,
        "end_time_s": t_end,
        "final_length_m": z[0],
        "impulse_inplane_n_s": imp[0],
        "impulse_outofplane_n_s": imp[1],
        "impulse_axial_n_s": imp[2],
        "total_impulse_n_s": float(imp.sum()),
        "steps": None,
        "rhs_evals": int(data[nd + T_COUNT]),
        "wall_s": wall,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="paper-thrust")
    ap.add_argument("--config", help="parameter TOML, or JSON if it ends in .json (default: `tether config --preset PRESET`)")
    ap.add_argument("--tether", help="tether binary (default $TETHER_BIN or target/release/tether)")
    ap.add_argument("--method", default="LSODA", choices=sorted(METHODS))
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=1e-8)
    ap.add_argument("--grid-s", type=float, default=20.0, help="event grid spacing [s]")
    ap.add_argument("--chunk-s", type=float, default=2000.0, help="span of one integrator call [s]")
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args(argv)
    if not (a.rtol > 0 and a.atol > 0 and a.grid_s > 0 and a.chunk_s >= a.grid_s and a.reps > 0):
        ap.error("--rtol, --atol, --grid-s, --reps must be positive and --chunk-s >= --grid-s")
    P = scipy_peer.load_params(a.preset, a.config, a.tether)
    simulate(P, a.method, a.rtol, a.atol, a.grid_s, a.chunk_s)  # warm-up: JIT compile not timed
    runs = [simulate(P, a.method, a.rtol, a.atol, a.grid_s, a.chunk_s) for _ in range(a.reps)]
    res = min(runs, key=lambda r: r["wall_s"])
    res.update({"impl": f"numbalsoda-{a.method.lower()}", "preset": a.preset, "method": a.method,
                "rtol": a.rtol, "atol": a.atol, "grid_s": a.grid_s, "modes": int(P["tether"]["modes"]),
                "timing": "best of --reps after a warm-up run; set-up and JIT excluded"})
    print(json.dumps(res))


if __name__ == "__main__":
    main()
