"""quadctl.run, compare, sweep, campaign, check and presets: round trips, frame types, the same
bytes as the CLI, and quadctl's errors as Python exceptions."""

import json
import signal
import subprocess
import threading
import _thread
import time
import tomllib

import numpy as np
import pandas as pd
import polars as pl
import pyarrow as pa
import pytest

import quadctl
from conftest import SHORT


def cli_set(d):
    out = []
    for k, v in d.items():
        out += ["--set", f"{k}={json.dumps(v)}"]
    return out


def test_presets_lists_what_is_built_in():
    p = quadctl.presets()
    assert {"xian2015", "figure8"} <= set(p["scenarios"])
    assert "robustness-paper" in p["campaigns"]
    assert {"xian2015", "crazyflie2", "hummingbird"} <= set(p["vehicles"])
    assert "[vehicle]" in quadctl.show("vehicle:crazyflie2")
    assert "[controller]" in quadctl.show("xian2015")


def test_run_returns_columns_frames_summary_and_outcome():
    r = quadctl.run("xian2015", set=SHORT)
    assert r.outcome.completed and r.outcome.guard is None and bool(r.outcome)
    assert r.outcome.steps == 15000
    ts = r.timeseries
    assert isinstance(ts, pa.Table)
    assert ts.column_names == r.columns and ts.column_names[0] == "t"
    assert all(f.type == pa.float64() for f in ts.schema)
    assert ts.num_rows == len(r["t"]) and r["t"][-1] == pytest.approx(1.5)
    # Zero-copy: the Arrow column is the numpy array's memory.
    assert ts.column("e0").chunk(0).buffers()[1].address == r["e0"].ctypes.data
    assert not r["e0"].flags.writeable
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == r.columns
    assert df["e0"].dtype == np.float64 and np.array_equal(df["e0"].to_numpy(), r["e0"])
    pf = r.to_polars()
    assert isinstance(pf, pl.DataFrame) and pf.schema["e0"] == pl.Float64
    assert np.array_equal(pf["tau1"].to_numpy(), r["tau1"])
    m = r.metrics
    assert r.summary["scenario"] == "xian2015" and m["completed"] is True
    assert m["steps"] == 15000 and "scenario" not in m and r.summary["steps"] == 15000
    with pytest.raises(KeyError, match="no column `nope`"):
        r["nope"]
    assert "completed" in repr(r)


def test_resolved_toml_flies_the_same_run_and_a_dict_is_a_scenario():
    a = quadctl.run("xian2015", set=SHORT)
    sc = tomllib.loads(a.resolved)
    b = quadctl.run(sc)
    assert a.columns == b.columns
    for c in a.columns:
        assert np.array_equal(a[c], b[c], equal_nan=True), c
    # The list form of `set` (TOML values, as --set) is the same override.
    c = quadctl.run("xian2015", set=[f"{k}={json.dumps(v)}" for k, v in SHORT.items()])
    assert np.array_equal(a["u"], c["u"])


def test_run_writes_the_cli_files_byte_for_byte(tmp_path, cli):
    py_out, cli_out = tmp_path / "py", tmp_path / "cli"
    quadctl.run("xian2015", set=SHORT, out=py_out)
    subprocess.run(
        [cli, "run", "xian2015", "--out", str(cli_out), *cli_set(SHORT)],
        check=True,
        capture_output=True,
    )
    assert (py_out / "timeseries.csv").read_bytes() == (cli_out / "timeseries.csv").read_bytes()
    # resolved.toml: the same but its first line, a comment naming the output directory.
    py_res = (py_out / "resolved.toml").read_text().splitlines(keepends=True)
    cli_res = (cli_out / "resolved.toml").read_text().splitlines(keepends=True)
    assert py_res[0].startswith("# resolved by quadctl") and str(py_out) in py_res[0]
    assert py_res[1:] == cli_res[1:]
    a = json.loads((py_out / "summary.json").read_text())
    b = json.loads((cli_out / "summary.json").read_text())
    # The one measured number: the wall time of the integration.
    assert a.pop("integrate_seconds") > 0
    b.pop("integrate_seconds")
    assert a == b


def test_run_on_a_vehicle_matches_the_cli(tmp_path, cli):
    s = {"sim.t_final_s": 1.0, "metrics.steady_window_s": [0.5, 1.0]}
    r = quadctl.run("xian2015", set=s, vehicle="crazyflie2", out=tmp_path / "py")
    subprocess.run(
        [cli, "run", "xian2015", "--vehicle", "crazyflie2", "--out", str(tmp_path / "cli"), *cli_set(s)],
        check=True,
        capture_output=True,
    )
    assert (tmp_path / "py" / "timeseries.csv").read_bytes() == (
        tmp_path / "cli" / "timeseries.csv"
    ).read_bytes()
    assert r.outcome.completed


def test_a_guard_stop_is_an_outcome_not_an_exception():
    huge = {"kind": "sinusoid", "amplitude": 1e300, "freq_rad_s": 1.0}
    r = quadctl.run("xian2015", set={**SHORT, "disturbance.force_z_n": huge})
    assert not r.outcome.completed
    assert r.outcome.guard == "diverged" and "diverged" in r.outcome.failure
    assert r.outcome.t_end_s < 0.01
    assert r.summary["completed"] is False


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"scenario": "no-such-preset"}, "neither a scenario preset"),
        # The CLI's message, did-you-mean included (one front end for both).
        ({"scenario": "xian2051"}, "neither a scenario preset .*; did you mean `xian2015`"),
        ({"scenario": "xian2015", "vehicle": "crazyflie"}, "did you mean `crazyflie2`"),
        ({"scenario": "xian2015", "set": {"sim.step_s": -1.0}}, "sim.step_s"),
        ({"scenario": "xian2015", "set": {"sim.nope": 1.0}}, "nope"),
        ({"scenario": "xian2015", "set": {"sim.step_s": object()}}, "not a TOML value"),
        ({"scenario": "xian2015", "set": "sim.step_s=1"}, "not one str"),
        ({"scenario": 42}, "not a int"),
        ({"scenario": "xian2015", "vehicle": "no-such-vehicle"}, "vehicle"),
        ({"scenario": "xian2015", "vehicle_scaling": "bent"}, "vehicle_scaling"),
        # Whole tables missing are named as such (issue 16), not serde's first "missing field".
        ({"scenario": {"sim": {"step_s": 1e-4}}}, "has no `name`, `plant`"),
    ],
)
def test_bad_input_is_a_config_error_naming_it(kwargs, match):
    sc = kwargs.pop("scenario")
    with pytest.raises(quadctl.ConfigError, match=match) as e:
        quadctl.run(sc, **kwargs)
    assert isinstance(e.value, ValueError) and isinstance(e.value, quadctl.QuadctlError)


def test_a_misspelt_campaign_gets_the_clis_did_you_mean():
    # One front end (`quadctl_sim::front::load_campaign`) for the CLI and Python.
    with pytest.raises(quadctl.ConfigError, match="neither a campaign preset .*did you mean `robustness-paper`"):
        quadctl.campaign("robustnes-paper")


def test_a_campaign_too_large_to_hold_is_refused_before_it_runs(monkeypatch):
    # Its rows come back whole: bounded by QUADCTL_MAX_RECORD_MB, as the CLI's final outputs.
    monkeypatch.setenv("QUADCTL_MAX_RECORD_MB", "1")
    with pytest.raises(quadctl.ConfigError, match="hold every run's row"):
        quadctl.campaign("robustness-paper", runs=1000)


def test_output_error_when_the_directory_cannot_be_made(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(quadctl.OutputError, match="cannot create output directory"):
        quadctl.run("xian2015", set={"sim.t_final_s": 0.01, "metrics.steady_window_s": [0.0, 0.01]},
                    out=blocker / "sub")


def test_compare_is_a_frame_of_every_controller_on_the_same_scenario():
    s = {"sim.t_final_s": 1.0, "metrics.steady_window_s": [0.5, 1.0]}
    df = quadctl.compare("xian2015", set=s)
    assert isinstance(df, pd.DataFrame)
    assert list(df["controller"])[:1] == ["xian2015-ofb"]
    assert {"pd-fullstate", "geometric-so3", "rise-fullstate"} <= set(df["controller"])
    assert df["completed"].all() and df["ev_norm_rms_window"].dtype == np.float64
    # Each row is that controller's run: the paper's law's row is quadctl.run's summary.
    one = quadctl.run("xian2015", set=s).metrics
    row = df[df["controller"] == "xian2015-ofb"].iloc[0]
    assert row["ev_norm_rms_window"] == one["ev_norm_rms_window"]
    assert dict(df[df["controller"] == "xian2015-ofb"].iloc[0][["measures"]])["measures"] == "OutputOnly"
    pf = quadctl.compare("xian2015", controllers=["pd-fullstate"], set=s, frame="polars")
    assert isinstance(pf, pl.DataFrame) and pf.height == 1
    # One name is one controller, not its characters.
    one_name = quadctl.compare("xian2015", controllers="pd-fullstate", set=s)
    assert list(one_name["controller"]) == ["pd-fullstate"]
    with pytest.raises(quadctl.ConfigError, match="unknown controller"):
        quadctl.compare("xian2015", controllers=["bogus"], set=s)
    # A gain of the scenario's law that no compared controller flies changed nothing: refused.
    with pytest.raises(quadctl.ConfigError, match="none of the compared controllers"):
        quadctl.compare("xian2015", controllers=["pd-fullstate"], set={**s, "controller.k2": 99})


def test_sweep_rows_are_the_runs_of_each_value():
    s = {"sim.t_final_s": 1.0, "metrics.steady_window_s": [0.5, 1.0]}
    df = quadctl.sweep("xian2015", "controller.k2", [10.0, 40.0], set=s)
    assert len(df) == 2 and df["completed"].all()
    for i, k in enumerate([10.0, 40.0]):
        one = quadctl.run("xian2015", set={**s, "controller.k2": k}).metrics
        assert df["ev_norm_rms_window"][i] == one["ev_norm_rms_window"]


def test_check_reports_the_gain_conditions():
    rows = quadctl.check("xian2015")
    assert rows and all({"name", "holds", "margin", "bound"} <= set(r) for r in rows)
    assert all(isinstance(r["holds"], bool) for r in rows)


def test_campaign_rows_equal_runs_csv(tmp_path, cli):
    df = quadctl.campaign("robustness-paper", runs=6)
    subprocess.run(
        [cli, "campaign", "robustness-paper", "--runs", "6", "--out", str(tmp_path / "c")],
        check=True,
        capture_output=True,
    )
    ref = pd.read_csv(tmp_path / "c" / "runs.csv", keep_default_na=False, na_values=[""])
    assert list(df.columns) == list(ref.columns)
    assert df.attrs["planned"] == 6 and df.attrs["wall_seconds"] > 0
    assert df["run"].dtype == np.uint64
    for c in ref.columns:
        a, b = df[c].to_numpy(), ref[c].to_numpy()
        if a.dtype.kind == "f":
            assert np.array_equal(a, b.astype(float), equal_nan=True), c
        elif a.dtype.kind in "ub":
            assert np.array_equal(a.astype(np.int64), b.astype(np.int64)), c
        else:
            assert [x or "" for x in a] == ["" if (isinstance(x, float) and np.isnan(x)) else str(x) for x in b], c
    arrow = quadctl.campaign("robustness-paper", runs=6, frame="arrow", engine="scalar")
    assert isinstance(arrow, pa.Table) and arrow.schema.metadata[b"planned"] == b"6"
    assert np.array_equal(arrow.column("run").to_numpy(), df["run"].to_numpy())


def test_ctrl_c_stops_a_campaign_with_the_finished_rows():
    # Python turns SIGINT into KeyboardInterrupt only if it was not ignored when the interpreter
    # started; a background job of a non-interactive shell (`scripts/test.sh &`) inherits it
    # ignored, and `interrupt_main` then does nothing. The handler is put in place here.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, _thread.interrupt_main)
    timer.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(quadctl.Interrupted) as e:
            quadctl.campaign("robustness-paper", runs=200_000, threads=2)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert isinstance(e.value, KeyboardInterrupt)
    assert time.perf_counter() - t0 < 30.0
    part = e.value.partial
    assert isinstance(part, pd.DataFrame) and 0 < len(part) < 200_000
    assert part.attrs["planned"] == 200_000
    assert "stopped after" in str(e.value)
