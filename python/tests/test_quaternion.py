"""quadctl's scalar-first world → body quaternions against SciPy's scalar-last body → world."""

import numpy as np
from scipy.spatial.transform import Rotation

import quadctl
from quadctl.quaternion import rotation_body_to_world, rotation_world_to_body


def test_conversions_match_scipy():
    rng = np.random.default_rng(7)
    qs = Rotation.random(50, random_state=3).as_quat()  # [x, y, z, w], body → world
    for q_xyzw in qs:
        q = quadctl.from_xyzw(q_xyzw)
        assert np.array_equal(quadctl.to_xyzw(q), q_xyzw)
        r_bw = Rotation.from_quat(q_xyzw).as_matrix()
        assert np.allclose(rotation_body_to_world(q), r_bw, atol=1e-14)
        v = rng.normal(size=3)
        assert np.allclose(rotation_world_to_body(q) @ (r_bw @ v), v, atol=1e-13)
    assert quadctl.from_xyzw(qs).shape == (50, 4)


def test_the_world_to_body_convention_is_the_engines():
    # A yaw of +0.5 rad: body x points along world (cos 0.5, sin 0.5, 0); in body coordinates
    # that world vector is (1, 0, 0).
    q = quadctl.from_xyzw(Rotation.from_euler("z", 0.5).as_quat())
    r = rotation_world_to_body(q)
    assert np.allclose(r @ [np.cos(0.5), np.sin(0.5), 0.0], [1.0, 0.0, 0.0], atol=1e-15)
    # The engine agrees: a run started at this attitude records yaw = 0.5 at t = 0.
    run = quadctl.run("xian2015", set={"sim.t_final_s": 0.01, "metrics.steady_window_s": [0.0, 0.01],
                                       "initial.q": [float(x) for x in q]})
    assert abs(run["yaw"][0] - 0.5) < 1e-12
