"""quadctl from Python: robust quadrotor control after Xian, Diao, Zhao and Zhang.

The work stays in Rust (``quadctl._native``); the GIL is released while it computes.

* :func:`run` flies a scenario (a preset name, a TOML file or a dict) and returns a :class:`Run`:
  ``.timeseries`` (a pyarrow Table, zero-copy over the recorded columns), ``.to_pandas()``,
  ``.to_polars()``, ``.summary`` (``summary.json`` as a dict), ``.resolved`` (the TOML flown),
  ``.outcome`` (completed, or the guard that stopped it).
* :func:`compare`, :func:`sweep`, :func:`campaign` return one row per run as a DataFrame;
  :func:`check` the paper's gain conditions; :func:`presets` what is built in.
* :class:`Xian2015Ofb` and the baselines step one tick at a time inside another simulator;
  :mod:`quadctl.rotorpy` wraps the paper's law for RotorPy.

Conventions: SI units; the world frame is z up; quaternions are **scalar first** ``[w, x, y, z]``
and map **world → body** (the paper's ``R(q)`` of (3)); :func:`from_xyzw` and :func:`to_xyzw`
convert from and to the scalar-last body → world quaternions of RotorPy, SciPy and rerun
(the same numbers reordered: see :mod:`quadctl.quaternion`).

>>> import quadctl
>>> r = quadctl.run("xian2015", set={"sim.t_final_s": 1.0,
...                                  "metrics.steady_window_s": [0.5, 1.0]})
>>> r.outcome.completed
True
>>> r.timeseries.num_columns > 20
True
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence, Union

import numpy as np

from . import _native
from .errors import (
    ConfigError,
    GuardError,
    InputError,
    Interrupted,
    OutputError,
    QuadctlError,
)
from .quaternion import from_xyzw, to_xyzw

__version__ = _native.__version__

__all__ = [
    "run",
    "Run",
    "Outcome",
    "compare",
    "sweep",
    "campaign",
    "check",
    "presets",
    "show",
    "resolve",
    "reference",
    "Law",
    "LAWS",
    "from_xyzw",
    "to_xyzw",
    "QuadctlError",
    "ConfigError",
    "InputError",
    "GuardError",
    "OutputError",
    "Interrupted",
]

#: A scenario: a preset name (``quadctl.presets()["scenarios"]``), a TOML file path, or a dict
#: with the TOML's tables.
Scenario = Union[str, "os.PathLike[str]", Mapping[str, Any]]
#: Overrides: ``{"key.path": value}`` (Python values) or ``["key.path=toml", ...]`` (as ``--set``).
Overrides = Union[Mapping[str, Any], Sequence[str], None]


@dataclass(frozen=True)
class Outcome:
    """How a run ended: ``completed``, or the ``guard`` that stopped it at ``t_end_s``."""

    completed: bool
    t_end_s: float
    steps: int
    failure: str | None
    guard: str | None

    def __bool__(self) -> bool:
        return self.completed


class Run:
    """One simulated run (see :func:`run`)."""

    def __init__(self, d: dict):
        self.name: str = d["name"]
        #: ``summary.json`` of the run, as a dict (``scenario``, ``quadctl_version``, ``seed``,
        #: then every metric, flat).
        self.summary: dict = json.loads(d["summary_json"])
        #: The scenario flown, as TOML (``resolved.toml`` without its version comment).
        self.resolved: str = d["resolved"]
        self.outcome = Outcome(
            completed=bool(d["completed"]),
            t_end_s=float(d["t_end_s"]),
            steps=int(d["steps"]),
            failure=d["failure"],
            guard=d["guard"],
        )
        #: Wall time of the integration alone (s).
        self.integrate_seconds: float = float(d["integrate_seconds"])
        self._names: list[str] = list(d["columns"])
        self._arrays: list[np.ndarray] = list(d["arrays"])
        self._table = None

    @property
    def metrics(self) -> dict:
        """The metrics of ``summary`` (without ``scenario``, ``quadctl_version``, ``seed``)."""
        return {k: v for k, v in self.summary.items() if k not in _SUMMARY_HEAD}

    @property
    def columns(self) -> list[str]:
        """The column names of ``timeseries.csv``, in order."""
        return list(self._names)

    def __getitem__(self, column: str) -> np.ndarray:
        """One recorded column as a float64 numpy array (read-only view of the run's data)."""
        try:
            a = self._arrays[self._names.index(column)]
        except ValueError:
            raise KeyError(f"no column `{column}` (columns: {', '.join(self._names)})") from None
        v = a.view()
        v.flags.writeable = False
        return v

    def arrays(self) -> dict[str, np.ndarray]:
        """Every column as ``{name: numpy array}`` (views, no copy)."""
        return {n: self[n] for n in self._names}

    @property
    def timeseries(self):
        """The recorded columns as a ``pyarrow.Table`` (float64; built zero-copy over the
        numpy arrays)."""
        if self._table is None:
            import pyarrow as pa

            self._table = pa.table(
                [pa.array(a) for a in self._arrays], names=self._names
            )
        return self._table

    def to_pandas(self):
        """The time series as a pandas DataFrame (through Arrow)."""
        return self.timeseries.to_pandas()

    def to_polars(self):
        """The time series as a polars DataFrame (zero-copy through Arrow)."""
        import polars as pl

        return pl.from_arrow(self.timeseries)

    def __repr__(self) -> str:
        end = "completed" if self.outcome.completed else f"stopped by {self.outcome.guard}"
        return (
            f"<quadctl.Run {self.name}: {end} at t = {self.outcome.t_end_s:g} s, "
            f"{len(self._arrays[0]) if self._arrays else 0} rows × {len(self._names)} columns>"
        )


def _spec(scenario: Scenario | None):
    """A path-like as its str; a name, a dict or ``None`` as it is."""
    return os.fspath(scenario) if isinstance(scenario, os.PathLike) else scenario


def run(
    scenario: Scenario,
    set: Overrides = None,
    *,
    vehicle: str | os.PathLike | Mapping[str, Any] | None = None,
    vehicle_scaling: str = "similar",
    out: str | os.PathLike | None = None,
) -> Run:
    """Fly ``scenario`` as ``quadctl run`` does.

    ``set`` overrides keys (``{"sim.t_final_s": 5.0}``); ``vehicle`` moves the scenario onto a
    vehicle (a built-in name, a vehicle TOML file or a dict), the paper's law carried by the
    similarity rule unless ``vehicle_scaling="none"``. With ``out``, writes ``timeseries.csv``,
    ``summary.json`` and ``resolved.toml`` there, byte for byte as the CLI (but the measured
    ``integrate_seconds``). A guard that stops the run is not an exception: see ``.outcome``.
    Raises :class:`ConfigError` for an invalid scenario.
    """
    return Run(
        _native.run(
            _spec(scenario),
            set,
            vehicle=_spec(vehicle),
            vehicle_scaling=vehicle_scaling,
            out=_spec(out),
        )
    )


_SUMMARY_HEAD = ("scenario", "quadctl_version", "seed")


def _flatten(summary: dict) -> dict:
    """A summary's metrics as flat columns: arrays as ``name[i]``, missing values NaN."""
    row = {}
    for k, v in summary.items():
        if k in _SUMMARY_HEAD:
            continue
        if isinstance(v, list):
            for i, x in enumerate(v):
                row[f"{k}[{i}]"] = float("nan") if x is None else float(x)
        elif isinstance(v, dict):
            # `not_computed`: why a metric is NaN, {metric: reason}, kept as JSON text.
            row[k] = json.dumps(v)
        elif isinstance(v, bool) or isinstance(v, str):
            row[k] = v
        elif v is None:
            row[k] = None if k == "failure" else float("nan")
        else:
            row[k] = v
    return row


def _frame(columns: dict, frame: str):
    """Columns as the DataFrame kind asked for: "pandas", "polars" or "arrow"."""
    if frame == "pandas":
        import pandas as pd

        return pd.DataFrame(columns)
    if frame == "polars":
        import polars as pl

        return pl.DataFrame(columns)
    if frame == "arrow":
        import pyarrow as pa

        return pa.table(columns)
    raise ConfigError(f'frame = `{frame}`: expected "pandas", "polars" or "arrow"')


def _rows_to_columns(rows: list[dict]) -> dict:
    names: list[str] = []
    for r in rows:
        for k in r:
            if k not in names:
                names.append(k)
    return {n: [r.get(n) for r in rows] for n in names}


def _names(controllers: Iterable[str] | str | None) -> list[str] | None:
    """A controller name or names as a list (one name is not its characters)."""
    if controllers is None:
        return None
    if isinstance(controllers, str):
        return [controllers]
    return list(controllers)


def compare(
    scenario: Scenario,
    controllers: Iterable[str] | str | None = None,
    set: Overrides = None,
    *,
    vehicle=None,
    vehicle_scaling: str = "similar",
    frame: str = "pandas",
):
    """Every controller (or ``controllers``: one name or several) on the same scenario, as ``quadctl compare``: one
    row per controller (``controller``, ``measures``, then every metric of ``summary.json``)."""
    rows = []
    for ctl, measures, summary in _native.compare(
        _spec(scenario),
        _names(controllers),
        set,
        vehicle=_spec(vehicle),
        vehicle_scaling=vehicle_scaling,
    ):
        rows.append({"controller": ctl, "measures": measures, **_flatten(json.loads(summary))})
    return _frame(_rows_to_columns(rows), frame)


def sweep(
    scenario: Scenario,
    key: str,
    values: Iterable[Any],
    set: Overrides = None,
    *,
    frame: str = "pandas",
):
    """``key`` set to each of ``values`` (Python values, or TOML text as strings), as
    ``quadctl sweep``: one row per value (``value``, then every metric)."""
    texts = []
    for v in values:
        if isinstance(v, str):
            texts.append(v)
        else:
            texts.append(_toml_value(v))
    rows = []
    for value, summary in _native.sweep(_spec(scenario), key, texts, set):
        rows.append({"value": value, **_flatten(json.loads(summary))})
    return _frame(_rows_to_columns(rows), frame)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise ConfigError(f"sweep value {v!r}: use numbers, booleans, lists or TOML text")


def campaign(
    campaign: str | os.PathLike | Mapping[str, Any],
    *,
    runs: int | None = None,
    precision: str = "f64",
    engine: str = "batch",
    threads: int | None = None,
    frame: str = "pandas",
):
    """A seeded campaign (a preset name, a campaign TOML file or a dict), as
    ``quadctl campaign``: one row per run, the columns of ``runs.csv`` in order. The runs go on
    rayon's threads (``threads``, default every core) in the lock-step engine
    (``engine="batch"``, or ``"scalar"``), with the GIL released. Ctrl-C stops starting runs and
    raises :class:`Interrupted` with the finished rows in ``.partial``. The frame's
    ``attrs``/metadata hold ``wall_seconds``."""
    try:
        d = _native.campaign_run(
            _spec(campaign), runs=runs, precision=precision, engine=engine, threads=threads
        )
    except Interrupted as e:
        if getattr(e, "partial", None) is not None:
            e.partial = _campaign_frame(e.partial, frame)
        raise
    return _campaign_frame(d, frame)


def _campaign_frame(d: dict, frame: str):
    cols = {n: d["data"][n] for n in d["columns"]}
    f = _frame(cols, frame)
    meta = {"campaign": d["name"], "planned": d["planned"], "wall_seconds": d["wall_seconds"]}
    if frame == "pandas":
        f.attrs.update(meta)
    elif frame == "arrow":
        f = f.replace_schema_metadata({k: str(v) for k, v in meta.items()})
    return f


def check(scenario: Scenario, set: Overrides = None, *, vehicle=None, vehicle_scaling="similar"):
    """The paper's gain conditions (82) and (46) for the scenario, as ``quadctl check``: a list
    of dicts (``name``, ``sup``, ``sup_rate``, ``bound``, ``gain``, ``margin``, ``holds``,
    ``suggested``)."""
    return _native.check(
        _spec(scenario),
        set,
        vehicle=_spec(vehicle),
        vehicle_scaling=vehicle_scaling,
    )


def presets() -> dict:
    """The built-in ``scenarios``, ``campaigns`` and ``vehicles`` as ``{kind: {name:
    description}}``."""
    return {k: dict(v) for k, v in _native.presets().items()}


def show(name: str) -> str:
    """The TOML of a scenario or campaign preset, or of ``vehicle:NAME``."""
    return _native.show(name)


def resolve(scenario: Scenario, set: Overrides = None, *, vehicle=None, vehicle_scaling="similar"):
    """The scenario as it would be flown (overrides and vehicle applied), as TOML."""
    return _native.resolve(
        _spec(scenario),
        set,
        vehicle=_spec(vehicle),
        vehicle_scaling=vehicle_scaling,
    )


def reference(scenario: Scenario, t, set: Overrides = None) -> dict:
    """The scenario's reference at times ``t`` (s), as the engine evaluates it: ``omega_d`` and
    ``omega_d_dot`` (n×3) and ``z_d``, ``zdot_d``, ``zddot_d`` (n). On a position trajectory
    ``x_d``, ``y_d``, ``z_d``, their first two derivatives (``xdot_d`` … ``zddot_d``) and
    ``yaw_d`` are the trajectory's, and ``omega_d``, ``omega_d_dot`` are NaN: the position loop
    makes the attitude reference from the measured state, so only a run records it. Without a
    trajectory ``x_d``, ``y_d``, their derivatives and ``yaw_d`` are NaN.

    >>> import quadctl
    >>> quadctl.reference("xian2015", [0.0, 0.5])["omega_d"].shape
    (2, 3)
    >>> r = quadctl.reference("figure8", [0.0, 0.5])
    >>> r["x_d"].shape, bool(np.isnan(r["omega_d"]).all())
    ((2,), True)
    """
    return _native.reference(_spec(scenario), [float(x) for x in np.ravel(t)], set)


class Law:
    """A control law stepped one tick at a time (a discrete-time law: at each tick the command
    is evaluated from the state and the input, then held, and the state advances over ``dt`` by
    one RK4 step — the engine's ``mode = "sampled"``).

    Built from a scenario's ``[controller]`` (default the ``xian2015`` preset's gains, or a
    baseline's defaults placed on the scenario's vehicle); ``params`` overrides keys of the
    controller table (``{"k2": 20.0, "k1": [1.0, 1.0, 1.0]}``), ``vehicle`` places it on a vehicle. On a
    scenario whose reference is a position trajectory the law flies inside the output-feedback
    position loop and takes a position in its measurement.

    ``step(measurement, reference, dt)`` returns ``(thrust, torque)``: N along body z, and N·m
    in the body frame. The keys it takes are ``measurement_keys`` and ``reference_keys``; a key
    it does not take is an :class:`InputError` (the output-feedback law refuses any velocity).
    """

    controller: str = ""

    def __init__(
        self,
        params: Mapping[str, Any] | None = None,
        *,
        scenario: Scenario = "xian2015",
        set: Overrides = None,
        vehicle=None,
        vehicle_scaling: str = "similar",
        precision: str = "f64",
    ):
        self._law = _native.Law(
            self.controller,
            _spec(scenario),
            set,
            params=dict(params) if params is not None else None,
            vehicle=_spec(vehicle),
            vehicle_scaling=vehicle_scaling,
            precision=precision,
        )

    def step(self, measurement: Mapping[str, Any], reference: Mapping[str, Any], dt: float):
        """One tick of period ``dt`` (s): ``(thrust_N, torque_Nm)`` to hold until the next."""
        return self._law.step(measurement, reference, float(dt))

    def reset(self) -> None:
        """Forget the state: the next tick initialises it from its input."""
        self._law.reset()

    @property
    def state(self) -> dict | None:
        """The law's state after the last tick (``None`` before the first)."""
        return self._law.state

    @property
    def target_q(self) -> list[float] | None:
        """The attitude ``q_d`` a position law asked for at the last tick (``None`` for an
        attitude law, whose ``q_d`` is an input)."""
        return self._law.target_q

    @property
    def measurement_keys(self) -> list[str]:
        return self._law.measurement_keys

    @property
    def reference_keys(self) -> list[str]:
        return self._law.reference_keys

    @property
    def precision(self) -> str:
        return self._law.precision

    @property
    def position_loop(self) -> bool:
        """Whether the law flies inside the output-feedback position loop."""
        return self._law.position_loop

    @property
    def resolved(self) -> str:
        """The scenario the gains come from, as TOML."""
        return self._law.resolved

    def __repr__(self) -> str:
        return repr(self._law)


def _law_class(entry: dict) -> type:
    """The :class:`Law` subclass of one law of the registry (``_native.laws()``), with its
    ``controller`` kind and a docstring made from its summary and the keys its input takes."""

    def keys(ks) -> str:
        return ", ".join(f"``{k}``" for k in ks)

    summary = entry["summary"]
    doc = [
        f"{summary[0].upper()}{summary[1:]} (``controller = \"{entry['kind']}\"``).",
        "",
        f"Measurement keys {keys(entry['measurement_keys'])}; reference keys "
        f"{keys(entry['reference_keys'])}.",
    ]
    pos = entry["position_loop"]
    ns: dict[str, Any] = {"controller": entry["kind"], "__module__": __name__}
    doc.append("")
    if pos is None:
        doc.append(
            "It flies a position trajectory only: the default scenario is ``figure8``. "
            "``precision=\"f32\"`` runs the f32 law of the flight computer."
        )

        def __init__(self, params=None, *, scenario: Scenario = "figure8", **kw):
            Law.__init__(self, params, scenario=scenario, **kw)

        ns["__init__"] = __init__
    else:
        doc.append(
            "On a scenario whose reference is a position trajectory it flies inside the "
            f"output-feedback position loop: measurement keys {keys(pos['measurement_keys'])}, "
            f"reference keys {keys(pos['reference_keys'])} (the flat output; ``p`` required, "
            "the others zero when left out). ``precision=\"f32\"`` runs the f32 law of the "
            "flight computer (alone or in the position loop)."
        )
    ns["__doc__"] = "\n".join(doc)
    ns["__qualname__"] = entry["name"]
    return type(entry["name"], (Law,), ns)


#: The law classes, one per law of the registry (``quadctl show controllers``), in table order:
#: ``Xian2015Ofb`` (the paper's law), then the baselines.
LAWS: tuple[type, ...] = tuple(_law_class(e) for e in _native.laws())
globals().update({cls.__name__: cls for cls in LAWS})
__all__ += [cls.__name__ for cls in LAWS]


def __getattr__(name: str) -> type[Law]:
    # Only for names that are not a law class (those are module globals): tells a type checker
    # that the generated classes are `Law` subclasses, and a user which names exist.
    import difflib

    names = [cls.__name__ for cls in LAWS]
    near = difflib.get_close_matches(name, names, n=1)
    hint = f"; did you mean `{near[0]}`?" if near else f"; the law classes are {', '.join(names)}"
    raise AttributeError(f"module 'quadctl' has no attribute '{name}'{hint}")
