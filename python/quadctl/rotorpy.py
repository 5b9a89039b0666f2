"""quadctl's laws as RotorPy controllers.

:class:`Controller` implements RotorPy's controller interface, ``update(t, state, flat_output)``
returning the command dict, with the paper's output-feedback law inside quadctl's
output-feedback position loop (#9). It reads **only** ``state['x']`` (position) and
``state['q']`` (attitude) — never ``v`` or ``w`` — and commands a collective thrust and body
moments, so the RotorPy vehicle must be built with ``control_abstraction='cmd_ctbm'``::

    import numpy as np
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.environments import Environment
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    import quadctl.rotorpy

    # The 5 ms motors of quadctl's crazyflie2: with RotorPy's own tau_m = 72 ms the law, which
    # has no motor model, stops at its tilt guard.
    params = {**quad_params, "tau_m": 0.005}
    ctl = quadctl.rotorpy.Controller(params, rate_hz=500)
    circle = ThreeDCircularTraj(center=np.array([0, 0, 1.0]), radius=np.array([0.5, 0.5, 0]),
                                freq=np.array([0.2, 0.2, 0]))
    env = Environment(vehicle=Multirotor(params, control_abstraction="cmd_ctbm"),
                      controller=ctl, trajectory=circle, sim_rate=500)
    result = env.run(t_final=10)

The gains are those of the ``figure8`` preset carried to the RotorPy vehicle by quadctl's
similarity rule (``docs/vehicles.md``); :func:`vehicle_from_quad_params` builds that vehicle
from RotorPy's ``quad_params``.

The law is a sampled (discrete-time) law: each ``update`` is one tick of period
``1/rate_hz`` — set it to the Environment's ``sim_rate``. A repeated ``update`` at the same
``t`` returns the same command without advancing the law; a ``t`` earlier than the last one
resets it.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, Mapping

import numpy as np

from . import Xian2015Ofb
from .errors import GuardError
from .quaternion import from_xyzw, to_xyzw

__all__ = ["Controller", "vehicle_from_quad_params"]


def vehicle_from_quad_params(quad_params: Mapping[str, Any], name: str = "rotorpy") -> dict:
    """A quadctl ``[vehicle]`` (as a dict) from RotorPy's ``quad_params``: mass, the diagonal of
    the inertia, the × or + layout and arm length from ``rotor_pos``, ``k_eta``, ``k_m``, rotor
    speed limits and ``tau_m``. RotorPy's rotor drag, inflow and parasitic drag are not carried
    (quadctl's plant has no such terms; the law does not use them)."""
    for k in ("Ixy", "Ixz", "Iyz"):
        if abs(float(quad_params.get(k, 0.0))) > 0.0:
            raise ValueError(f"quad_params['{k}'] is not zero: quadctl's vehicles have a diagonal inertia")
    if int(quad_params.get("num_rotors", 4)) != 4:
        raise ValueError("quadctl's vehicles are quadrotors (num_rotors = 4)")
    pos = np.array([np.asarray(p, dtype=float) for p in quad_params["rotor_pos"].values()])
    arms = np.linalg.norm(pos[:, :2], axis=1)
    if np.ptp(arms) > 1e-9 * arms.max():
        raise ValueError("quad_params['rotor_pos']: the rotors are not at one arm length")
    # × when the rotors sit at ±45°, + when on the axes.
    on_axes = np.all(np.min(np.abs(pos[:, :2]), axis=1) < 1e-9 * arms.max())
    inertia = [float(quad_params[k]) for k in ("Ixx", "Iyy", "Izz")]
    notes = []
    # quadctl refuses principal moments no rigid body has (J_i > J_j + J_k). RotorPy's own
    # Crazyflie has Izz = 2.89e-5 > Ixx + Iyy = 2.86e-5; the gains are placed on the nearest
    # physical inertia (J_i = J_j + J_k, a planar body), a 1 % change for that vehicle. The
    # plant flown is RotorPy's, with its own numbers.
    for i in range(3):
        j, k = [x for x in range(3) if x != i]
        if inertia[i] > inertia[j] + inertia[k]:
            notes.append(f"J{i + 1} = {inertia[i]:.4g} lowered to J{j + 1} + J{k + 1} = {inertia[j] + inertia[k]:.4g}")
            inertia[i] = inertia[j] + inertia[k]
    return {
        "vehicle": {
            "name": name,
            "description": "built from RotorPy's quad_params by quadctl.rotorpy"
            + (" (" + "; ".join(notes) + ": the triangle inequality of principal moments)" if notes else ""),
            "sources": ["RotorPy quad_params (passed at run time)"],
            "mass_kg": float(quad_params["mass"]),
            "inertia_kg_m2": inertia,
            "layout": "plus" if on_axes else "x",
            "arm_length_m": float(arms[0]),
            "thrust_coeff_n_per_rad2_s2": float(quad_params["k_eta"]),
            "moment_coeff_nm_per_rad2_s2": float(quad_params["k_m"]),
            "rotor_speed_limits_rad_s": [
                float(quad_params["rotor_speed_min"]),
                float(quad_params["rotor_speed_max"]),
            ],
            "motor_time_constant_s": float(quad_params["tau_m"]),
            "drag_z_n_s_per_m": 0.0,
            "damping_g": [0.0] * 6,
        }
    }


class Controller:
    """RotorPy controller: the paper's law in the output-feedback position loop.

    ``quad_params``: RotorPy's vehicle parameters (the law is placed on them). ``rate_hz``: the
    tick rate (the Environment's ``sim_rate``). ``scenario``/``set``/``params``: where the gains
    come from (default the ``figure8`` preset's). ``precision``: ``"f64"``.

    After a flight, ``commands`` counts the ticks and ``last_error`` holds a guard's error if
    the law refused a tick (the command then falls back to hover thrust and zero moment, and
    the error is re-raised unless ``raise_on_guard=False``).
    """

    def __init__(
        self,
        quad_params: Mapping[str, Any],
        rate_hz: float = 100.0,
        *,
        scenario: Any = "figure8",
        set: Any = None,
        params: Mapping[str, Any] | None = None,
        precision: str = "f64",
        raise_on_guard: bool = True,
    ):
        if not (rate_hz > 0 and math.isfinite(rate_hz)):
            raise ValueError(f"rate_hz = {rate_hz}: must be positive and finite")
        self.quad_params = quad_params
        self.dt = 1.0 / float(rate_hz)
        self.vehicle = vehicle_from_quad_params(quad_params)
        self.law = Xian2015Ofb(
            params, scenario=scenario, set=set, vehicle=self.vehicle, precision=precision
        )
        if not self.law.position_loop:
            raise ValueError(
                "the scenario's reference is not a position trajectory: the RotorPy controller "
                "flies the position loop (use a trajectory preset such as 'figure8')"
            )
        self.raise_on_guard = raise_on_guard
        self.mass = float(quad_params["mass"])
        # RotorPy's own allocation (its `f_to_TM`, built the same way from `rotor_pos`,
        # `rotor_directions` and k_m/k_eta), inverted once.
        k = quad_params["k_m"] / quad_params["k_eta"]
        pos = [np.asarray(p, dtype=float) for p in quad_params["rotor_pos"].values()]
        arms = np.hstack([np.cross(p, [0.0, 0.0, 1.0])[0:2].reshape(-1, 1) for p in pos])
        dirs = (k * np.asarray(quad_params["rotor_directions"])).reshape(1, -1)
        self._tm_to_f = np.linalg.inv(np.vstack((np.ones((1, len(pos))), arms, dirs)))
        self._t_last: float | None = None
        self._last: dict | None = None
        self.commands = 0
        self.last_error: Exception | None = None
        self._rate_warned = False
        self._guard_warned = False

    def reset(self) -> None:
        self.law.reset()
        self._t_last = None
        self._last = None
        self.commands = 0

    def update(self, t: float, state: Mapping[str, Any], flat_output: Mapping[str, Any]) -> dict:
        """One tick: RotorPy's ``state`` (only ``x`` and ``q`` are read) and ``flat_output`` →
        the command dict (``cmd_thrust``, ``cmd_moment`` for ``cmd_ctbm``; also
        ``cmd_motor_thrusts``/``cmd_motor_speeds`` from RotorPy's allocation, and ``cmd_q``, the
        attitude the position loop asked for)."""
        t = float(t)
        if self._t_last is not None:
            if abs(t - self._t_last) <= 1e-12 and self._last is not None:
                return self._last
            if t < self._t_last:
                self.reset()
            elif not self._rate_warned and abs((t - self._t_last) - self.dt) > 0.01 * self.dt:
                # The law advances by its own period whatever the spacing of the calls.
                self._rate_warned = True
                warnings.warn(
                    f"quadctl.rotorpy.Controller: update() called {1e3 * (t - self._t_last):.4g} ms "
                    f"after the last tick, but rate_hz = {1.0 / self.dt:.6g} (a tick of "
                    f"{1e3 * self.dt:.4g} ms): the law integrates its state over its own period; "
                    f"set rate_hz to the Environment's sim_rate ({1.0 / (t - self._t_last):.6g} Hz?)",
                    RuntimeWarning,
                    stacklevel=2,
                )
        q = from_xyzw(state["q"])
        meas = {"p": np.asarray(state["x"], dtype=float), "q": q / np.linalg.norm(q)}
        ref = {
            "p": flat_output["x"],
            "v": flat_output.get("x_dot", (0.0, 0.0, 0.0)),
            "a": flat_output.get("x_ddot", (0.0, 0.0, 0.0)),
            "j": flat_output.get("x_dddot", (0.0, 0.0, 0.0)),
            "s": flat_output.get("x_ddddot", (0.0, 0.0, 0.0)),
            "yaw": float(flat_output.get("yaw", 0.0)),
            "yaw_rate": float(flat_output.get("yaw_dot", 0.0)),
            "yaw_acc": float(flat_output.get("yaw_ddot", 0.0)),
        }
        try:
            thrust, moment = self.law.step(meas, ref, self.dt)
        except GuardError as e:  # a guard: hover thrust, no moment (other errors raise)
            # The state the guard met: RotorPy's t and the tilt of the body's z axis.
            qw, qx, qy, qz = meas["q"]
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy)))))
            where = f"quadctl.rotorpy.Controller at t = {t:.4f} s, actual tilt {tilt:.1f}°: "
            self.last_error = e
            if self.raise_on_guard:
                e.args = (
                    where + str(e) + " (an exception inside RotorPy's Environment.run loses its "
                    "record: raise_on_guard=False keeps it, commanding hover thrust from then on)",
                    *e.args[1:],
                )
                raise
            if not self._guard_warned:
                self._guard_warned = True
                warnings.warn(
                    where + str(e) + ": commanding hover thrust and zero moment for each refused "
                    "tick (last_error holds the error)",
                    RuntimeWarning,
                    stacklevel=2,
                )
            thrust, moment = self.mass * 9.81, np.zeros(3)
        self.commands += 1
        self._t_last = t
        out = {
            "cmd_thrust": float(thrust),
            "cmd_moment": np.asarray(moment, dtype=float),
            # The attitude the position loop asked for, as RotorPy stores it ([x, y, z, w]).
            "cmd_q": to_xyzw(self.law.target_q) if self.law.target_q is not None else to_xyzw(q),
        }
        out.update(self._rotors(out["cmd_thrust"], out["cmd_moment"]))
        self._last = out
        return out

    def _rotors(self, thrust: float, moment: np.ndarray) -> dict:
        """Rotor thrusts and speeds for ``thrust`` and ``moment`` by RotorPy's allocation."""
        f = self._tm_to_f @ np.concatenate(([thrust], moment))
        w = f / self.quad_params["k_eta"]
        return {"cmd_motor_thrusts": f, "cmd_motor_speeds": np.sign(w) * np.sqrt(np.abs(w))}
