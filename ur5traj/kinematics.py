"""Forward kinematics and Jacobians, batched over leading axes of ``q`` (..., 6).

Frames: ``fk_frames`` returns the base frame followed by DH frames 1..6 (6 = flange), all in
the robot's base frame. The tool point is ``flange @ robot.T_flange_tool``.

Jacobians (rows ``[v; w]``):
- ``jacobian_base``: geometric Jacobian in the base frame: the tool point's linear velocity and
  the tool's angular velocity, both in base coordinates.
- ``jacobian_body``: the body Jacobian of Murray, Li and Sastry (the seeds' ``bodyJacobian``):
  ``V_b = (T^-1 dT/dt)^vee = J_b qd``, both parts expressed in the tool frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ur5traj.robot import RobotModel

F64 = NDArray[np.float64]


def dh_transforms(robot: RobotModel, q: ArrayLike) -> F64:
    """Per-joint DH transforms ``T_{i-1,i}`` (..., 6, 4, 4)."""
    q = np.asarray(q, dtype=np.float64)
    dh = robot.dh
    theta = q + dh.theta_offset_rad
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(dh.alpha_rad), np.sin(dh.alpha_rad)
    A = np.zeros(q.shape + (4, 4))
    A[..., 0, 0] = ct
    A[..., 0, 1] = -st * ca
    A[..., 0, 2] = st * sa
    A[..., 0, 3] = dh.a_m * ct
    A[..., 1, 0] = st
    A[..., 1, 1] = ct * ca
    A[..., 1, 2] = -ct * sa
    A[..., 1, 3] = dh.a_m * st
    A[..., 2, 1] = sa
    A[..., 2, 2] = ca
    A[..., 2, 3] = dh.d_m
    A[..., 3, 3] = 1.0
    return A


def fk_frames(robot: RobotModel, q: ArrayLike) -> F64:
    """Base frame and DH frames 1..6 in the base frame: (..., 7, 4, 4)."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape == (6,):
        return _fk_frames_one(robot, q)
    A = dh_transforms(robot, q)
    out = np.empty(A.shape[:-3] + (7, 4, 4))
    out[..., 0, :, :] = robot.T_base_link0
    for i in range(6):
        out[..., i + 1, :, :] = out[..., i, :, :] @ A[..., i, :, :]
    return out


def _fk_frames_one(robot: RobotModel, q: F64) -> F64:
    """:func:`fk_frames` for one configuration, with fewer numpy calls (the numeric IK and the
    controllers call it once per iteration)."""
    dh = robot.dh
    theta = q + dh.theta_offset_rad
    ct = np.cos(theta).tolist()
    st = np.sin(theta).tolist()
    ca = np.cos(dh.alpha_rad).tolist()
    sa = np.sin(dh.alpha_rad).tolist()
    a = dh.a_m.tolist()
    d = dh.d_m.tolist()
    out = np.empty((7, 4, 4))
    out[0] = robot.T_base_link0
    for i in range(6):
        c, s = ct[i], st[i]
        A = np.array(
            [
                [c, -s * ca[i], s * sa[i], a[i] * c],
                [s, c * ca[i], -c * sa[i], a[i] * s],
                [0.0, sa[i], ca[i], d[i]],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        np.matmul(out[i], A, out=out[i + 1])
    return out


def fk(robot: RobotModel, q: ArrayLike) -> F64:
    """``T_base_tool`` (..., 4, 4)."""
    return fk_frames(robot, q)[..., 6, :, :] @ robot.T_flange_tool


def _jacobian_from_frames(frames: F64, T_tool: F64) -> F64:
    z = frames[..., :6, :3, 2]  # joint i axis is z of frame i-1
    o = frames[..., :6, :3, 3]
    p = T_tool[..., None, :3, 3]
    r = p - o
    J = np.empty(frames.shape[:-3] + (6, 6))
    # z x r written out: np.cross is several times slower on small arrays
    J[..., 0, :] = z[..., 1] * r[..., 2] - z[..., 2] * r[..., 1]
    J[..., 1, :] = z[..., 2] * r[..., 0] - z[..., 0] * r[..., 2]
    J[..., 2, :] = z[..., 0] * r[..., 1] - z[..., 1] * r[..., 0]
    J[..., 3:, :] = np.swapaxes(z, -1, -2)
    return J


def jacobian_base(robot: RobotModel, q: ArrayLike) -> F64:
    """Geometric Jacobian of the tool point in the base frame (..., 6, 6), rows [v; w]."""
    frames = fk_frames(robot, q)
    return _jacobian_from_frames(frames, frames[..., 6, :, :] @ robot.T_flange_tool)


def fk_and_jacobian_base(robot: RobotModel, q: ArrayLike) -> tuple[F64, F64]:
    """``(T_base_tool, jacobian_base)`` from one pass over the chain."""
    frames = fk_frames(robot, q)
    T = frames[..., 6, :, :] @ robot.T_flange_tool
    return T, _jacobian_from_frames(frames, T)


def base_to_body(T_base_tool: F64, J_base: F64) -> F64:
    """Rotate a base-frame geometric Jacobian into the tool frame (the body Jacobian)."""
    Rt = np.swapaxes(T_base_tool[..., :3, :3], -1, -2)
    J = np.empty_like(J_base)
    J[..., :3, :] = Rt @ J_base[..., :3, :]
    J[..., 3:, :] = Rt @ J_base[..., 3:, :]
    return J


def jacobian_body(robot: RobotModel, q: ArrayLike) -> F64:
    """Body Jacobian (..., 6, 6), rows [v; w] in the tool frame."""
    T, J = fk_and_jacobian_base(robot, q)
    return base_to_body(T, J)


def manipulability(robot: RobotModel, q: ArrayLike) -> F64:
    """Yoshikawa's manipulability ``sqrt(det(J J^T))`` (...,); zero at a singularity.

    For a square Jacobian this is ``|det J|``, which is frame independent."""
    return np.abs(np.linalg.det(jacobian_base(robot, q)))
