"""Type stubs of the Rust extension module (crates/quadctl-py). Use the public API of
``quadctl`` instead; these functions return plain dicts and lists."""

from typing import Any, Mapping, Sequence

import numpy as np
import numpy.typing as npt

__version__: str

def presets() -> dict[str, list[tuple[str, str]]]: ...
def show(name: str) -> str: ...
def resolve(
    scenario_spec: Any,
    set: Mapping[str, Any] | Sequence[str] | None = None,
    vehicle: Any = None,
    vehicle_scaling: str = "similar",
) -> str: ...
def run(
    scenario_spec: Any,
    set: Mapping[str, Any] | Sequence[str] | None = None,
    vehicle: Any = None,
    vehicle_scaling: str = "similar",
    out: str | None = None,
) -> dict[str, Any]: ...
def reference(
    scenario_spec: Any, t: Sequence[float], set: Mapping[str, Any] | Sequence[str] | None = None
) -> dict[str, npt.NDArray[np.float64]]: ...
def check(
    scenario_spec: Any,
    set: Mapping[str, Any] | Sequence[str] | None = None,
    vehicle: Any = None,
    vehicle_scaling: str = "similar",
) -> list[dict[str, Any]]: ...
def compare(
    scenario_spec: Any,
    controllers: Sequence[str] | None = None,
    set: Mapping[str, Any] | Sequence[str] | None = None,
    vehicle: Any = None,
    vehicle_scaling: str = "similar",
) -> list[tuple[str, str, str]]: ...
def sweep(
    scenario_spec: Any,
    key: str,
    values: Sequence[str],
    set: Mapping[str, Any] | Sequence[str] | None = None,
) -> list[tuple[str, str]]: ...
def campaign_run(
    spec: Any,
    runs: int | None = None,
    precision: str = "f64",
    engine: str = "batch",
    threads: int | None = None,
) -> dict[str, Any]: ...

def laws() -> list[dict[str, Any]]: ...

class Law:
    def __init__(
        self,
        controller: str,
        scenario: Any,
        set: Mapping[str, Any] | Sequence[str] | None = None,
        params: Mapping[str, Any] | None = None,
        vehicle: Any = None,
        vehicle_scaling: str = "similar",
        precision: str = "f64",
    ) -> None: ...
    def step(
        self, measurement: Mapping[str, Any], reference: Mapping[str, Any], dt: float
    ) -> tuple[float, npt.NDArray[np.float64]]: ...
    def reset(self) -> None: ...
    @property
    def state(self) -> dict[str, Any] | None: ...
    @property
    def kind(self) -> str: ...
    @property
    def precision(self) -> str: ...
    @property
    def position_loop(self) -> bool: ...
    @property
    def measurement_keys(self) -> list[str]: ...
    @property
    def reference_keys(self) -> list[str]: ...
    @property
    def resolved(self) -> str: ...
    @property
    def ticks(self) -> int: ...
