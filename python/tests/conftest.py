"""Shared helpers: the CLI binary (``QUADCTL``, default ``target/release/quadctl``) for the
tests that compare the package with ``quadctl`` itself."""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
QUADCTL = os.environ.get("QUADCTL", str(ROOT / "target" / "release" / "quadctl"))

#: The paper's scenario, cut short: 1.5 s of the 1e-4 s RK4 steps.
SHORT = {"sim.t_final_s": 1.5, "metrics.steady_window_s": [1.0, 1.5], "metrics.settle_after_s": 1.0}


@pytest.fixture
def cli():
    if not Path(QUADCTL).exists():
        pytest.fail(f"the quadctl binary is not at {QUADCTL} (set QUADCTL or cargo build --release -p quadctl)")
    return QUADCTL
