"""The paper's output-feedback law, in quadctl's position loop, flying RotorPy's own multirotor
model (its Crazyflie parameters, with rotor drag and inflow that quadctl's plant does not have)
along RotorPy's own trajectories. The controller sees only position and attitude.

What it shows (measured, rotorpy 3.0.0, 500 Hz): with the 5 ms motor time constant of the
`crazyflie2` preset (and of RotorPy before 3.0), hover from a 0.24 m offset ends within 5 mm
(RMS 0.022 m after 3 s) and a 0.5 m circle at 0.2 Hz is tracked to RMS 0.029 m, max 0.058 m.
RotorPy 3.0.0's own tau_m = 72 ms (after Eschmann et al. 2024) is too slow for the law: with
20 ms the circle's RMS is 0.074 m, with 72 ms hover drifts off and the circle ends at the tilt
guard. The law has no motor model; the similarity rule keeps only the rigid body's dynamics."""

import numpy as np
import pytest

rotorpy = pytest.importorskip("rotorpy")
from rotorpy.environments import Environment  # noqa: E402
from rotorpy.trajectories.circular_traj import ThreeDCircularTraj  # noqa: E402
from rotorpy.trajectories.hover_traj import HoverTraj  # noqa: E402
from rotorpy.vehicles.crazyflie_params import quad_params  # noqa: E402
from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402

import quadctl.rotorpy  # noqa: E402

RATE = 500


class PoseOnly:
    """Hands the controller a state with position and attitude only: reading a velocity or a
    body rate would be a KeyError."""

    def __init__(self, inner):
        self.inner = inner

    def update(self, t, state, flat_output):
        return self.inner.update(t, {"x": state["x"], "q": state["q"]}, flat_output)


#: RotorPy's Crazyflie with the motor time constant of the `crazyflie2` preset (#10).
FAST_MOTORS = {**quad_params, "tau_m": 0.005}


def fly(trajectory, t_final, offset=(0.0, 0.0, 0.0), params=FAST_MOTORS, raise_on_guard=True):
    quad_params = params
    ctl = quadctl.rotorpy.Controller(quad_params, rate_hz=RATE, raise_on_guard=raise_on_guard)
    x0 = np.asarray(trajectory.update(0.0)["x"], dtype=float) + np.asarray(offset)
    hover = np.sqrt(quad_params["mass"] * 9.81 / (4 * quad_params["k_eta"]))
    initial = {
        "x": x0,
        "v": np.zeros(3),
        "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, hover),
    }
    vehicle = Multirotor(quad_params, initial_state=initial, control_abstraction="cmd_ctbm")
    env = Environment(vehicle=vehicle, controller=PoseOnly(ctl), trajectory=trajectory, sim_rate=RATE)
    res = env.run(t_final=t_final, terminate=False, plot=False, animate_bool=False, verbose=False)
    t = res["time"]
    err = np.linalg.norm(res["state"]["x"] - res["flat"]["x"], axis=1)
    return ctl, res, t, err


def test_crazyflie_hover_from_an_offset_holds_the_point():
    traj = HoverTraj(x0=np.array([0.0, 0.0, 1.0]))
    ctl, res, t, err = fly(traj, 6.0, offset=(0.2, -0.1, -0.1))
    assert res["exit"].name == "TIMEOUT", res["exit"]
    assert ctl.commands == len(t)
    late = t > 3.0
    rms = float(np.sqrt(np.mean(err[late] ** 2)))
    print(f"hover: final error {err[-1]:.2e} m, RMS after 3 s {rms:.2e} m")
    assert err[-1] < 0.01 and rms < 0.035


def test_crazyflie_circle_tracks_within_bound():
    traj = ThreeDCircularTraj(center=np.array([0.0, 0.0, 1.0]), radius=np.array([0.5, 0.5, 0.0]),
                              freq=np.array([0.2, 0.2, 0.2]))
    ctl, res, t, err = fly(traj, 10.0)
    assert res["exit"].name == "TIMEOUT", res["exit"]
    late = t > 3.0
    rms = float(np.sqrt(np.mean(err[late] ** 2)))
    print(f"circle r = 0.5 m at 0.2 Hz: RMS position error after 3 s {rms:.3e} m, max {err[late].max():.3e} m")
    assert rms < 0.045 and err[late].max() < 0.09
    # The rotor thrusts the adapter reports are RotorPy's own allocation of its thrust and moment.
    tm_to_f = Multirotor(FAST_MOTORS, control_abstraction="cmd_ctbm").TM_to_f
    c = res["control"]
    for k in range(0, len(t), 250):
        want = tm_to_f @ np.concatenate(([c["cmd_thrust"][k]], c["cmd_moment"][k]))
        assert np.allclose(c["cmd_motor_thrusts"][k], want, rtol=1e-12, atol=1e-15)
    # Thrust stays inside the Crazyflie's four rotors.
    fmax = 4 * quad_params["k_eta"] * quad_params["rotor_speed_max"] ** 2
    assert np.all(res["control"]["cmd_thrust"] < fmax)


def test_rotorpys_own_72_ms_motors_are_too_slow_for_the_law():
    """RotorPy 3.0.0's tau_m as shipped: documented above, held here so that a change shows."""
    assert quad_params["tau_m"] == pytest.approx(0.072)
    traj = HoverTraj(x0=np.array([0.0, 0.0, 1.0]))
    ctl, res, t, err = fly(traj, 6.0, offset=(0.2, -0.1, -0.1), params=quad_params)
    print(f"hover with 72 ms motors: final error {err[-1]:.2e} m")
    assert err[-1] > 0.1


def test_a_rate_that_does_not_match_the_calls_is_named_once():
    # rate_hz = 100 inside a 500 Hz environment integrated the law over 10 ms a tick (RMS 0.297 m
    # instead of 0.057 m on a circle) without a word.
    traj = HoverTraj(x0=np.array([0.0, 0.0, 1.0]))
    state = {"x": np.array([0.0, 0.0, 1.0]), "q": np.array([0.0, 0.0, 0.0, 1.0])}
    ctl = quadctl.rotorpy.Controller(FAST_MOTORS, rate_hz=100)
    ctl.update(0.0, state, traj.update(0.0))
    with pytest.warns(RuntimeWarning, match=r"called 2 ms after the last tick, but rate_hz = 100 .*500 Hz"):
        ctl.update(0.002, state, traj.update(0.002))
    import warnings as w

    with w.catch_warnings():
        w.simplefilter("error")
        ctl.update(0.004, state, traj.update(0.004))  # once only
        good = quadctl.rotorpy.Controller(FAST_MOTORS, rate_hz=500)
        for k in range(5):
            good.update(k / 500, state, traj.update(k / 500))


def test_a_guard_names_the_time_and_the_tilt_and_how_to_keep_the_record():
    import math

    traj = HoverTraj(x0=np.array([0.0, 0.0, 1.0]))
    a = math.radians(89.0)
    tilted = {"x": np.array([0.0, 0.0, 1.0]), "q": np.array([math.sin(a / 2), 0.0, 0.0, math.cos(a / 2)])}
    ctl = quadctl.rotorpy.Controller(FAST_MOTORS, rate_hz=RATE)
    with pytest.raises(quadctl.GuardError, match=r"at t = 0\.0000 s, actual tilt 89\.0°: .*raise_on_guard=False keeps it"):
        ctl.update(0.0, tilted, traj.update(0.0))
    # Not raising: a warning once, hover thrust, the error kept.
    ctl = quadctl.rotorpy.Controller(FAST_MOTORS, rate_hz=RATE, raise_on_guard=False)
    with pytest.warns(RuntimeWarning, match=r"actual tilt 89\.0°.*commanding hover thrust"):
        c = ctl.update(0.0, tilted, traj.update(0.0))
    assert c["cmd_thrust"] == pytest.approx(FAST_MOTORS["mass"] * 9.81)
    assert isinstance(ctl.last_error, quadctl.GuardError)
    import warnings as w

    with w.catch_warnings():
        w.simplefilter("error")
        ctl.update(1.0 / RATE, tilted, traj.update(1.0 / RATE))
