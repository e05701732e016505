"""`tether study compare --json` and `summarize --json` recomputed with SciPy from the Parquet rows.

Two runs of the demo study (``results/report/demo.toml``): the baseline at a 5 N side-thrust
limit and a candidate at 4 N, so the distributions differ and the p-values are not trivial.
pyarrow reads both datasets; SciPy recomputes, per output column, the KS test
(``ks_2samp``, exact), the k-sample Anderson-Darling statistic (``anderson_ksamp``), Welch's
test and interval (``ttest_ind(equal_var=False)``), the quantile shifts (NumPy's default
quantile is type 7) and, per outcome, the Wilson intervals (``binomtest(...).proportion_ci``)
— checking that the commands feed each estimator the right rows, in the right direction.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import warnings

import numpy as np
import pyarrow.dataset as ds
import pytest
from scipy import stats

ROOT = pathlib.Path(__file__).resolve().parents[2]


def tether(*args: str) -> subprocess.CompletedProcess:
    exe = os.environ.get("TETHER_BIN", str(ROOT / "target" / "release" / "tether"))
    return subprocess.run([exe, *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("compare")
    text = (ROOT / "results" / "report" / "demo.toml").read_text()
    four = text.replace(
        '"initial.length_m" = 30000.0', '"initial.length_m" = 30000.0\n"thrusters.side_limit_n" = 4.0'
    )
    out = []
    for name, spec in (("base", text), ("four", four)):
        (tmp / f"{name}.toml").write_text(spec)
        r = tether("study", "run", str(tmp / f"{name}.toml"), "--out", str(tmp / name), "--quiet")
        assert r.returncode == 0, r.stderr
        out.append(tmp / name)
    return out


class Table:
    """The case rows of a dataset, by column: ``values(c)`` drops the nulls."""

    def __init__(self, d: pathlib.Path):
        self.t = ds.dataset(d / "cases", format="parquet").to_table().sort_by("case_id")

    def __len__(self) -> int:
        return self.t.num_rows

    def values(self, name: str) -> np.ndarray:
        return self.t.column(name).drop_null().to_numpy()

    def outcomes(self) -> np.ndarray:
        return np.array(self.t.column("outcome").to_pylist())


def table(d: pathlib.Path) -> Table:
    return Table(d)


def test_compare_matches_scipy(runs):
    base, four = runs
    r = tether("study", "compare", str(base), str(four), "--json")
    assert r.returncode == 1, r.stderr
    c = json.loads(r.stdout)
    a, b = table(base), table(four)
    checked = 0
    for o in c["outputs"]:
        x, y = a.values(o["output"]), b.values(o["output"])
        assert (o["n_baseline"], o["n_candidate"]) == (len(x), len(y))
        ks = stats.ks_2samp(x, y, method="exact")
        assert o["ks"]["statistic"] == pytest.approx(ks.statistic, abs=1e-15)
        assert o["ks"]["p_value"] == pytest.approx(ks.pvalue, rel=1e-7, abs=1e-14)
        if len(np.unique(np.concatenate([x, y]))) > 1:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ad = stats.anderson_ksamp([x, y])
            assert o["anderson_darling"]["statistic"] == pytest.approx(ad.statistic, rel=1e-9)
        # Welch needs spread; outputs that vary only in the last digits (the final length,
        # 9 m ± 1e-11) are ill-conditioned for any variance formula and are left out.
        spread = lambda v: np.std(v) > 1e-8 * abs(np.mean(v))  # noqa: E731
        if spread(x) and spread(y):
            w = stats.ttest_ind(y, x, equal_var=False)
            ci = w.confidence_interval(0.95)
            assert o["mean_test"]["p_value"] == pytest.approx(w.pvalue, rel=1e-8, abs=1e-300)
            assert o["mean_shift"]["estimate"] == pytest.approx(y.mean() - x.mean(), rel=1e-10, abs=1e-9)
            assert o["mean_shift"]["lower"] == pytest.approx(ci.low, rel=1e-8, abs=1e-9)
            assert o["mean_shift"]["upper"] == pytest.approx(ci.high, rel=1e-8, abs=1e-9)
        for q in o["quantiles"]:
            shift = np.quantile(y, q["p"]) - np.quantile(x, q["p"])
            assert q["estimate"] == pytest.approx(shift, rel=1e-12, abs=1e-9)
        checked += 1
    assert checked >= 10
    imp = next(o for o in c["outputs"] if o["output"] == "total_impulse_n_s")
    assert imp["regressions"], "the 4 N limit must move the impulse"
    for p in c["proportions"]:
        for d, df in (("baseline", a), ("candidate", b)):
            outcome = df.outcomes()
            k = int((outcome != "completed").sum() if p["outcome"] == "not_completed" else (outcome == p["outcome"]).sum())
            ci = stats.binomtest(k, len(df)).proportion_ci(0.95, method="wilson")
            assert p[d]["count"] == k and p[d]["n"] == len(df)
            assert p[d]["lower"] == pytest.approx(max(ci.low, 0.0), abs=1e-12)
            assert p[d]["upper"] == pytest.approx(min(ci.high, 1.0), abs=1e-12)


def test_summarize_matches_scipy(runs):
    base, _ = runs
    r = tether("study", "summarize", str(base), "--json", "--output", "all")
    assert r.returncode == 0, r.stderr
    (g,) = json.loads(r.stdout)["groups"]
    a = table(base)
    for name, s in g["outputs"].items():
        x = a.values(name)
        assert s["n"] == len(x)
        if np.var(x) > 0:
            ci = stats.ttest_1samp(x, 0).confidence_interval(0.95)
            assert s["mean"]["lower"] == pytest.approx(ci.low, rel=1e-9, abs=1e-9)
            assert s["mean"]["upper"] == pytest.approx(ci.high, rel=1e-9, abs=1e-9)
        xs = np.sort(x)
        for q in s["quantiles"]:
            assert q["estimate"] == pytest.approx(np.quantile(x, q["p"]), rel=1e-12, abs=1e-12)
            iv = q["interval"]
            if iv is None:
                # Not attainable: even [x(1), x(n)] covers less than 95 %.
                assert 1 - q["p"] ** len(x) - (1 - q["p"]) ** len(x) < 0.95
                continue
            cov = stats.binom.cdf(iv["upper_rank"] - 1, len(x), q["p"]) - stats.binom.cdf(iv["lower_rank"] - 1, len(x), q["p"])
            assert cov >= 0.95 and iv["coverage"] == pytest.approx(cov, abs=1e-10)
            assert iv["lower"] == xs[iv["lower_rank"] - 1] and iv["upper"] == xs[iv["upper_rank"] - 1]
