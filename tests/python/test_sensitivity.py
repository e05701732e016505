"""`tether study sensitivity`, `envelope` and `rank` recomputed independently from the same rows.

Runs the `tether` binary (``$TETHER_BIN``, else ``target/release/tether``) on a small sweep with
sampled inputs, reads ``cases/`` with pyarrow, and checks against SciPy/NumPy: Spearman ρ and
its p-value (``scipy.stats.spearmanr``), PRCC (rank regression residuals by NumPy least
squares), the Wilson interval of each envelope bin (``binomtest(...).proportion_ci("wilson")``)
and rank's paired difference with its t interval (``ttest_rel(...).confidence_interval``).
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import numpy as np
import pyarrow.dataset as ds
import pytest
from scipy import stats

ROOT = pathlib.Path(__file__).resolve().parents[2]

SPEC = """
[study]
name = "pysens"
seed = 9
design = "monte_carlo"
replicates = 30

[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 3000.0

[sweep]
"thrusters.inplane_threshold_rad" = [-0.35, -0.45]

[sample]
"initial.alpha_rad" = { dist = "truncated_normal", mean = -0.4, std = 0.1, lo = -0.6, hi = -0.2 }
"initial.beta_rad" = { dist = "uniform", lo = 0.2, hi = 0.5 }
"environment.density_scale" = { dist = "lognormal", mu = 0.0, sigma = 0.4 }
"""

INPUTS = [
    "environment__density_scale",
    "initial__alpha_rad",
    "initial__beta_rad",
    "thrusters__inplane_threshold_rad",
]


def tether_bin() -> str:
    path = os.environ.get("TETHER_BIN") or str(ROOT / "target" / "release" / "tether")
    if not os.path.exists(path):
        pytest.fail(f"tether binary not found at {path}: build it or set TETHER_BIN")
    return path


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> pathlib.Path:
    tmp = tmp_path_factory.mktemp("sens")
    spec = tmp / "spec.toml"
    spec.write_text(SPEC)
    out = tmp / "out"
    subprocess.run([tether_bin(), "study", "run", str(spec), "--out", str(out), "--quiet"], check=True)
    return out


def study_json(*args: str) -> object:
    r = subprocess.run([tether_bin(), "study", *args, "--json"], check=True, capture_output=True, text=True)
    return json.loads(r.stdout)


def rows(dataset: pathlib.Path):
    return ds.dataset(dataset / "cases", format="parquet").to_table().sort_by("case_id").to_pydict()


def prcc_numpy(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    rx = np.column_stack([stats.rankdata(c) for c in x.T])
    ry = stats.rankdata(y)
    out = []
    for j in range(rx.shape[1]):
        others = np.column_stack([np.ones(len(ry)), np.delete(rx, j, axis=1)])
        ex = rx[:, j] - others @ np.linalg.lstsq(others, rx[:, j], rcond=None)[0]
        ey = ry - others @ np.linalg.lstsq(others, ry, rcond=None)[0]
        out.append(np.corrcoef(ex, ey)[0, 1])
    return np.array(out)


def test_spearman_and_prcc_match_scipy_and_numpy(dataset):
    got = study_json("sensitivity", str(dataset), "--output", "total_impulse_n_s")[0]
    assert [e["input"].replace(".", "__") for e in got["inputs"]] == INPUTS
    t = rows(dataset)
    y = np.array(t["total_impulse_n_s"], dtype=float)
    x = np.column_stack([np.array(t[c], dtype=float) for c in INPUTS])
    assert got["n"] == len(y) == 60
    want_prcc = prcc_numpy(x, y)
    for j, e in enumerate(got["inputs"]):
        s = stats.spearmanr(x[:, j], y)
        assert e["spearman"]["coefficient"]["estimate"] == pytest.approx(s.statistic, abs=1e-12)
        assert e["spearman"]["p_value"] == pytest.approx(s.pvalue, rel=1e-8, abs=1e-300)
        assert e["prcc"]["coefficient"]["estimate"] == pytest.approx(want_prcc[j], abs=1e-10)


def test_envelope_bins_have_scipy_wilson_intervals(dataset):
    env = study_json("envelope", str(dataset), "--x", "initial.alpha_rad", "--bins", "4", "--event", "max_abs_alpha_rad > 0.45")
    t = rows(dataset)
    a = np.array(t["initial__alpha_rad"], dtype=float)
    big = np.array([v is not None and v > 0.45 for v in t["max_abs_alpha_rad"]])
    edges = np.array(env["x"]["edges"])
    assert edges[0] == a.min() and edges[-1] == a.max()
    for b in env["bins"]:
        lo, hi = edges[b["ix"]], edges[b["ix"] + 1]
        inside = (a >= lo) & ((a < hi) | ((b["ix"] == 3) & (a <= hi)))
        n = int(inside.sum())
        k = int((big & inside).sum())
        assert (b["n"], b["events"]) == (n, k)
        if n:
            ci = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
            assert b["probability"]["lower"] == pytest.approx(ci.low, abs=1e-12)
            assert b["probability"]["upper"] == pytest.approx(ci.high, abs=1e-12)


def test_rank_paired_difference_matches_ttest_rel(dataset):
    r = study_json("rank", str(dataset), "--minimize", "total_impulse_n_s", "--baseline", "0")
    t = rows(dataset)
    cell = np.array(t["cell_id"])
    imp = np.array(t["total_impulse_n_s"], dtype=float)
    (one,) = [c for c in r["cells"] if c["cell"] == 1]
    a, b = imp[cell == 1], imp[cell == 0]  # rows sorted by case id: replicate order in each cell
    res = stats.ttest_rel(a, b)
    # Only two cells: the best of m = 1 comparison is not adjusted.
    assert one["vs_baseline"]["comparisons"] == 1
    ci = res.confidence_interval(0.95)
    d = one["vs_baseline"]["difference"]
    assert d["estimate"] == pytest.approx(float(np.mean(a - b)), rel=1e-12)
    assert d["lower"] == pytest.approx(ci.low, rel=1e-9)
    assert d["upper"] == pytest.approx(ci.high, rel=1e-9)
    assert one["vs_baseline"]["p_value"] == pytest.approx(res.pvalue, rel=1e-8)
