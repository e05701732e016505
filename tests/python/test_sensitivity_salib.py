"""SALib computes the same Sobol' indices as `tether study sensitivity` from the same rows.

Runs a small `design = "saltelli"` study with the `tether` binary (``$TETHER_BIN``, else
``target/release/tether``), reads its rows with pyarrow, checks that they follow SALib's
``calc_second_order=False`` layout (row j(k+2)+1+i is row j(k+2) with column i from row
j(k+2)+k+1), and passes the outputs in row order to ``SALib.analyze.sobol.analyze``: the
first-order and total estimates agree with tether's (the same Saltelli-2010 and Jansen
estimators) to rounding, and each lies within SALib's own bootstrap interval of tether's.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import numpy as np
import pyarrow.dataset as ds
import pytest
from SALib.analyze import sobol

ROOT = pathlib.Path(__file__).resolve().parents[2]

K = 2
N = 64
SPEC = f"""
[study]
name = "pysalib"
seed = 21
design = "saltelli"
cases = {N * (K + 2)}

[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 3000.0

[sample]
"initial.alpha_rad" = {{ dist = "uniform", lo = -0.6, hi = -0.2 }}
"initial.beta_rad" = {{ dist = "uniform", lo = 0.2, hi = 0.5 }}
"""
NAMES = ["initial__alpha_rad", "initial__beta_rad"]


def tether_bin() -> str:
    path = os.environ.get("TETHER_BIN") or str(ROOT / "target" / "release" / "tether")
    if not os.path.exists(path):
        pytest.fail(f"tether binary not found at {path}: build it or set TETHER_BIN")
    return path


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> pathlib.Path:
    tmp = tmp_path_factory.mktemp("salib")
    spec = tmp / "spec.toml"
    spec.write_text(SPEC)
    out = tmp / "out"
    subprocess.run([tether_bin(), "study", "run", str(spec), "--out", str(out), "--quiet"], check=True)
    return out


def test_rows_follow_the_salib_layout(dataset):
    t = ds.dataset(dataset / "cases", format="parquet").to_table().sort_by("case_id").to_pydict()
    x = np.column_stack([np.array(t[c], dtype=float) for c in NAMES])
    assert x.shape == (N * (K + 2), K)
    for j in range(N):
        a, b = x[j * (K + 2)], x[j * (K + 2) + K + 1]
        for i in range(K):
            ab = x[j * (K + 2) + 1 + i]
            want = a.copy()
            want[i] = b[i]
            assert np.array_equal(ab, want), (j, i)


def test_salib_gives_the_same_indices(dataset):
    r = subprocess.run(
        [tether_bin(), "study", "sensitivity", str(dataset), "--output", "total_impulse_n_s", "--json"],
        check=True, capture_output=True, text=True,
    )
    ours = json.loads(r.stdout)["sobol"][0]
    t = ds.dataset(dataset / "cases", format="parquet").to_table().sort_by("case_id").to_pydict()
    y = np.array(t["total_impulse_n_s"], dtype=float)
    problem = {"num_vars": K, "names": NAMES, "bounds": [[-0.6, -0.2], [0.2, 0.5]]}
    si = sobol.analyze(problem, y, calc_second_order=False, num_resamples=1000, conf_level=0.95, seed=1)
    for i, (_, idx) in enumerate(ours["indices"]):
        s1, st = idx["first_order"], idx["total"]
        assert s1["estimate"] == pytest.approx(si["S1"][i], abs=1e-9)
        assert st["estimate"] == pytest.approx(si["ST"][i], abs=1e-9)
        # Different resampling streams: each half-width within 25 % of SALib's.
        assert (s1["upper"] - s1["lower"]) / 2 == pytest.approx(si["S1_conf"][i], rel=0.25)
        assert (st["upper"] - st["lower"]) / 2 == pytest.approx(si["ST_conf"][i], rel=0.25)
