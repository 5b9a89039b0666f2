"""Quaternion conventions and conversions.

quadctl's quaternions are **scalar first**, ``[w, x, y, z]``, and map **world → body**: the
paper's rotation matrix ``R(q)`` of (3) takes a world vector into body coordinates, with the
world frame z up.

RotorPy, rerun, SciPy's ``Rotation.from_quat`` and gym-pybullet-drones store ``[x, y, z, w]``
(scalar last) and read it as the rotation **body → world**. These are the same numbers in
another order: the (active, Hamilton) rotation matrix of ``q`` is
``(w² − vᵀv) I + 2 v vᵀ + 2 w [v]×`` (body → world), and the paper's ``R(q)`` of (3),
``(w² − vᵀv) I + 2 v vᵀ − 2 w [v]×``, is its transpose (world → body). So quadctl's
``[w, x, y, z]`` is the body → world ``[x, y, z, w]`` reordered, with no conjugate and no sign
change; ``python/tests/test_quaternion.py`` checks this against SciPy.
"""

from __future__ import annotations

import numpy as np

__all__ = ["from_xyzw", "to_xyzw", "rotation_world_to_body", "rotation_body_to_world"]


def from_xyzw(q_xyzw) -> np.ndarray:
    """quadctl's ``[w, x, y, z]`` (world → body) from a scalar-last body → world quaternion
    (RotorPy's ``state['q']``, SciPy's ``as_quat()``). Accepts ``(4,)`` or ``(n, 4)``."""
    q = np.asarray(q_xyzw, dtype=float)
    if q.shape[-1] != 4:
        raise ValueError(f"expected [..., 4] quaternions, got shape {q.shape}")
    return np.concatenate([q[..., 3:4], q[..., 0:3]], axis=-1)


def to_xyzw(q_wxyz) -> np.ndarray:
    """The scalar-last body → world quaternion of quadctl's ``[w, x, y, z]`` (world → body)."""
    q = np.asarray(q_wxyz, dtype=float)
    if q.shape[-1] != 4:
        raise ValueError(f"expected [..., 4] quaternions, got shape {q.shape}")
    return np.concatenate([q[..., 1:4], q[..., 0:1]], axis=-1)


def rotation_world_to_body(q_wxyz) -> np.ndarray:
    """The paper's ``R(q)`` of (3): world coordinates → body coordinates (3×3)."""
    w, x, y, z = (float(c) for c in np.asarray(q_wxyz, dtype=float))
    v = np.array([x, y, z])
    vx = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return (w * w - v @ v) * np.eye(3) + 2.0 * np.outer(v, v) - 2.0 * w * vx


def rotation_body_to_world(q_wxyz) -> np.ndarray:
    """``R(q)ᵀ``: body coordinates → world coordinates (RotorPy's rotation of ``state['q']``)."""
    return rotation_world_to_body(q_wxyz).T
