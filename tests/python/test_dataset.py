"""A study dataset read by the real pyarrow, Polars and DuckDB.

Runs the `tether` binary (``$TETHER_BIN``, else ``target/release/tether``) on a small sweep
with sampled inputs, a part-file size that splits it into several files, and cases that fail
(out-of-range draws, a tiny step budget), then checks that each library reads ``cases/`` as
one dataset with the expected rows, columns, types and nulls, that the three agree, and that
``trajectories/`` and the provenance metadata are readable.
"""

from __future__ import annotations

import os
import pathlib
import subprocess

import duckdb
import polars as pl
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

SPEC = """
[study]
name = "pyread"
description = "dataset-reader test"
seed = 3
design = "monte_carlo"
replicates = 6
cases_per_part = 5

[base.set]
"initial.length_m" = 10000.0
"events.time_limit_s" = 4000.0

[sweep]
"thrusters.axial" = [true, false]

[sample]
"initial.alpha_rad" = { dist = "normal", mean = -0.1, std = 0.03 }
"tether.modes" = { dist = "choice", values = [2, 3] }
"solver.method" = { dist = "choice", values = ["dopri5", "dop853"] }
"solver.max_steps" = { dist = "choice", values = [15, 1000000], weights = [1, 2] }
"thrusters.inplane_threshold_rad" = { dist = "normal", mean = -0.03, std = 0.05, on_invalid = "fail" }

[trajectories]
first = 3
sample_interval_s = 200
"""

N = 12
INPUTS = {
    "thrusters__axial": "bool",
    "initial__alpha_rad": "double",
    "solver__max_steps": "int64",
    "solver__method": "string",
    "tether__modes": "int64",
    "thrusters__inplane_threshold_rad": "double",
}
OUTPUTS = [
    "outcome", "slack", "slack_time_s", "slack_length_m", "retrieval_time_s", "end_time_s",
    "final_length_m", "total_impulse_n_s", "impulse_inplane_n_s", "impulse_outofplane_n_s",
    "impulse_axial_n_s", "min_tension_n", "max_tension_n", "max_abs_alpha_rad", "max_abs_beta_rad",
    "max_length_m", "min_satellite_altitude_m", "tether_end_count", "first_tether_end_s",
    "first_fire_inplane_s", "first_fire_outofplane_s", "first_fire_axial_s", "axial_on_length_m",
    "steps", "rejected_steps", "rhs_evals", "error",
]


def tether_bin() -> str:
    path = os.environ.get("TETHER_BIN") or str(ROOT / "target" / "release" / "tether")
    if not os.access(path, os.X_OK):
        pytest.fail(f"tether binary not found at {path}: build it (cargo build --release -p tether-runner) or set TETHER_BIN")
    return path


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> pathlib.Path:
    tmp = tmp_path_factory.mktemp("study")
    spec = tmp / "pyread.toml"
    spec.write_text(SPEC)
    out = tmp / "out"
    subprocess.run([tether_bin(), "study", "run", str(spec), "--out", str(out), "--threads", "2", "--quiet"], check=True)
    return out


def test_pyarrow_reads_cases_as_one_dataset(dataset):
    files = sorted((dataset / "cases").glob("*.parquet"))
    assert len(files) == 3  # 12 cases, 5 per part
    t = ds.dataset(dataset / "cases", format="parquet").to_table()
    assert t.num_rows == N
    names = t.column_names
    assert names[:3] == ["case_id", "cell_id", "replicate"]
    assert names[3:3 + len(INPUTS)] == list(INPUTS)
    assert names[3 + len(INPUTS):] == OUTPUTS
    for col, typ in INPUTS.items():
        assert str(t.schema.field(col).type) == typ, col
    assert sorted(t.column("case_id").to_pylist()) == list(range(N))
    rows = t.to_pylist()
    for r in rows:
        assert r["cell_id"] == r["case_id"] // 6 and r["replicate"] == r["case_id"] % 6
        assert r["thrusters__axial"] == (r["cell_id"] == 0)
        if r["outcome"] != "completed":
            assert r["retrieval_time_s"] is None
        if r["outcome"] == "failed":
            assert r["error"]
        elif r["outcome"] == "timeout":
            # A used-up step or wall-clock budget says which; the time limit needs no text.
            assert r["error"] is None or "budget" in r["error"] or "wall-clock" in r["error"]
        else:
            assert r["error"] is None
        if r["thrusters__inplane_threshold_rad"] > 0:  # out of range: the case cannot start
            assert r["outcome"] == "failed" and r["slack"] is None and r["steps"] is None
    assert any(r["slack"] is None for r in rows), "some case with invalid parameters"
    assert any(
        r["outcome"] == "timeout" and r["error"] and "step budget" in r["error"] for r in rows
    ), "a case that used up its step budget ends as timeout, naming the budget"
    assert any(r["outcome"] != "failed" for r in rows)
    # Common random numbers: replicate k draws the same inputs in both cells.
    by = {(r["cell_id"], r["replicate"]): r for r in rows}
    for k in range(6):
        assert by[(0, k)]["initial__alpha_rad"] == by[(1, k)]["initial__alpha_rad"]
    md = pq.ParquetFile(files[0]).metadata.metadata  # file key-value metadata
    assert md[b"tether.study"] == b"pyread"
    assert len(md[b"tether.spec_sha256"]) == 64
    assert b"[study]" in md[b"tether.study_toml"]


def test_polars_reads_cases_as_one_dataset(dataset):
    df = pl.scan_parquet(str(dataset / "cases")).collect()
    assert df.height == N
    assert df.columns[3 + len(INPUTS):] == OUTPUTS
    assert df.schema["thrusters__axial"] == pl.Boolean
    assert df.schema["tether__modes"] == pl.Int64
    assert df.schema["solver__method"] == pl.String
    assert df["case_id"].n_unique() == N
    ref = ds.dataset(dataset / "cases", format="parquet").to_table()
    for col in OUTPUTS:
        assert df[col].null_count() == ref.column(col).null_count, col
    assert df.filter(pl.col("outcome") != "completed")["retrieval_time_s"].null_count() == df.filter(pl.col("outcome") != "completed").height


def test_duckdb_reads_cases_as_one_dataset(dataset):
    glob = str(dataset / "cases" / "*.parquet")
    con = duckdb.connect()
    n, distinct, failed, null_rt = con.execute(
        "select count(*), count(distinct case_id), count(*) filter (where outcome = 'failed'),"
        " count(*) filter (where retrieval_time_s is null) from read_parquet(?)",
        [glob],
    ).fetchone()
    assert (n, distinct) == (N, N)
    ref = ds.dataset(dataset / "cases", format="parquet").to_table().to_pylist()
    assert failed == sum(r["outcome"] == "failed" for r in ref)
    assert null_rt == sum(r["retrieval_time_s"] is None for r in ref)
    cols = [r[0] for r in con.execute("describe select * from read_parquet(?)", [glob]).fetchall()]
    assert cols[3 + len(INPUTS):] == OUTPUTS
    # The three readers agree on the values.
    s_duck = con.execute("select sum(total_impulse_n_s) from read_parquet(?)", [glob]).fetchone()[0]
    s_pl = pl.scan_parquet(glob).select(pl.col("total_impulse_n_s").sum()).collect().item()
    s_pa = sum(r["total_impulse_n_s"] or 0.0 for r in ref)
    assert s_duck == pytest.approx(s_pa, rel=1e-12) and s_pl == pytest.approx(s_pa, rel=1e-12)


def test_trajectories_long_format(dataset):
    t = ds.dataset(dataset / "trajectories", format="parquet").to_table()
    ids = sorted(set(t.column("case_id").to_pylist()))
    cases = {r["case_id"]: r for r in ds.dataset(dataset / "cases", format="parquet").to_table().to_pylist()}
    started = [i for i in range(3) if cases[i]["steps"] is not None]
    assert ids == started
    assert {"kind", "t_s", "length_m", "alpha_rad", "q1_m", "q3_m"} <= set(t.column_names)
    con = duckdb.connect()
    kinds = {r[0] for r in con.execute("select distinct kind from read_parquet(?)", [str(dataset / "trajectories" / "*.parquet")]).fetchall()}
    assert {"start", "end"} <= kinds
