"""Rotations and small-angle helpers.

``R(u, theta)`` is the DCM ``C_ab`` of a frame b obtained from frame a by a
right-handed rotation ``theta`` about the unit axis ``u`` (so that
``v_a = R @ v_b``).  Rodrigues' formula is split as
``R = P + cos(theta) Q + sin(theta) S`` with ``P = u u^T``,
``Q = I - u u^T`` and ``S = [u x]``: every closed-form integral in rinscov
is built on that split.
"""
import numpy as np
from numpy.typing import ArrayLike

from .checks import FloatArray

AXES = {"x": np.array([1.0, 0.0, 0.0]),
        "y": np.array([0.0, 1.0, 0.0]),
        "z": np.array([0.0, 0.0, 1.0])}


def skew(v: ArrayLike) -> FloatArray:
    """Skew-symmetric matrix ``[v x]``, so that ``skew(v) @ w == cross(v, w)``.

    ``v`` of shape (..., 3) gives (..., 3, 3).
    """
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def rodrigues_split(u: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The constant matrices ``P, Q, S`` of ``R(u, theta)`` (see module doc)."""
    u = np.asarray(u, dtype=float)
    P = np.outer(u, u)
    return P, np.eye(3) - P, skew(u)


def rotation(u: ArrayLike, theta: float | ArrayLike) -> FloatArray:
    """DCM of a right-handed rotation ``theta`` (rad, scalar or (n,)) about
    unit axis ``u``; shape (3, 3) or (n, 3, 3)."""
    P, Q, S = rodrigues_split(u)
    theta = np.asarray(theta, dtype=float)
    c = np.cos(theta)[..., None, None]
    s = np.sin(theta)[..., None, None]
    return P + c * Q + s * S


def rotvec_to_dcm(phi: ArrayLike) -> FloatArray:
    """DCM of rotation vector ``phi`` (..., 3), exact (Rodrigues)."""
    phi = np.asarray(phi, dtype=float)
    ang = np.linalg.norm(phi, axis=-1)[..., None, None]
    K = skew(phi)
    with np.errstate(invalid="ignore", divide="ignore"):
        a = np.where(ang > 1e-8, np.sin(ang) / np.where(ang > 0, ang, 1), 1 - ang**2 / 6)
        b = np.where(ang > 1e-8, (1 - np.cos(ang)) / np.where(ang > 0, ang, 1) ** 2,
                     0.5 - ang**2 / 24)
    return np.eye(3) + a * K + b * (K @ K)


def dcm_to_rotvec(C: ArrayLike) -> FloatArray:
    """Rotation vector of DCM ``C`` (..., 3, 3) (scipy inside)."""
    from scipy.spatial.transform import Rotation
    C = np.asarray(C, dtype=float)
    return Rotation.from_matrix(C.reshape(-1, 3, 3)).as_rotvec().reshape(C.shape[:-1])


def dcm_from_euler_enu(heading: float | FloatArray, pitch: float | FloatArray,
                       roll: float | FloatArray) -> FloatArray:
    """``C_nb`` for body (right, forward, up) in ENU from heading (clockwise
    from north, rad), pitch (nose up, rad) and roll (right wing down, rad).

    Sequence: yaw about up by ``-heading``, then pitch about right (x),
    then roll about forward (y).
    """
    return rotation(AXES["z"], -heading) @ rotation(AXES["x"], pitch) @ rotation(AXES["y"], roll)
