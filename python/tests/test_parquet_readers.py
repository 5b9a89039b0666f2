"""runs.parquet and runs.csv of `quadctl campaign` open in pyarrow, pandas and polars, with unique
column names, real types and quadctl's metadata.

    python3 -m venv .venv && .venv/bin/pip install -r python/requirements-test.txt
    cargo build --release -p quadctl
    QUADCTL=target/release/quadctl .venv/bin/python -m pytest -q python/tests

Without pytest: `.venv/bin/python python/tests/test_parquet_readers.py`.
"""

import csv
import json
import os
import subprocess
import tempfile
from pathlib import Path

import pandas as pd
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[2]
QUADCTL = os.environ.get("QUADCTL", str(ROOT / "target" / "release" / "quadctl"))
TYPES = {
    "run": "uint64",
    "outcome": "string",
    "failure": "string",
    "failure_guard": "string",
    "completed": "bool",
    "started": "bool",
    "steps": "uint64",
}

_dir = None


def campaign_dir() -> Path:
    """Runs 0..100 of roa-attitude once (tracked runs, runs rejected before t = 0, runs a guard
    stopped in flight)."""
    global _dir
    if _dir is None:
        _dir = Path(tempfile.mkdtemp(prefix="quadctl-py-")) / "roa"
        subprocess.run(
            [QUADCTL, "campaign", "roa-attitude", "--runs", "100", "--out", str(_dir)],
            check=True,
            capture_output=True,
        )
    return _dir


def csv_rows():
    with open(campaign_dir() / "runs.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_pyarrow_reads_typed_unique_columns_and_metadata():
    t = pq.read_table(campaign_dir() / "runs.parquet")
    names = t.schema.names
    assert len(names) == len(set(names)), names
    for f in t.schema:
        assert str(f.type) == TYPES.get(f.name, "double"), (f.name, f.type)
    rows = csv_rows()
    assert t.num_rows == len(rows) == 100
    assert names == list(rows[0].keys())
    # No message is null, not "" nor NaN; the rest are the CSV's strings and booleans.
    failure = t.column("failure").to_pylist()
    assert [x is None for x in failure] == [r["failure"] == "" for r in rows]
    assert [x or "" for x in failure] == [r["failure"] for r in rows]
    started = t.column("started").to_pylist()
    assert started == [r["started"] == "true" for r in rows]
    assert not all(started) and any(started)
    assert t.column("completed").to_pylist() == [r["completed"] == "true" for r in rows]
    guard = t.column("failure_guard").to_pylist()
    assert [g or "" for g in guard] == [r["failure_guard"] for r in rows]
    assert {g for g, s in zip(guard, started) if not s} <= {"tilt_singular", "attitude_barrier"}

    meta = pq.read_metadata(campaign_dir() / "runs.parquet").metadata
    assert meta[b"quadctl.campaign"] == b"roa-attitude"
    assert meta[b"quadctl.seed"] == b"180"
    assert meta[b"quadctl.base"] == b"xian2015"
    assert meta[b"quadctl.version"]
    units = json.loads(meta[b"quadctl.units"])
    assert units["t_end_s"] == "s" and units["param.attitude_angle_deg"] == "deg"
    assert t.schema.metadata[b"quadctl.seed"] == b"180"
    assert t.schema.field("ez_rms_window_m").metadata == {b"unit": b"m"}
    col = pq.ParquetFile(campaign_dir() / "runs.parquet").metadata.row_group(0).column(5)
    assert col.compression == "SNAPPY"


def test_pandas_reads_parquet_and_csv_alike():
    d = pd.read_parquet(campaign_dir() / "runs.parquet")
    assert d.columns.is_unique
    assert d["completed"].dtype == bool and d["started"].dtype == bool
    assert d["steps"].dtype == "uint64" and d["run"].dtype == "uint64"
    assert pd.api.types.is_string_dtype(d["failure"])
    assert pd.api.types.is_string_dtype(d["failure_guard"])
    assert d["ev_norm_rms_window"].dtype == "float64"
    # runs.csv: the same unique names (pandas would rename a duplicate `x` to `x.1`) and booleans.
    c = pd.read_csv(campaign_dir() / "runs.csv")
    assert list(c.columns) == list(d.columns)
    assert c["completed"].dtype == bool and c["started"].dtype == bool
    assert (c["completed"] == d["completed"]).all()
    assert d["failure"].isna().sum() == c["failure"].isna().sum() > 0
    # The rates of summary.json, recomputed from the table.
    s = json.loads((campaign_dir() / "summary.json").read_text())
    flown = d[d["started"]]
    assert s["runs_started"] == len(flown) and s["runs_rejected"] == len(d) - len(flown)
    assert s["success_rate_started"] == (flown["outcome"] == "tracked").sum() / len(flown)


def test_polars_reads_typed_columns():
    q = pl.read_parquet(campaign_dir() / "runs.parquet")
    assert q.schema["run"] == pl.UInt64 and q.schema["steps"] == pl.UInt64
    assert q.schema["completed"] == pl.Boolean and q.schema["started"] == pl.Boolean
    assert q.schema["failure"] == pl.String and q.schema["failure_guard"] == pl.String
    assert q.schema["ev_norm_rms_window"] == pl.Float64
    assert q["failure"].null_count() == sum(r["failure"] == "" for r in csv_rows())
    rejected = q.filter(~pl.col("started"))
    assert rejected.height > 0 and (rejected["steps"] == 0).all()
    assert not rejected["completed"].any()


if __name__ == "__main__":
    for name, f in list(globals().items()):
        if name.startswith("test_"):
            f()
            print("ok", name)
    print("pyarrow", pa.__version__, "pandas", pd.__version__, "polars", pl.__version__)
