"""The control laws per tick: the same commands as the engine's sampled law, typed inputs (no
velocity for the output-feedback law), clear errors, state, reset, f32."""

import numpy as np
import pytest

import quadctl

RATE = 1000.0
TICK = {
    "controller.mode": "sampled",
    "controller.rate_hz": RATE,
    "sim.record_rate_hz": RATE,
    "sim.t_final_s": 0.5,
    "metrics.steady_window_s": [0.25, 0.5],
    "metrics.settle_after_s": 0.25,
}


def inputs(r, k, ref):
    """The engine's input at tick k of run r: measured q, z; q_d, ω_d recorded; ω̇_d, z_d from
    the closed forms."""
    q = np.array([r[f"qm{i}"][k] for i in range(4)])
    meas = {"q": q, "z": r["z_meas"][k]}
    reference = {
        "q_d": np.array([r[f"qd{i}"][k] for i in range(4)]),
        "omega_d": np.array([r[f"wd{i}"][k] for i in (1, 2, 3)]),
        "omega_d_dot": ref["omega_d_dot"][k],
        "z_d": ref["z_d"][k],
    }
    return meas, reference


def test_the_per_tick_law_is_the_engines_sampled_law():
    r = quadctl.run("xian2015", set=TICK)
    t = r["t"]
    ref = quadctl.reference("xian2015", t, set=TICK)
    assert np.array_equal(ref["z_d"], r["z_d"])
    law = quadctl.Xian2015Ofb(set=TICK)
    n = len(t) - 1
    worst = 0.0
    for k in range(n):
        meas, reference = inputs(r, k, ref)
        u, tau = law.step(meas, reference, 1.0 / RATE)
        got = np.array([*tau, u])
        want = np.array([r["tau1"][k], r["tau2"][k], r["tau3"][k], r["u"][k]])
        worst = max(worst, float(np.max(np.abs(got - want) / np.maximum(1.0, np.abs(want)))))
    # The same operations on the same inputs: the same bits.
    assert worst == 0.0, worst
    assert law._law.ticks == n


def test_f32_law_agrees_with_f64_to_single_precision():
    r = quadctl.run("xian2015", set=TICK)
    ref = quadctl.reference("xian2015", r["t"], set=TICK)
    a = quadctl.Xian2015Ofb(set=TICK)
    b = quadctl.Xian2015Ofb(set=TICK, precision="f32")
    assert b.precision == "f32"
    worst = 0.0
    for k in range(300):
        meas, reference = inputs(r, k, ref)
        ua, ta = a.step(meas, reference, 1e-3)
        ub, tb = b.step(meas, reference, 1e-3)
        worst = max(worst, abs(ua - ub) / abs(ua), float(np.max(np.abs(ta - tb))) / max(1.0, float(np.max(np.abs(ta)))))
    assert 0.0 < worst < 1e-4, worst


HOVER_Q = [1.0, 0.0, 0.0, 0.0]
ATT_REF = {"q_d": HOVER_Q, "omega_d": [0.0, 0.0, 0.0], "omega_d_dot": [0.0, 0.0, 0.0], "z_d": 1.0}


def test_the_output_feedback_law_refuses_any_velocity():
    law = quadctl.Xian2015Ofb()
    assert law.measurement_keys == ["q", "z"]
    for key in ("omega", "zdot", "v"):
        with pytest.raises(quadctl.InputError, match="no velocity") as e:
            law.step({"q": HOVER_Q, "z": 0.0, key: [0.0, 0.0, 0.0]}, ATT_REF, 1e-3)
        assert key in str(e.value)
    assert law.state is None  # nothing advanced


@pytest.mark.parametrize(
    "meas, ref, dt, match",
    [
        ({"q": [1.0, 0.1, 0.0, 0.0], "z": 0.0}, ATT_REF, 1e-3, "not a unit quaternion"),
        ({"q": HOVER_Q}, ATT_REF, 1e-3, "missing `z`"),
        ({"q": HOVER_Q, "z": float("nan")}, ATT_REF, 1e-3, "not finite"),
        ({"q": [1.0, 0.0, 0.0], "z": 0.0}, ATT_REF, 1e-3, "3 values, expected 4"),
        ({"q": "abcd", "z": 0.0}, ATT_REF, 1e-3, "sequence of 4 numbers"),
        ({"q": HOVER_Q, "z": 0.0}, {**ATT_REF, "zz": 1.0}, 1e-3, "unknown key `zz`"),
        ({"q": HOVER_Q, "z": 0.0}, ATT_REF, 0.0, "dt = 0"),
        ({"q": HOVER_Q, "z": 0.0}, ATT_REF, float("inf"), "positive and finite"),
        ([1, 2], ATT_REF, 1e-3, "expected a dict"),
    ],
)
def test_bad_inputs_are_input_errors(meas, ref, dt, match):
    law = quadctl.Xian2015Ofb()
    with pytest.raises(quadctl.InputError, match=match) as e:
        law.step(meas, ref, dt)
    assert isinstance(e.value, ValueError)


def test_a_guard_is_a_guard_error_with_its_name():
    law = quadctl.Xian2015Ofb()
    # 180° from q_d: e0 = 0, inside the barrier of (45).
    with pytest.raises(quadctl.GuardError) as e:
        law.step({"q": [0.0, 1.0, 0.0, 0.0], "z": 0.0}, ATT_REF, 1e-3)
    assert e.value.guard == "attitude_barrier", e.value
    # The law still works from a good input.
    u, tau = law.step({"q": HOVER_Q, "z": 0.0}, ATT_REF, 1e-3)
    assert np.isfinite(u) and tau.shape == (3,)


def test_state_reset_and_params():
    law = quadctl.Xian2015Ofb({"k2": 30.0})
    assert "k2 = 30.0" in law.resolved
    law.step({"q": HOVER_Q, "z": 0.0}, ATT_REF, 1e-3)
    s = law.state
    assert set(s) == {"e_f", "p", "xi2", "w_hat", "e_fz", "p_z"}
    assert np.asarray(s["w_hat"]).shape == (10, 3)
    law.reset()
    assert law.state is None
    with pytest.raises(quadctl.ConfigError, match="controller.nope"):
        quadctl.Xian2015Ofb({"nope": 1.0})
    with pytest.raises(quadctl.ConfigError, match="k2"):
        quadctl.Xian2015Ofb({"k2": -1.0})


FULL_MEAS = {"q": HOVER_Q, "omega": [0.0, 0.0, 0.0], "z": 0.0, "zdot": 0.0}
FULL_REF = {**ATT_REF, "zdot_d": 0.0, "zddot_d": 0.0}


@pytest.mark.parametrize("cls", [quadctl.PdFullState, quadctl.GeometricSo3, quadctl.RiseFullState])
@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_full_state_baselines_step(cls, precision):
    law = cls(precision=precision)
    assert law.measurement_keys == ["q", "omega", "z", "zdot"]
    for _ in range(3):
        u, tau = law.step(FULL_MEAS, FULL_REF, 1e-3)
    # A metre below z_d at rest, level: thrust above the weight (RISE's rises from m g as its
    # integral grows), no torque.
    assert u > 2.0 * 9.81 and np.allclose(tau, 0.0, atol=1e-6)
    with pytest.raises(quadctl.InputError, match="missing `omega`"):
        law.step({"q": HOVER_Q, "z": 0.0, "zdot": 0.0}, FULL_REF, 1e-3)


def test_the_position_loop_and_full_pose_laws():
    law = quadctl.Xian2015Ofb(scenario="figure8")
    assert law.position_loop and law.measurement_keys == ["p", "q"]
    u, tau = law.step({"p": [0.5, 0.0, 1.0], "q": HOVER_Q}, {"p": [0.0, 0.0, 1.0]}, 1e-3)
    assert np.isfinite(u) and np.isfinite(tau).all()
    with pytest.raises(quadctl.InputError, match="no velocity"):
        law.step({"p": [0.0, 0.0, 1.0], "q": HOVER_Q, "v": [0, 0, 0]}, {"p": [0.0, 0.0, 1.0]}, 1e-3)
    for cls in (quadctl.LeeSe3, quadctl.Px4Cascade):
        pose = cls()
        assert pose.measurement_keys == ["q", "omega", "p", "v"]
        u, tau = pose.step({"q": HOVER_Q, "omega": [0, 0, 0], "p": [0, 0, 1.0], "v": [0, 0, 0]},
                           {"p": [0.0, 0.0, 1.0]}, 1e-3)
        assert u == pytest.approx(2.0 * 9.81, rel=0.05), cls


POSE_MEAS = {"q": HOVER_Q, "omega": [0.0, 0.1, 0.0], "p": [0.3, -0.2, 0.9], "v": [0.1, 0.0, 0.0], "z": 0.9, "zdot": 0.0}


@pytest.mark.parametrize("cls", [quadctl.Xian2015Ofb, quadctl.PdFullState, quadctl.LeeSe3, quadctl.Px4Cascade])
def test_position_and_full_pose_laws_in_f32_agree_with_f64_to_single_precision(cls):
    a = cls(scenario="figure8")
    b = cls(scenario="figure8", precision="f32")
    assert b.precision == "f32" and b.measurement_keys == a.measurement_keys
    assert a.position_loop == b.position_loop == (cls in (quadctl.Xian2015Ofb, quadctl.PdFullState))
    meas = {k: POSE_MEAS[k] for k in a.measurement_keys}
    reference = {"p": [0.0, 0.0, 1.0], "v": [0.2, 0.1, 0.0], "a": [0.0, 0.3, 0.0]}
    worst = 0.0
    for _ in range(200):
        ua, ta = a.step(meas, reference, 1e-3)
        ub, tb = b.step(meas, reference, 1e-3)
        worst = max(worst, abs(ua - ub) / abs(ua), float(np.max(np.abs(ta - tb))) / max(1.0, float(np.max(np.abs(ta)))))
    # The f32 law computes in single precision (its bits differ) and tracks the f64 law to it.
    assert 0.0 < worst < 1e-4, (cls, worst)
    np.testing.assert_allclose(b.target_q, a.target_q, atol=1e-5)


def test_laws_on_a_vehicle_scale_their_gains():
    cf = quadctl.Xian2015Ofb(vehicle="crazyflie2")
    u, _ = cf.step({"q": HOVER_Q, "z": 1.0}, ATT_REF, 1e-3)
    # At z = z_d, level: about the Crazyflie's weight (0.027 kg), not the paper's 2 kg.
    assert 0.1 < u < 0.6, u


@pytest.mark.parametrize("preset", ["step", "waypoints", "figure8", "circle"])
def test_the_reference_of_a_trajectory_is_the_engines(preset):
    # The engine flies p_d(t) of the trajectory (z_d up to 1.5 m on `step`): the recorded
    # x_d, y_d, z_d are what `reference` returns, to the bit.
    r = quadctl.run(preset, set={"sim.t_final_s": 3.0, "metrics.steady_window_s": [1.0, 3.0],
                                 "metrics.settle_after_s": 1.0})
    ref = quadctl.reference(preset, r["t"], set={"sim.t_final_s": 3.0})
    for k in ("x_d", "y_d", "z_d"):
        assert np.array_equal(ref[k], r[k]), k
    assert np.ptp(ref["z_d"]) > 0 or np.ptp(ref["x_d"]) > 0
    assert np.isnan(ref["omega_d"]).all()
    # The derivatives are those of the position: central differences agree to O(h²).
    t = np.linspace(0.5, 2.5, 41)
    h = 1e-4
    a, b, c = (quadctl.reference(preset, t + s * h) for s in (-1, 0, 1))
    for k in ("x", "y", "z"):
        fd = (c[f"{k}_d"] - a[f"{k}_d"]) / (2 * h)
        assert np.max(np.abs(fd - b[f"{k}dot_d"])) < 1e-6, k
        fd2 = (c[f"{k}dot_d"] - a[f"{k}dot_d"]) / (2 * h)
        assert np.max(np.abs(fd2 - b[f"{k}ddot_d"])) < 1e-5, k


def test_the_reference_without_a_trajectory_has_no_position():
    ref = quadctl.reference("xian2015", [0.0, 1.0])
    assert np.isnan(ref["x_d"]).all() and np.isnan(ref["yaw_d"]).all()
    assert not np.isnan(ref["z_d"]).any() and not np.isnan(ref["omega_d"]).any()
