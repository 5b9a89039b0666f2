"""quadctl from Python against the CLI: the integration time of `xian2015` and the wall time of
a 1,000-run campaign (medians of `n`, alternating). Run from the repository root:

    QUADCTL=target/release/quadctl python scripts/bench_python.py [n]
"""

import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

import quadctl

cli = os.environ.get("QUADCTL", "target/release/quadctl")
n = int(sys.argv[1]) if len(sys.argv) > 1 else 5
py_run, cli_run, py_camp, cli_camp = [], [], [], []
with tempfile.TemporaryDirectory() as d:
    for i in range(n):
        py_run.append(quadctl.run("xian2015").integrate_seconds)
        out = subprocess.run([cli, "run", "xian2015", "--out", f"{d}/r{i}"], capture_output=True, text=True, check=True)
        cli_run.append(float(re.search(r"integrated in ([0-9.]+) s", out.stdout + out.stderr).group(1)))
        t0 = time.perf_counter()
        quadctl.campaign("robustness-paper", runs=1000, threads=2)
        py_camp.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        subprocess.run([cli, "campaign", "robustness-paper", "--runs", "1000", "--threads", "2", "--out", f"{d}/c{i}"],
                       capture_output=True, check=True)
        cli_camp.append(time.perf_counter() - t0)
m = statistics.median
print(json.dumps({
    "run_integrate_s": {"python": m(py_run), "cli": m(cli_run), "ratio": m(py_run) / m(cli_run)},
    "campaign_1000_wall_s": {"python": m(py_camp), "cli": m(cli_camp), "ratio": m(py_camp) / m(cli_camp)},
    "samples": n,
}, indent=1))
