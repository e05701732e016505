#!/usr/bin/env python3
"""tether against the compiled peers a user would actually pick, on the three paper presets.
Prints a Markdown report on stdout (progress on stderr).

Peers (benches/peers/*, each checked for agreement with tether by its test_*_peer.py):
  * numbalsoda LSODA and DOP853 — numba port of the SciPy peer's model (independent
    implementation), the whole retrieval in one njit call; events on a 20 s grid (no root
    finding in numbalsoda), refined to the event tolerance;
  * CVODE BDF and Adams (SUNDIALS via scikit-sundae) — the same numba model, CVODE root finding;
  * diffsol BDF, ESDIRK3(4), TR-BDF2 — tether-core's own RHS (ScaledSystem), diffsol root finding.

For every preset: the reference is tether DOP853 at rtol 1e-12 (atol 1e-14); every
implementation runs a ladder of tolerances (atol = rtol / 100 on the scaled state), interleaved
setting by setting in one run; the table gives time per retrieval (best of --reps, in-process,
JIT and set-up excluded), steps, RHS evaluations (every model evaluation: stages, Jacobian
columns, event functions) and the relative errors of retrieval/slack time and total impulse.
The summary takes each implementation at its cheapest setting (fewest RHS evaluations) whose
errors are all within 1e-4, and gives the ratios to tether's fastest such setting (over its
dopri5, dop853 and exprk43 rows).

Counts are the primary result; wall times are indicative unless the machine is idle (the load
average is printed). Run with the peer environment's Python (benches/peers/setup.sh makes it):

    benches/peers/setup.sh && target/peers-venv/bin/python benches/compare_peers.py [--quick]

Options: --quick (paper-thrust only, two tolerances, one repetition), --reps N, --skip NAME
(numbalsoda, cvode, diffsol; repeatable).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
PEERS = os.path.join(ROOT, "benches", "peers")
TETHER = os.environ.get("TETHER_BIN", os.path.join(ROOT, "target", "release", "tether"))
OWN = os.path.join(ROOT, "target", "peer", "release", "own")
DIFFSOL = os.path.join(ROOT, "target", "peer", "release", "tether-diffsol-peer")
PRESETS = ["paper-thrust", "paper-tension-only", "paper-fast"]
TOL = 1e-4


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def jrun(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT).stdout
    return json.loads(out.strip().splitlines()[-1])


def rel(a, b):
    if a is None or b is None:
        return None if a is None and b is None else math.inf
    return abs(a - b) / max(abs(b), 1e-300)


def errors(r, ref):
    """Relative errors of the retrieval (or slack) time and of the total impulse."""
    if r.get("outcome") != ref["outcome"]:
        return {"time": math.inf, "impulse": math.inf, "max": math.inf}
    key = "retrieval_time_s" if ref.get("retrieval_time_s") is not None else "slack_time_s"
    e = {"time": rel(r.get(key), ref.get(key))}
    a, b = r["total_impulse_n_s"], ref["total_impulse_n_s"]
    e["impulse"] = 0.0 if b == 0 and abs(a) < 1e-9 else rel(a, b)
    e["max"] = max(v for v in e.values() if v is not None)
    return e


def best_of(fn, reps):
    runs = [fn() for _ in range(reps)]
    return min(runs, key=lambda r: r["wall_s"])


class Peers:
    """The implementations, each a function (preset, rtol, reps) -> summary dict."""

    def __init__(self, skip):
        self.impls = {}
        self.params = {}
        self.impls["tether dopri5"] = lambda p, rt, n: self._own(p, "dopri5", rt, n)
        self.impls["tether dop853"] = lambda p, rt, n: self._own(p, "dop853", rt, n)
        self.impls["tether exprk43"] = lambda p, rt, n: self._own(p, "exprk43", rt, n)
        if "diffsol" not in skip:
            for m in ["bdf", "esdirk34", "tr_bdf2"]:
                self.impls[f"diffsol {m}"] = lambda p, rt, n, m=m: jrun(
                    [DIFFSOL, "--preset", p, "--method", m, "--rtol", f"{rt:g}", "--atol", f"{rt * 1e-2:g}", "--reps", str(n)])
        sys.path.insert(0, os.path.join(PEERS, "numbalsoda-peer"))
        sys.path.insert(0, os.path.join(PEERS, "sundials"))
        if "numbalsoda" not in skip:
            import numbalsoda_peer as nb
            for m in ["LSODA", "DOP853"]:
                self.impls[f"numbalsoda {m}"] = lambda p, rt, n, m=m: best_of(
                    lambda: nb.simulate(self._params(p), m, rt, rt * 1e-2), n)
        if "cvode" not in skip:
            import sundials_peer as cv
            for m in ["BDF", "Adams"]:
                self.impls[f"cvode {m}"] = lambda p, rt, n, m=m: best_of(
                    lambda: cv.simulate(self._params(p), m, rt, rt * 1e-2), n)

    def _own(self, preset, method, rtol, reps):
        return jrun([OWN, "--preset", preset, "--method", method, "--rtol", f"{rtol:g}",
                     "--atol", f"{rtol * 1e-2:g}", "--reps", str(reps)])

    def _params(self, preset):
        if preset not in self.params:
            import scipy_peer
            self.params[preset] = scipy_peer.load_params(preset, None, TETHER)
        return self.params[preset]

    def warm_up(self, preset):
        """One run of every Python peer, so that numba's compilation is not timed."""
        for name, fn in self.impls.items():
            if not name.startswith("tether") and not name.startswith("diffsol"):
                log(f"warm-up {name} ...")
                fn(preset, 1e-6, 1)


def fmt_e(x):
    if x is None:
        return "-"
    return "inf" if x == math.inf else f"{x:.1e}"


def fmt_t(s):
    return f"{s:.2f} s" if s >= 1.0 else f"{s * 1e3:.2f} ms"


def preset_section(P, preset, ref, rows):
    P(f"## {preset}\n")
    key = "retrieval_time_s" if ref.get("retrieval_time_s") is not None else "slack_time_s"
    P(f"Reference: tether dop853 rtol 1e-12, atol 1e-14: {ref['outcome']} at {ref[key]:.6f} s, total "
      f"impulse {ref['total_impulse_n_s']:.4f} N s.\n")
    P("| implementation | rtol | time per retrieval | steps | RHS evals | err time | err impulse |")
    P("|---|---|---|---|---|---|---|")
    for r in rows:
        e = r["_err"]
        steps = "-" if r.get("steps") is None else r["steps"]
        P(f"| {r['_impl']} | {r['_rtol']:g} | {fmt_t(r['wall_s'])} | {steps} | {r['rhs_evals']} | "
          f"{fmt_e(e['time'])} | {fmt_e(e['impulse'])} |")
    P("")


def cheapest(rows):
    """Per implementation, the row with the fewest RHS evaluations within TOL."""
    best = {}
    for r in rows:
        if r["_err"]["max"] <= TOL:
            b = best.get(r["_impl"])
            if b is None or r["rhs_evals"] < b["rhs_evals"]:
                best[r["_impl"]] = r
    return best


def summary(P, results, impls):
    P(f"## Equal accuracy (each at its cheapest setting within {TOL:g} in retrieval/slack time and impulse)\n")
    P("Cells: time per retrieval, RHS evaluations (rtol); ratio = peer / tether's fastest setting within the tolerance "
      "(wall time; RHS evaluations).\n")
    P("| preset | implementation | setting | time per retrieval | RHS evals | time ratio | RHS ratio |")
    P("|---|---|---|---|---|---|---|")
    for preset, rows in results:
        best = cheapest(rows)
        tether = [best[k] for k in ("tether dopri5", "tether dop853", "tether exprk43") if k in best]
        t = min(tether, key=lambda r: r["wall_s"]) if tether else None
        for name in impls:
            b = best.get(name)
            if b is None:
                P(f"| {preset} | {name} | not within {TOL:g} at any rtol tried | | | | |")
                continue
            tr = f"{b['wall_s'] / t['wall_s']:.2f}×" if t else "-"
            rr = f"{b['rhs_evals'] / t['rhs_evals']:.2f}×" if t else "-"
            P(f"| {preset} | {name} | rtol {b['_rtol']:g} | {fmt_t(b['wall_s'])} | {b['rhs_evals']} | {tr} | {rr} |")
    P("")
    against_default(P, results)
    what_five_times_takes(P, results)


def against_default(P, results):
    """tether's default (exprk43 at rtol 1e-5) and its fastest setting within TOL against dopri5
    at rtol 1e-6 (the default before), per preset: the performance target is 3x less wall time
    and 5x fewer RHS evaluations than dopri5 at 1e-6."""
    P(f"## tether's default and its fastest setting within {TOL:g} against dopri5 at rtol 1e-6 (the default before)\n")
    P("| preset | dopri5 1e-6: time, RHS evals | default exprk43 1e-5: time, RHS evals | time ratio | RHS ratio "
      "| fastest within the tolerance | time, RHS evals | time ratio | RHS ratio |")
    P("|---|---|---|---|---|---|---|---|---|")
    pick = lambda rows, impl, rtol: next((r for r in rows if r["_impl"] == impl and r["_rtol"] == rtol), None)
    cell = lambda r: f"{fmt_t(r['wall_s'])}, {r['rhs_evals']}"
    ratios = lambda old, r: f"{old['wall_s'] / r['wall_s']:.2f}× | {old['rhs_evals'] / r['rhs_evals']:.2f}×"
    for preset, rows in results:
        old = pick(rows, "tether dopri5", 1e-6)
        new = pick(rows, "tether exprk43", 1e-5)
        within = [r for r in rows if r["_impl"].startswith("tether ") and r["_err"]["max"] <= TOL]
        if old is None or new is None or not within:
            P(f"| {preset} | {'-' if old is None else cell(old)} | {'-' if new is None else cell(new)} | | | none | | | |")
            continue
        t = min(within, key=lambda r: r["wall_s"])
        P(f"| {preset} | {cell(old)} | {cell(new)} | {ratios(old, new)} | {t['_impl']} rtol {t['_rtol']:g} | "
          f"{cell(t)} | {ratios(old, t)} |")
    P("")


def what_five_times_takes(P, results):
    """The 5x-over-the-fastest-peer target against what tether's time is made of, per preset:
    the fastest peer and tether's fastest setting within TOL, the cost of one RHS evaluation
    (tether dopri5's least wall per evaluation over its tolerances: the RHS plus an explicit
    method's few vector operations, an upper bound on the RHS alone), hence the part
    of tether's time that is not RHS, the ratio tether would reach with that part at zero, and
    the RHS evaluations 5x would allow at zero and at today's cost per evaluation."""
    P(f"## What 5× over the fastest peer would take (each at its cheapest setting within {TOL:g})\n")
    P("RHS cost = tether dopri5's least wall per RHS evaluation over its tolerances (the RHS plus "
      "an explicit step's vector operations); the fastest peers use tether-core's "
      "own RHS (diffsol) or a compiled copy (numba), so the ratio is made by the number of evaluations "
      "and the integrator's own work per evaluation.\n")
    P("| preset | fastest peer | tether fastest | RHS cost | tether's non-RHS share | ratio with it at zero "
      "| RHS evals for 5×: at zero non-RHS cost | at today's cost per evaluation |")
    P("|---|---|---|---|---|---|---|---|")
    for preset, rows in results:
        best = cheapest(rows)
        peers = [r for k, r in best.items() if not k.startswith("tether ")]
        ours = [r for k, r in best.items() if k.startswith("tether ")]
        dopri = [r for r in rows if r["_impl"] == "tether dopri5"]
        if not peers or not ours or not dopri:
            P(f"| {preset} | - | - | - | - | - | - | - |")
            continue
        peer = min(peers, key=lambda r: r["wall_s"])
        t = min(ours, key=lambda r: r["wall_s"])
        c = min(r["wall_s"] / r["rhs_evals"] for r in dopri)
        share = 1.0 - t["rhs_evals"] * c / t["wall_s"]
        bound = peer["wall_s"] / (t["rhs_evals"] * c)
        at_zero = peer["wall_s"] / (5.0 * c)
        at_today = peer["wall_s"] / (5.0 * t["wall_s"] / t["rhs_evals"])
        P(f"| {preset} | {peer['_impl']} rtol {peer['_rtol']:g}: {fmt_t(peer['wall_s'])} | {t['_impl']} rtol "
          f"{t['_rtol']:g}: {fmt_t(t['wall_s'])}, {t['rhs_evals']} evals | {c * 1e9:.0f} ns | {100 * share:.0f} % | "
          f"{bound:.2f}× | {at_zero:.0f} ({t['rhs_evals'] / at_zero:.2f}× fewer) | "
          f"{at_today:.0f} ({t['rhs_evals'] / at_today:.2f}× fewer) |")
    P("")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--skip", action="append", default=[], choices=["numbalsoda", "cvode", "diffsol"])
    a = ap.parse_args()
    presets = PRESETS[:1] if a.quick else PRESETS
    # From 1e-3: a method that reaches 1e-4 at a looser setting (exprk43 on paper-tension-only)
    # may show it; every implementation gets the same ladder.
    rtols = [1e-6, 1e-7] if a.quick else [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8]
    reps = 1 if a.quick else a.reps
    for path in [TETHER, OWN] + ([] if "diffsol" in a.skip else [DIFFSOL]):
        if not os.path.exists(path):
            sys.exit(f"compare_peers.py: {path} is missing: run benches/compare.sh (or benches/peers/setup.sh) first")
    peers = Peers(set(a.skip))
    md = []
    P = md.append
    t_start = time.time()
    P("## Machine\n")
    P(f"- {os.cpu_count()} cores; load average before the run: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    P(f"- timings: best of {reps} in-process runs per setting, after a warm-up run of every "
      "Python peer (numba JIT excluded); settings interleaved implementation by implementation\n")
    peers.warm_up(presets[0])
    results = []
    for preset in presets:
        log(f"{preset}: reference ...")
        ref = jrun([OWN, "--preset", preset, "--method", "dop853", "--rtol", "1e-12", "--atol", "1e-14", "--reps", "1"])
        rows = []
        for rtol in rtols:
            for name, fn in peers.impls.items():
                log(f"{preset}: {name} rtol {rtol:g} ...")
                r = fn(preset, rtol, reps)
                r["_impl"], r["_rtol"], r["_err"] = name, rtol, errors(r, ref)
                rows.append(r)
        preset_section(P, preset, ref, rows)
        results.append((preset, rows))
    summary(P, results, list(peers.impls))
    P(f"Load average after the run: {', '.join(f'{x:.2f}' for x in os.getloadavg())}; total "
      f"{time.time() - t_start:.0f} s.")
    print("\n".join(md))


if __name__ == "__main__":
    main()
