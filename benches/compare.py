#!/usr/bin/env python3
"""Side-by-side benchmark of tether against its peers. Run through benches/compare.sh,
which builds everything first. Prints a Markdown report on stdout (progress on stderr).

Sections: machine; RHS cost (criterion); per paper preset a work-precision table (time per
retrieval, steps, RHS evaluations, ns per RHS, errors against tether DOP853 at rtol 1e-12) for
tether, the differential-equations DOP853 peer and the SciPy DOP853/LSODA peers; the speed-up at
equal accuracy (the cheapest setting of each implementation within 1e-4 of the reference); the
1- vs 2-thread throughput of a 1000-case study; the nightly study's throughput on 2 threads
with the default solver and with dopri5 at rtol 1e-6 (the default before exprk43); peak RSS of
1k- vs 100k-case studies; the orchestration and Parquet share of a study's wall time.

Options: --quick (one preset, fewer repetitions, no 100k study), --skip-scipy.
"""
import argparse
import json
import math
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
TETHER = os.path.join(ROOT, "target", "release", "tether")
OWN = os.path.join(ROOT, "target", "peer", "release", "own")
RPEER = os.path.join(ROOT, "target", "peer", "release", "tether-rust-peer")
SCIPY = os.path.join(ROOT, "benches", "peers", "scipy_peer.py")
PRESETS = ["paper-thrust", "paper-tension-only", "paper-fast"]
TOL = 1e-4


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def sh(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT, **kw).stdout


def jrun(cmd):
    return json.loads(sh(cmd).strip().splitlines()[-1])


def machine():
    cpu = "?"
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
    mem = 0
    for line in open("/proc/meminfo"):
        if line.startswith("MemTotal"):
            mem = int(line.split()[1]) / 1024 / 1024
    import numpy
    import scipy

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "mem_gib": round(mem, 1),
        "os": platform.platform(),
        "rustc": sh(["rustc", "--version"]).strip(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "load_before": os.getloadavg(),
    }


def criterion(bench_args, pkg="tether-core", bench="dynamics"):
    """Runs a criterion bench, returns {name: median seconds}."""
    out = sh(["cargo", "bench", "-q", "-p", pkg, "--bench", bench, "--"] + bench_args)
    res = {}
    name = None
    unit = {"ps": 1e-12, "ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}
    for line in out.splitlines():
        m = re.match(r"^(\S+)\s*(time:.*)?$", line.strip())
        if line and not line.startswith(" ") and m and "/" in m.group(1):
            name = m.group(1)
        t = re.search(r"time:\s+\[\S+ \S+ (\S+) (\S+) \S+ \S+\]", line)
        if t and name:
            res[name] = float(t.group(1)) * unit[t.group(2)]
            name = None
    return res


def rel(a, b):
    if a is None or b is None:
        return None if a is None and b is None else math.inf
    if a == b:
        return 0.0
    return abs(a - b) / max(abs(b), 1e-300)


def errors(r, ref):
    """Largest relative error among retrieval time, slack time and total impulse."""
    e = {}
    for k in ["retrieval_time_s", "slack_time_s"]:
        if ref.get(k) is not None or r.get(k) is not None:
            e["time"] = rel(r.get(k), ref.get(k))
    e["impulse"] = 0.0 if ref["total_impulse_n_s"] == 0 and abs(r["total_impulse_n_s"]) < 1e-9 else rel(
        r["total_impulse_n_s"], ref["total_impulse_n_s"]
    )
    e["max"] = max(e.values())
    return e


def fmt_e(x):
    if x is None:
        return "-"
    if x == math.inf:
        return "inf"
    return f"{x:.1e}"


def fmt_t(s):
    if s >= 1.0:
        return f"{s:.2f} s"
    return f"{s * 1e3:.2f} ms"


def maxrss_kib(cmd):
    """Peak RSS of a command (KiB) via /usr/bin/time -v, and its wall time."""
    t0 = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{cmd}: {p.stderr[-2000:]}")
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    return int(m.group(1)), wall


def study_cmd(spec, threads, out):
    """`tether study run` of `spec` into a fresh `out` on `threads` threads, quietly."""
    return [TETHER, "study", "run", spec, "--out", out, "--threads", str(threads), "--force", "--quiet"]


def study_pair(spec, outs):
    """Wall time of two independent 1-thread runs started together (the slower one's): what
    two busy cores of this machine give with no sharing at all in the runner."""
    for o in outs:
        shutil.rmtree(o, ignore_errors=True)
    t0 = time.perf_counter()
    procs = [subprocess.Popen(study_cmd(spec, 1, o), cwd=ROOT) for o in outs]
    for q in procs:
        if q.wait() != 0:
            raise RuntimeError(f"study run {spec} (pair) failed")
    return time.perf_counter() - t0


def study_run(spec, threads, out):
    """Wall time and CPU time (user + sys of the child) of one study run."""
    shutil.rmtree(out, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    sh(study_cmd(spec, threads, out))
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def methods():
    """The integration methods the binary accepts: the `valid:` list of `solver.method` in
    `tether config` (rendered from the parameter table), so a new method is benchmarked without
    editing this file."""
    lines = sh([TETHER, "config"]).splitlines()
    for comment, key in zip(lines, lines[1:]):
        if key.startswith("method =") and "valid:" in comment:
            valid = comment.split("valid:", 1)[1].split("(source:", 1)[0]
            return [m.strip() for m in re.split(r",| or ", valid) if m.strip()]
    raise RuntimeError("tether config: no `valid:` list for solver.method")


def tether_settings():
    """(method, rtol) rows of the work-precision tables: dopri5 at 1e-5..1e-7, DOP853 at
    1e-6..1e-7, every other method (the default exprk43 among them) at 1e-5..1e-7."""
    rows = [("dopri5", r) for r in ("1e-5", "1e-6", "1e-7")] + [("dop853", r) for r in ("1e-6", "1e-7")]
    for m in methods():
        if m not in ("dopri5", "dop853"):
            rows += [(m, r) for r in ("1e-5", "1e-6", "1e-7")]
    return rows


def nightly_with(base_set, path):
    """studies/nightly.toml with `[base.set]` entries `base_set` (key -> TOML value) added,
    written to `path`."""
    with open(os.path.join(ROOT, "studies", "nightly.toml")) as f:
        spec = f.read()
    table = "\n".join(f'"{k}" = {v}' for k, v in base_set.items())
    spec = spec.replace('[base]\npreset = "paper-thrust"\n', f'[base]\npreset = "paper-thrust"\n[base.set]\n{table}\n', 1)
    if "[base.set]" not in spec:
        raise RuntimeError("studies/nightly.toml: no `[base]` table with preset paper-thrust to extend")
    with open(path, "w") as f:
        f.write(spec)
    return path


def load_snapshot():
    """The load average and the busiest other processes: what else was running."""
    p = subprocess.run(["ps", "-eo", "pcpu,comm", "--sort=-pcpu"], capture_output=True, text=True)
    top = [" ".join(l.split()) for l in p.stdout.splitlines()[1:6]]
    return os.getloadavg(), top


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--skip-scipy", action="store_true")
    a = ap.parse_args()
    presets = PRESETS[:1] if a.quick else PRESETS
    reps_t, reps_r = (3, 2) if a.quick else (10, 5)
    mach = machine()
    t_start = time.time()
    md = []
    P = md.append
    P("## Machine\n")
    P(f"- CPU: {mach['cpu']}, {mach['cores']} cores; {mach['mem_gib']} GiB RAM; {mach['os']}")
    P(f"- {mach['rustc']}; Python {mach['python']}, NumPy {mach['numpy']}, SciPy {mach['scipy']}")
    P(f"- load average before the run: {', '.join(f'{x:.2f}' for x in mach['load_before'])}; "
      f"busiest processes: {'; '.join(load_snapshot()[1])}")
    P("")

    # --- RHS cost.
    log("criterion: rhs ...")
    rhs = criterion(["rhs", "--warm-up-time", "1", "--measurement-time", "2"])
    P("## One RHS evaluation (criterion median, `Model::evaluate` incl. outputs)\n")
    P("| bench | ns |")
    P("|---|---|")
    for k, v in rhs.items():
        P(f"| {k} | {v * 1e9:.0f} |")
    P("")

    # --- Work-precision per preset.
    speed = []
    for preset in presets:
        log(f"{preset}: reference ...")
        ref = jrun([OWN, "--preset", preset, "--method", "dop853", "--rtol", "1e-12", "--atol", "1e-14", "--reps", "1"])
        rows = []
        for method, rtol in tether_settings():
            r = jrun([OWN, "--preset", preset, "--method", method, "--rtol", rtol, "--atol", f"{float(rtol) * 1e-2:g}", "--reps", str(reps_t)])
            r["impl"] = f"tether {method}"
            rows.append(r)
        for rtol in ["1e-6", "1e-7", "1e-8"]:
            log(f"{preset}: rust peer {rtol} ...")
            r = jrun([RPEER, "--preset", preset, "--rtol", rtol, "--atol", f"{float(rtol) * 1e-2:g}", "--reps", str(reps_r)])
            r["impl"] = "differential-equations dop853"
            rows.append(r)
        if not a.skip_scipy:
            params = os.path.join(tempfile.gettempdir(), f"tether-bench-{preset}.toml")
            with open(params, "w") as f:
                f.write(sh([TETHER, "config", "--preset", preset]))
            for method in ["DOP853", "LSODA"]:
                log(f"{preset}: scipy {method} ...")
                r = jrun([sys.executable, SCIPY, "--config", params, "--method", method, "--rtol", "1e-6", "--atol", "1e-8"])
                r["impl"] = f"scipy {method}"
                rows.append(r)
        P(f"## {preset}\n")
        rt = ref.get("retrieval_time_s") or ref.get("slack_time_s")
        P(f"Reference: tether dop853 rtol 1e-12, atol 1e-14: {ref['outcome']} at {rt:.6f} s, "
          f"total impulse {ref['total_impulse_n_s']:.4f} N s, {ref['rhs_evals']} RHS evaluations.\n")
        P("| implementation | rtol | atol | time per retrieval | steps | RHS evals | ns per RHS | err time | err impulse |")
        P("|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            e = errors(r, ref)
            r["_err"] = e
            P(f"| {r['impl']} | {r['rtol']:g} | {r['atol']:g} | {fmt_t(r['wall_s'])} | {r['steps']} | {r['rhs_evals']} | "
              f"{r['wall_s'] / r['rhs_evals'] * 1e9:.0f} | {fmt_e(e.get('time'))} | {fmt_e(e['impulse'])} |")
        P("")
        # Equal accuracy: cheapest row of each implementation family within TOL.
        best = {}
        for r in rows:
            fam = r["impl"].split(" ")[0] if r["impl"].startswith("tether") else r["impl"]
            if r["_err"]["max"] <= TOL and (fam not in best or r["wall_s"] < best[fam]["wall_s"]):
                best[fam] = r
        speed.append((preset, best, rows))

    P(f"## Speed-up at equal accuracy (cheapest setting within {TOL:g} of the reference in retrieval/slack time and impulse)\n")
    P("| preset | tether | differential-equations dop853 | scipy DOP853 | scipy LSODA |")
    P("|---|---|---|---|---|")
    for preset, best, rows in speed:
        t = best.get("tether")
        cells = []
        for fam in ["tether", "differential-equations dop853", "scipy DOP853", "scipy LSODA"]:
            b = best.get(fam)
            if b is None:
                found = [r for r in rows if (r["impl"] == fam)]
                cells.append("not within tolerance" if found else "-")
            elif fam == "tether":
                cells.append(f"{fmt_t(b['wall_s'])} ({b['impl'].split()[1]} {b['rtol']:g})")
            else:
                ratio = b["wall_s"] / t["wall_s"] if t else math.nan
                cells.append(f"{fmt_t(b['wall_s'])} (rtol {b['rtol']:g}): **{ratio:.0f}×**" if ratio >= 10 else
                             f"{fmt_t(b['wall_s'])} (rtol {b['rtol']:g}): **{ratio:.2f}×**")
        P(f"| {preset} | " + " | ".join(cells) + " |")
    P("")

    # --- Study throughput.
    spec = "benches/studies/bench-1k.toml"
    out = os.path.join(tempfile.gettempdir(), "tether-bench-study")
    # Interleaved 1, 2, 1, 2, 1, 2 and the best of three each: a single pair of runs was at the
    # mercy of whatever else woke up in between (a lone pair once read 0.62 while direct runs a
    # minute later gave 1.02-1.10). CPU time tells contention (more wall, same CPU) from work
    # the runner adds with a second thread (more CPU).
    runs = {1: [], 2: []}
    pairs = []
    for rep in range(3):
        for threads in (1, 2):
            log(f"study 1000 cases, {threads} thread(s), repetition {rep + 1} ...")
            runs[threads].append(study_run(spec, threads, out))
        log(f"study 1000 cases, two 1-thread processes side by side, repetition {rep + 1} ...")
        pairs.append(study_pair(spec, [out + "-a", out + "-b"]))
    (t1, c1), (t2, c2) = min(runs[1]), min(runs[2])
    tp = min(pairs)
    P("## 1000-case study (`tether study run benches/studies/bench-1k.toml`)\n")
    P("Best of three runs each, interleaved 1 thread, 2 threads, two 1-thread processes side by "
      "side; CPU = user + sys of that run. The last row is the machine's own ceiling for two "
      "busy cores: two processes that share nothing (its wall is the slower one's; its "
      "efficiency is 1-thread wall / pair wall).\n")
    P("| threads | wall | CPU | cases/s | parallel efficiency | all walls |")
    P("|---|---|---|---|---|---|")
    walls = lambda n: ", ".join(f"{w:.2f}" for w, _ in runs[n])
    P(f"| 1 | {t1:.2f} s | {c1:.2f} s | {1000 / t1:.1f} | 1 | {walls(1)} |")
    P(f"| 2 | {t2:.2f} s | {c2:.2f} s | {1000 / t2:.1f} | {t1 / (2 * t2):.3f} | {walls(2)} |")
    P(f"| 2 processes x 1 | {tp:.2f} s | - | {2000 / tp:.1f} | {t1 / tp:.3f} | "
      f"{', '.join(f'{w:.2f}' for w in pairs)} |")
    P("")
    P(f"2-thread efficiency against that ceiling: **{tp / (2 * t2):.3f}** (the runner's own "
      f"overhead; {t1 / (2 * t2):.3f} against one core alone).\n")
    log("criterion: study batch64 + parquet_100k ...")
    st = criterion(["--warm-up-time", "1", "--measurement-time", "5"], pkg="tether-runner", bench="study")
    per_case = st.get("study/batch64", math.nan) / 64
    parquet = st.get("study/parquet_100k", math.nan)
    orch = (t1 - 1000 * per_case) / t1
    share = (f"is **{orch * 100:.2f} %**" if orch >= 0 else
             f"is below this comparison's resolution (the two timings, taken minutes apart, "
             f"differ by {-orch * 100:.1f} % the other way)")
    P(f"Orchestration and Parquet share of the 1-thread study: one case through `run_case` "
      f"{per_case * 1e3:.2f} ms (criterion `study/batch64` / 64), so 1000 cases compute for "
      f"{1000 * per_case:.2f} s of the {t1:.2f} s wall: everything else (thread pool, progress, "
      f"Parquet, manifest) {share}. The Parquet writer alone takes "
      f"{parquet * 1e3:.0f} ms per 100 000 rows (`study/parquet_100k`), i.e. "
      f"**{parquet / 100 / t1 * 100:.3f} %** of this study's wall time.\n")

    # --- The nightly study before and after the default changed to exprk43.
    tmp = tempfile.gettempdir()
    nightly = {
        "default (exprk43, rtol 1e-5)": os.path.join(ROOT, "studies", "nightly.toml"),
        "dopri5, rtol 1e-6 (the default before)": nightly_with(
            {"solver.method": '"dopri5"', "solver.rtol": "1e-6", "solver.atol": "1e-8"},
            os.path.join(tmp, "tether-bench-nightly-dopri5.toml")),
    }
    with open(nightly[next(iter(nightly))]) as f:
        n_nightly = int(re.search(r"^cases = (\d+)", f.read(), re.M).group(1))
    walls = {k: [] for k in nightly}
    for rep in range(1 if a.quick else 2):
        for label, spec_path in nightly.items():
            log(f"nightly study, {label}, 2 threads, repetition {rep + 1} ...")
            walls[label].append(study_run(spec_path, 2, os.path.join(tmp, "tether-bench-nightly"))[0])
    P(f"## Nightly study (`studies/nightly.toml`, {n_nightly} cases, 2 threads), before and after the default changed\n")
    P("Best of the interleaved runs; the rows it gives agree within 1e-4 (docs/model.md §7).\n")
    P("| solver | wall | cases/s | all walls |")
    P("|---|---|---|---|")
    for label, ws in walls.items():
        P(f"| {label} | {min(ws):.1f} s | {n_nightly / min(ws):.0f} | {', '.join(f'{w:.1f}' for w in ws)} |")
    labels = list(walls)
    P(f"\nSpeed-up of the default: **{min(walls[labels[1]]) / min(walls[labels[0]]):.2f}×**.\n")
    shutil.rmtree(os.path.join(tmp, "tether-bench-nightly"), ignore_errors=True)

    # --- Peak RSS.
    P("## Peak RSS as a study grows (`/usr/bin/time -v`, 2 threads; cases are the first 600 s of a retrieval)\n")
    P("| cases | wall | peak RSS |")
    P("|---|---|---|")
    sizes = [1000] if a.quick else [1000, 100000]
    rss = {}
    for n in sizes:
        log(f"study mem-{n} ...")
        o = os.path.join(tempfile.gettempdir(), f"tether-bench-mem-{n}")
        shutil.rmtree(o, ignore_errors=True)
        kib, wall = maxrss_kib(study_cmd(f"benches/studies/mem-{n}.toml", 2, o))
        rss[n] = kib
        shutil.rmtree(o, ignore_errors=True)
        P(f"| {n} | {wall:.1f} s | {kib / 1024:.1f} MiB |")
    if len(rss) == 2:
        ratio = rss[100000] / rss[1000]
        verdict = "within" if ratio <= 1.1 else "**over**"
        P(f"\nRatio 100k / 1k: **{ratio:.2f}** ({verdict} the 1.1 target)")
    P("")
    P(f"Load average after the run: {', '.join(f'{x:.2f}' for x in os.getloadavg())}; busiest "
      f"processes: {'; '.join(load_snapshot()[1])}; total "
      f"{time.time() - t_start:.0f} s.")
    print("\n".join(md))


if __name__ == "__main__":
    main()
