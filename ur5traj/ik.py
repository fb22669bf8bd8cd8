"""Inverse kinematics: closed form (all 8 branches, batched), numeric (damped least squares with
an optional nullspace objective) and the branch choice with a reason for every rejected branch.

Branch order of :func:`solve_analytic` (index ``4*s + 2*w + e``):
shoulder ``s`` (0: ``q1 = phi + acos(d4/r) + pi/2``, 1: ``- acos``) x
wrist ``w`` (0: ``q5 = +acos(..)``, 1: ``q5 = -acos(..)``) x
elbow ``e`` (0: ``q3 = +acos(..)``, 1: ``q3 = -acos(..)``).
:data:`BRANCH_LABELS` names them (``"S+ W+ E+"`` ...).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ur5traj import se3
from ur5traj.errors import UnreachableError, UnsupportedRobotError
from ur5traj.kinematics import fk, fk_and_jacobian_base, fk_frames, jacobian_base
from ur5traj.robot import (
    MARKER_PROTRUSION_M,
    MARKER_SHAFT_RADIUS_M,
    MARKER_TIP_RADIUS_M,
    DHTable,
    RobotModel,
)

F64 = NDArray[np.float64]

BRANCH_LABELS: tuple[str, ...] = tuple(
    f"S{'+-'[s]} W{'+-'[w]} E{'+-'[e]}" for s in range(2) for w in range(2) for e in range(2)
)

_UR_ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])
_FAMILY_TOL = 1e-12
# |sin q5| below this is the wrist singularity: q6 is then free and set to q6_singular_rad.
WRIST_SINGULAR_SIN = 1e-9
# Arguments of acos within this of +-1 are clipped (a pose exactly at a workspace boundary).
# 1e-7 absorbs the rounding of ill-conditioned intermediate angles next to a second singularity
# (q6 near the wrist singularity carries ~1e-16/|sin q5| rad, q1 near the shoulder singularity
# ~sqrt(1e-16) rad) with the arm stretched; it costs at most ~2e-8 m on a pose that is out of
# reach by that much.
_ACOS_TOL = 1e-7


# ----------------------------------------------------------------------------- closed form


def ur_family_mismatch(robot: RobotModel) -> str:
    """Why the closed form does not apply to ``robot``'s DH table ("" if it does)."""
    return _robot_constants(robot)[0]


@functools.lru_cache(maxsize=32)
def _robot_constants(robot: RobotModel) -> tuple[str, F64, F64]:
    """(family mismatch, inv(T_base_link0), inv(T_flange_tool)), once per model (models are
    frozen and hashed by identity)."""
    return _family_mismatch(robot), se3.inv_T(robot.T_base_link0), se3.inv_T(robot.T_flange_tool)


def _family_mismatch(robot: RobotModel) -> str:
    dh = robot.dh
    if np.max(np.abs(dh.alpha_rad - _UR_ALPHA)) > _FAMILY_TOL:
        return "alpha must be [pi/2, 0, 0, pi/2, -pi/2, 0]"
    if np.max(np.abs(dh.a_m[[0, 3, 4, 5]])) > _FAMILY_TOL:
        return "a1, a4, a5, a6 must be 0"
    if np.max(np.abs(dh.d_m[[1, 2]])) > _FAMILY_TOL:
        return "d2, d3 must be 0"
    if abs(dh.d_m[5]) < 1e-6 or abs(dh.a_m[1]) < 1e-6 or abs(dh.a_m[2]) < 1e-6:
        return "a2, a3 and d6 must be non-zero"
    return ""


def nominal_family_model(robot: RobotModel) -> RobotModel:
    """The nearest UR-family robot: the calibrated table with its small extra terms zeroed."""
    dh = robot.dh
    a = dh.a_m.copy()
    d = dh.d_m.copy()
    a[[0, 3, 4, 5]] = 0.0
    d[[1, 2]] = 0.0
    return robot.with_dh(DHTable(a, d, _UR_ALPHA.copy(), dh.theta_offset_rad.copy()))


def _acos_pm(x: F64, tol: float = _ACOS_TOL) -> tuple[F64, F64]:
    """(acos(x) with a trailing axis [+, -], validity mask) for x (...,)."""
    ok = np.abs(x) <= 1.0 + tol
    t = np.arccos(np.clip(x, -1.0, 1.0))
    return np.stack([t, -t], axis=-1), np.stack([ok, ok], axis=-1)


def solve_analytic(
    robot: RobotModel,
    T_base_tool: ArrayLike,
    *,
    q6_singular_rad: float = 0.0,
    reach_tolerance: float = _ACOS_TOL,
) -> F64:
    """Every closed-form IK branch: (..., 4, 4) -> (..., 8, 6), NaN rows where a branch does not
    exist, angles wrapped to (-pi, pi], in the branch order of the module docstring.

    At the wrist singularity (``|sin q5| < WRIST_SINGULAR_SIN``, see :func:`wrist_singular`)
    q6 is free; it is set to ``q6_singular_rad`` (or, where that leaves the planar arm no
    solution, the nearest q6 that does) and q2..q4 solved for it, so every returned row
    still reproduces the pose exactly. Raises :class:`UnsupportedRobotError` for a DH table
    outside the UR family (use :func:`solve_branches`, which falls back to numeric polishing).
    ``reach_tolerance`` > 0 returns the nearest configuration for poses just out of reach
    (cosines up to ``1 + reach_tolerance`` clipped): approximate seeds for numeric polishing.
    """
    why, inv_base, inv_tool = _robot_constants(robot)
    if why:
        raise UnsupportedRobotError(robot.name, why)
    T = np.asarray(T_base_tool, dtype=np.float64)
    # Flange in DH frame 0.
    T06 = inv_base @ T @ inv_tool
    if T.shape == (4, 4):
        one = _solve_analytic_one(robot, T06, reach_tolerance)
        if one is not None:
            return one
    a, d = robot.dh.a_m, robot.dh.d_m
    a2, a3, d1, d4, d5, d6 = a[1], a[2], d[0], d[3], d[4], d[5]
    R = T06[..., :3, :3]
    p06 = T06[..., :3, 3]

    # q1: the wrist centre p05 must lie on a circle of radius d4 offset from the base axis.
    p05 = p06 - d6 * R[..., :, 2]
    r = np.hypot(p05[..., 0], p05[..., 1])
    phi = np.arctan2(p05[..., 1], p05[..., 0])
    ratio = np.where(r > 0.0, d4 / np.where(r > 0.0, r, 1.0), np.inf)
    acos1, ok1 = _acos_pm(ratio, reach_tolerance)
    th1 = phi[..., None] + acos1 + np.pi / 2  # (..., 2)
    s1, c1 = np.sin(th1), np.cos(th1)

    # q5 and q6 from the flange axes seen in frame 1: cos q5 is the z1 component of the flange
    # z axis; sin q5 (cos q6, sin q6) is read from the base x and y axes seen in the flange
    # frame. atan2 keeps q5 exact near 0 where acos would lose half the digits.
    c5 = R[..., None, 0, 2] * s1 - R[..., None, 1, 2] * c1  # (..., 2)
    x6 = R[..., None, 0, 0] * s1 - R[..., None, 1, 0] * c1  # sin q5 cos q6
    y6 = -R[..., None, 0, 1] * s1 + R[..., None, 1, 1] * c1  # sin q5 sin q6
    m5 = np.hypot(x6, y6)
    sg = np.array([1.0, -1.0])
    th5 = np.arctan2(sg * m5[..., None], c5[..., None])  # (..., 2, 2): wrist +, -
    ok15 = np.broadcast_to(ok1[..., :, None], th5.shape)
    singular = m5[..., None] < WRIST_SINGULAR_SIN
    th6 = np.where(
        singular,
        q6_singular_rad + robot.dh.theta_offset_rad[5],
        np.arctan2(sg * y6[..., None], sg * x6[..., None]),
    )

    # Planar 3-link problem in frame 1 for q2, q3, q4, in closed form (no 4x4 products): the
    # frame 4 origin is p05 + d5 y5 and its x axis c5 x5 - s5 z5, with y5 = s6 x6 + c6 y6 and
    # x5 = c6 x6 - s6 y6 (x6, y6, z6 the columns of R06).
    s1e, c1e = s1[..., :, None], c1[..., :, None]  # (..., 2, 1)
    col = [[R[..., i, j][..., None, None] for j in range(3)] for i in range(3)]  # r_ij (..., 1, 1)
    wxe, wye, wze = (p05[..., i][..., None, None] for i in range(3))
    s5, cc5 = np.sin(th5), np.cos(th5)

    def planar(th6: F64) -> tuple[F64, F64, F64, NDArray[np.bool_], F64]:
        s6, c6 = np.sin(th6), np.cos(th6)
        vx = wxe + d5 * (s6 * col[0][0] + c6 * col[0][1])
        vy = wye + d5 * (s6 * col[1][0] + c6 * col[1][1])
        py = wze + d5 * (s6 * col[2][0] + c6 * col[2][1]) - d1
        px = c1e * vx + s1e * vy
        c3 = (px * px + py * py - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
        th3, ok3 = _acos_pm(c3, reach_tolerance)  # (..., 2, 2, 2)
        th2 = np.arctan2(py, px)[..., None] - np.arctan2(a3 * np.sin(th3), a2 + a3 * np.cos(th3))
        x4 = [cc5 * (c6 * col[i][0] - s6 * col[i][1]) - s5 * col[i][2] for i in range(3)]
        phi234 = np.arctan2(x4[2], c1e * x4[0] + s1e * x4[1])
        th4 = phi234[..., None] - th2 - th3
        return th2, th3, th4, ok3, c3

    def reach2(t6: F64) -> F64:
        s6, c6 = np.sin(t6), np.cos(t6)
        vx = wxe + d5 * (s6 * col[0][0] + c6 * col[0][1])
        vy = wye + d5 * (s6 * col[1][0] + c6 * col[1][1])
        py = wze + d5 * (s6 * col[2][0] + c6 * col[2][1]) - d1
        px = c1e * vx + s1e * vy
        return px * px + py * py

    th2, th3, th4, ok3, c3 = planar(th6)
    # At the wrist singularity the axes of joints 2, 3, 4 and 6 are parallel but offset by d5:
    # q6 is free, yet not every q6 leaves the planar arm a solution. The planar reach squared is
    # exactly A + B cos(q6) + C sin(q6) there (frame 4 circles the joint 6 axis at radius d5):
    # fit it from three q6 samples and move q6 just inside the reachable interval, as close to
    # the requested q6 as the interval allows.
    need = singular & ~ok3[..., 0]
    if np.any(need):
        f0, f1, f2 = (reach2(np.full(th5.shape, v)) for v in (0.0, np.pi / 2, np.pi))
        A, B, C = 0.5 * (f0 + f2), 0.5 * (f0 - f2), f1 - 0.5 * (f0 + f2)
        h = np.hypot(B, C)
        phi = np.arctan2(C, B)
        lo2 = (abs(a2) - abs(a3)) ** 2
        hi2 = (abs(a2) + abs(a3)) ** 2
        inset = 1e-9 * (hi2 - lo2)
        best = th6.copy()
        best_d = np.full(th6.shape, np.inf)
        for bound in (lo2 + inset, hi2 - inset):
            x = np.clip((bound - A) / np.where(h > 0.0, h, 1.0), -1.0, 1.0)
            for sgn in (1.0, -1.0):
                cand = phi + sgn * np.arccos(x)
                r2 = A + B * np.cos(cand) + C * np.sin(cand)
                inside = (r2 >= lo2) & (r2 <= hi2)
                dist = np.abs(se3.wrap_angle(cand - th6))
                take = need & inside & (dist < best_d)
                best = np.where(take, cand, best)
                best_d = np.where(take, dist, best_d)
        th6 = np.where(need, best, th6)
        r2_, r3_, r4_, rok, rc3 = planar(th6)
        c3 = np.where(need, rc3, c3)
        th2 = np.where(need[..., None], r2_, th2)
        th3 = np.where(need[..., None], r3_, th3)
        th4 = np.where(need[..., None], r4_, th4)
        ok3 = np.where(need[..., None], rok, ok3)

    shape = th3.shape  # (..., 2, 2, 2)
    theta = np.stack(
        [
            np.broadcast_to(th1[..., :, None, None], shape),
            th2,
            th3,
            th4,
            np.broadcast_to(th5[..., None], shape),
            np.broadcast_to(th6[..., None], shape),
        ],
        axis=-1,
    )
    q = se3.wrap_angle(theta - robot.dh.theta_offset_rad)
    ok = ok15[..., None] & ok3
    q = np.where(ok[..., None], q, np.nan)
    # Rows at a workspace boundary (a cosine within 1e-9 of +-1) may have been clipped.
    edge = (np.abs(ratio) > 1.0 - _EDGE)[..., None, None, None] | (np.abs(c3) > 1.0 - _EDGE)[..., None]
    q = q.reshape(T.shape[:-2] + (8, 6))
    if reach_tolerance <= _ACOS_TOL and np.any(edge & ok):
        q = _polish_edges(robot, T, q, (edge & ok).reshape(T.shape[:-2] + (8,)))
    return q


# Cosines this close to +-1 put a branch on the workspace boundary, where clipping within
# _ACOS_TOL may have moved it off the exact pose: such rows are polished numerically.
_EDGE = 1e-9


def _polish_edges(robot: RobotModel, T: F64, q: F64, edge: NDArray[np.bool_]) -> F64:
    """Newton-polish the boundary rows of q (..., 8, 6) onto their poses T (..., 4, 4); a row
    that does not reach its pose to 1e-10 was out of reach and becomes NaN."""
    q = q.copy()
    Tb = np.broadcast_to(T[..., None, :, :], q.shape[:-1] + (4, 4))
    for idx in zip(*np.nonzero(edge)):
        res = solve_numeric(robot, Tb[idx], q[idx], max_restarts=0, max_iterations=20,
                            waypoint_step_m=math.inf, waypoint_step_rad=math.inf)
        q[idx] = se3.wrap_angle(res.q) if res.success else np.nan
    return q


def _solve_analytic_one(robot: RobotModel, T06: F64, reach_tolerance: float) -> F64 | None:
    """:func:`solve_analytic` for one flange pose in frame 0, in scalar arithmetic (five times
    faster than the batched code on a single pose). The planar part uses closed forms for the
    frame 4 origin (``p05 + d5 y5``) and the x4 axis (``c5 x5 - s5 z5``) of the UR family.
    Returns None at the wrist singularity, which the batched code handles."""
    a, d = robot.dh.a_m, robot.dh.d_m
    a2, a3, d1, d4, d5, d6 = float(a[1]), float(a[2]), float(d[0]), float(d[3]), float(d[4]), float(d[5])
    off = robot.dh.theta_offset_rad.tolist()
    (r00, r01, r02, px_), (r10, r11, r12, py_), (r20, r21, r22, pz_) = T06[:3].tolist()
    wx, wy, wz = px_ - d6 * r02, py_ - d6 * r12, pz_ - d6 * r22  # p05
    r = math.hypot(wx, wy)
    out = np.full((8, 6), np.nan)
    if r == 0.0 or abs(d4 / r) > 1.0 + reach_tolerance:
        return out
    acos1 = math.acos(max(-1.0, min(1.0, d4 / r)))
    edge1 = abs(d4 / r) > 1.0 - _EDGE
    edges: list[int] = []
    phi = math.atan2(wy, wx)
    lim3 = 1.0 + reach_tolerance
    two_pi = 2.0 * math.pi
    for i_s, sg1 in enumerate((1.0, -1.0)):
        th1 = phi + sg1 * acos1 + 0.5 * math.pi
        s1, c1 = math.sin(th1), math.cos(th1)
        c5 = r02 * s1 - r12 * c1
        x6 = r00 * s1 - r10 * c1
        y6 = -r01 * s1 + r11 * c1
        m5 = math.hypot(x6, y6)
        if m5 < WRIST_SINGULAR_SIN:
            return None
        for i_w, sg in enumerate((1.0, -1.0)):
            th5 = math.atan2(sg * m5, c5)
            th6 = math.atan2(sg * y6, sg * x6)
            s5, cc5 = math.sin(th5), math.cos(th5)
            s6, c6 = math.sin(th6), math.cos(th6)
            # frame 4 origin = p05 + d5 y5, y5 = s6 x6 + c6 y6 (columns of R06)
            vx = wx + d5 * (s6 * r00 + c6 * r01)
            vy = wy + d5 * (s6 * r10 + c6 * r11)
            vz = wz + d5 * (s6 * r20 + c6 * r21) - d1
            px = c1 * vx + s1 * vy
            py = vz
            c3 = (px * px + py * py - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
            if abs(c3) > lim3:
                continue
            acos3 = math.acos(max(-1.0, min(1.0, c3)))
            if edge1 or abs(c3) > 1.0 - _EDGE:
                edges += [4 * i_s + 2 * i_w, 4 * i_s + 2 * i_w + 1]
            # x4 = c5 x5 - s5 z5, x5 = c6 x6 - s6 y6: its angle in the plane of frame 1
            x4x = cc5 * (c6 * r00 - s6 * r01) - s5 * r02
            x4y = cc5 * (c6 * r10 - s6 * r11) - s5 * r12
            x4z = cc5 * (c6 * r20 - s6 * r21) - s5 * r22
            phi234 = math.atan2(x4z, c1 * x4x + s1 * x4y)
            base = math.atan2(py, px)
            for i_e, sg3 in enumerate((1.0, -1.0)):
                th3 = sg3 * acos3
                th2 = base - math.atan2(a3 * math.sin(th3), a2 + a3 * math.cos(th3))
                th4 = phi234 - th2 - th3
                row = out[4 * i_s + 2 * i_w + i_e]
                for j, th in enumerate((th1, th2, th3, th4, th5, th6)):
                    v = math.fmod(th - off[j] + math.pi, two_pi)
                    v = v + two_pi if v < 0.0 else v
                    v -= math.pi
                    row[j] = v + two_pi if v <= -math.pi else v
    if edges and reach_tolerance <= _ACOS_TOL:
        mask = np.zeros(8, dtype=bool)
        mask[edges] = True
        T = robot.T_base_link0 @ T06 @ robot.T_flange_tool
        out = _polish_edges(robot, T, out, mask)
    return out


def wrist_singular(q: ArrayLike, *, tol: float = 1e-6) -> NDArray[np.bool_]:
    """True where ``|sin q5| < tol`` (..., 6) -> (...,): q6 and q4 then share one axis."""
    q = np.asarray(q, dtype=np.float64)
    return np.abs(np.sin(q[..., 4])) < tol


# ----------------------------------------------------------------------------- numeric


class NullspaceObjective(Protocol):
    """A secondary objective to increase inside the Jacobian's nullspace."""

    def gradient(self, robot: RobotModel, q: F64) -> F64:
        """Ascent direction of the objective at q (6,)."""
        ...


class JointCentering:
    """Keep joints near the middle of their position ranges: ``-sum(((q - mid)/half)^2)/2``."""

    def gradient(self, robot: RobotModel, q: F64) -> F64:
        lo, hi = robot.limits.position_rad[:, 0], robot.limits.position_rad[:, 1]
        half = 0.5 * (hi - lo)
        return -(q - 0.5 * (lo + hi)) / (half * half)


class ReferencePosture:
    """Stay close to a reference configuration: ``-|q - q_ref|^2 / 2``."""

    def __init__(self, q_ref_rad: ArrayLike) -> None:
        self.q_ref_rad = np.asarray(q_ref_rad, dtype=np.float64)

    def gradient(self, robot: RobotModel, q: F64) -> F64:
        return -(q - self.q_ref_rad)


class Manipulability:
    """Increase the translational manipulability ``sqrt(det(Jv Jv^T))`` (central differences)."""

    def __init__(self, step_rad: float = 1e-6) -> None:
        self.step_rad = step_rad

    def gradient(self, robot: RobotModel, q: F64) -> F64:
        h = self.step_rad
        Q = q + np.concatenate([np.eye(6) * h, -np.eye(6) * h])
        Jv = jacobian_base(robot, Q)[:, :3, :]
        m = np.sqrt(np.maximum(np.linalg.det(Jv @ np.swapaxes(Jv, -1, -2)), 0.0))
        return (m[:6] - m[6:]) / (2.0 * h)


class IKResult(NamedTuple):
    q: F64
    success: bool
    iterations: int
    position_error_m: float
    orientation_error_rad: float
    restarts: int


def _rotvec_one(R: F64) -> F64:
    """``se3.so3_log`` for one matrix, in scalar arithmetic (the numeric IK's inner loop);
    hands the rare case near pi to the batched version."""
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    if c < -0.9:
        return se3.so3_log(R)
    sx = 0.5 * (R[2, 1] - R[1, 2])
    sy = 0.5 * (R[0, 2] - R[2, 0])
    sz = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(sx * sx + sy * sy + sz * sz)
    theta = math.atan2(s, c)
    k = 1.0 + theta * theta / 6.0 if theta < 1e-3 else theta / s
    return np.array([sx * k, sy * k, sz * k])


def _pose_residual(T: F64, T_goal: F64) -> F64:
    """[p_goal - p; log(R_goal R^T)] in the base frame (6,)."""
    e = np.empty(6)
    e[:3] = T_goal[:3, 3] - T[:3, 3]
    e[3:] = _rotvec_one(T_goal[:3, :3] @ T[:3, :3].T)
    return e


def _interpolate_pose(T0: F64, T1: F64, s: float) -> F64:
    R = se3.slerp(T0[:3, :3], T1[:3, :3], np.float64(s))
    return se3.make_T(R, (1.0 - s) * T0[:3, 3] + s * T1[:3, 3])


def _dls(
    robot: RobotModel,
    T_goal: F64,
    q: F64,
    *,
    rows: slice,
    tol_m: float,
    tol_rad: float,
    max_iterations: int,
    nullspace: NullspaceObjective | None,
    nullspace_gain: float,
    max_step_rad: float,
) -> tuple[F64, bool, int, float, float]:
    """Levenberg-Marquardt damped least squares from q. Damping is ``k * |e|^2``, k adapted by
    accepted / rejected steps, so steps shrink to Gauss-Newton steps as the error vanishes."""
    T, J = fk_and_jacobian_base(robot, q)
    e = _pose_residual(T, T_goal)[rows]
    cost = float(e @ e)
    k = 1e-2
    iterations = 0
    null_iters = 0
    history: list[float] = []
    for iterations in range(1, max_iterations + 1):
        ep = float(np.linalg.norm(e[:3]))
        ew = float(np.linalg.norm(e[3:])) if e.shape[0] > 3 else 0.0
        converged = ep <= tol_m and ew <= tol_rad
        Jr = J[rows]
        lam = k * cost + 1e-14
        JJt = Jr @ Jr.T
        JJt.flat[:: JJt.shape[0] + 1] += lam
        dq = Jr.T @ np.linalg.solve(JJt, e)
        if nullspace is not None and null_iters < max_iterations // 2:
            g = nullspace_gain * nullspace.gradient(robot, q)
            J_pinv = np.linalg.pinv(Jr, rcond=1e-6)
            dn = g - J_pinv @ (Jr @ g)
            if converged and float(np.linalg.norm(dn)) < 1e-7:
                return q, True, iterations - 1, ep, ew
            dq = dq + dn
            null_iters += 1
        elif converged:
            return q, True, iterations - 1, ep, ew
        n = float(np.max(np.abs(dq)))
        if n > max_step_rad:
            dq *= max_step_rad / n
        q_new = q + dq
        T_new, J_new = fk_and_jacobian_base(robot, q_new)
        e_new = _pose_residual(T_new, T_goal)[rows]
        cost_new = float(e_new @ e_new)
        if cost_new < cost or (nullspace is not None and cost_new <= max(cost, tol_m * tol_m)):
            q, J, e, cost = q_new, J_new, e_new, cost_new
            k = max(k * 0.3, 1e-9)
        else:
            k = min(k * 10.0, 1e6)
        # Stalled in a local minimum (no 10% gain in 12 iterations while still far): give up
        # early so the caller can restart from elsewhere.
        history.append(cost)
        if len(history) > 12 and cost > 1e-6 and cost > 0.9 * history[-13]:
            break
    ep = float(np.linalg.norm(e[:3]))
    ew = float(np.linalg.norm(e[3:])) if e.shape[0] > 3 else 0.0
    return q, ep <= tol_m and ew <= tol_rad, iterations, ep, ew


def solve_numeric(
    robot: RobotModel,
    T_base_tool: ArrayLike,
    q0: ArrayLike,
    *,
    nullspace: NullspaceObjective | None = None,
    nullspace_gain: float = 0.1,
    position_only: bool = False,
    rng: np.random.Generator | None = None,
    tol_m: float = 1e-10,
    tol_rad: float = 1e-10,
    max_iterations: int = 100,
    max_restarts: int = 20,
    waypoint_step_m: float = 0.3,
    waypoint_step_rad: float = 1.0,
    max_step_rad: float = 0.5,
) -> IKResult:
    """Numeric IK for any DH table (calibrated robots included).

    Damped least squares on ``[position; orientation]`` residuals in the base frame. A far
    target is approached through intermediate poses (linear position, slerp orientation), as the
    seed homework's ``compute_IK_position`` does. ``nullspace`` adds a secondary objective
    projected into the Jacobian's nullspace (``compute_IK_position_nullspace``); with a full
    6-D pose the nullspace is empty away from singularities, so it matters mostly with
    ``position_only=True``. If a solve stalls it restarts from configurations drawn from
    ``rng`` (default ``numpy.random.default_rng(0)``: reproducible).
    """
    T_goal = np.asarray(T_base_tool, dtype=np.float64)
    q = np.array(q0, dtype=np.float64)
    rows = slice(0, 3) if position_only else slice(0, 6)
    tol_rad_eff = math.inf if position_only else tol_rad
    kw = dict(
        rows=rows,
        nullspace=nullspace,
        nullspace_gain=nullspace_gain,
        max_step_rad=max_step_rad,
    )
    total_iters = 0
    # Intermediate waypoints for far targets.
    T0 = fk(robot, q)
    e0 = _pose_residual(T0, T_goal)
    dp, dang = float(np.linalg.norm(e0[:3])), float(np.linalg.norm(e0[3:]))
    n_way = int(max(math.ceil(dp / waypoint_step_m), 0 if position_only else math.ceil(dang / waypoint_step_rad), 1))
    for i in range(1, n_way):
        T_i = _interpolate_pose(T0, T_goal, i / n_way)
        q_i, _, it, _, _ = _dls(
            robot, T_i, q, tol_m=1e-3, tol_rad=1e-2, max_iterations=4, **kw  # type: ignore[arg-type]
        )
        total_iters += it
        q = q_i
    restarts = 0
    while True:
        q_sol, ok, it, ep, ew = _dls(
            robot, T_goal, q, tol_m=tol_m, tol_rad=tol_rad_eff, max_iterations=max_iterations, **kw  # type: ignore[arg-type]
        )
        total_iters += it
        if ok or restarts >= max_restarts:
            break
        if rng is None:
            rng = np.random.default_rng(0)
        lo = np.maximum(robot.limits.position_rad[:, 0], -np.pi)
        hi = np.minimum(robot.limits.position_rad[:, 1], np.pi)
        q = rng.uniform(lo, hi)
        restarts += 1
    return IKResult(q_sol, bool(ok), total_iters, ep, ew if not position_only else float("nan"), restarts)


def solve_branches(robot: RobotModel, T_base_tool: ArrayLike) -> F64:
    """All 8 branches (8, 6) for any robot: the closed form where it applies, otherwise the
    closed form of the nearest UR-family table polished numerically on the real one (rows
    that do not converge are NaN)."""
    if not ur_family_mismatch(robot):
        return solve_analytic(robot, T_base_tool)
    T = np.asarray(T_base_tool, dtype=np.float64)
    seeds = solve_analytic(nominal_family_model(robot), T, reach_tolerance=0.05)
    out = np.full((8, 6), np.nan)
    for b in range(8):
        if np.all(np.isfinite(seeds[b])):
            res = solve_numeric(robot, T, seeds[b], max_restarts=0, waypoint_step_m=np.inf,
                                waypoint_step_rad=np.inf)
            if res.success:
                out[b] = res.q
    return out


# ----------------------------------------------------------------------------- choice


class IKChoice(NamedTuple):
    q: F64  # (6,) the chosen configuration, the 2*pi-equivalent nearest to q_current
    branch: int
    rejected: tuple[tuple[int, str], ...]  # (branch, reason) for every unusable branch
    candidates: F64  # (8, 6) each branch shifted to its nearest in-limit equivalent (NaN if none)


def _nearest_equivalent(robot: RobotModel, q: F64, q_ref: F64) -> F64:
    """Per joint, the ``q + 2 pi k`` within position limits nearest to q_ref; NaN if none."""
    k = np.arange(-2, 3) * 2.0 * np.pi
    options = q[..., None] + k  # (..., 6, 5)
    lo = robot.limits.position_rad[:, 0, None]
    hi = robot.limits.position_rad[:, 1, None]
    inside = (options >= lo - 1e-12) & (options <= hi + 1e-12)
    # Ties (an angle exactly pi away) go to the smaller magnitude.
    dist = np.where(inside, np.abs(options - q_ref[..., None]) + 1e-9 * np.abs(options), np.inf)
    best = np.argmin(dist, axis=-1)
    chosen = np.take_along_axis(options, best[..., None], axis=-1)[..., 0]
    return np.where(np.isfinite(np.min(dist, axis=-1)), chosen, np.nan)


def branch_reasons(
    robot: RobotModel,
    candidates: ArrayLike,
    q_current: ArrayLike,
    *,
    table_z_m: float,
    joint_margin_m: float = 0.05,
    q4_limit_rad: float = math.radians(135.0),
) -> tuple[F64, tuple[str, ...]]:
    """Shift each branch to its nearest in-limit equivalent and give the reason it is unusable
    ("" for a feasible branch). Returns ((8, 6) shifted, 8 reasons)."""
    cand = np.asarray(candidates, dtype=np.float64)
    q_ref = np.asarray(q_current, dtype=np.float64)
    shifted = _nearest_equivalent(robot, cand, q_ref)
    finite = np.all(np.isfinite(cand), axis=-1)
    frames = fk_frames(robot, np.where(np.isfinite(cand), cand, 0.0))
    tool_z = (frames[:, 6] @ robot.T_flange_tool)[:, 2, 3]
    joint_z = frames[:, 2:6, 2, 3]  # origins of joints 3..6 (DH frames 2..5)
    # Lowest point of every link capsule that moves with the joints from 2 on (the base and
    # shoulder housings cannot change height).
    movable = [c for c in robot.capsules if c.frame >= 2]
    capsule_low = np.empty((cand.shape[0], len(movable)))
    for i, c in enumerate(movable):
        F = frames[:, c.frame]
        z0 = F[:, 2, :3] @ np.asarray(c.p0_m) + F[:, 2, 3]
        z1 = F[:, 2, :3] @ np.asarray(c.p1_m) + F[:, 2, 3]
        capsule_low[:, i] = np.minimum(z0, z1) - c.radius_m
    # The marker's shaft, from the flange to the centre of its tip sphere (the tip itself is
    # meant to touch): a tilted pen can lay it on the table.
    T_ft = robot.T_flange_tool
    has_shaft = float(np.linalg.norm(T_ft[:3, 3])) > 1e-9
    tip_centre = T_ft @ np.array([0.0, 0.0, MARKER_PROTRUSION_M - MARKER_TIP_RADIUS_M, 1.0])
    F6 = frames[:, 6]
    shaft_low = np.minimum(F6[:, 2, 3], F6[:, 2, :] @ tip_centre) - MARKER_SHAFT_RADIUS_M
    reasons: list[str] = []
    for b in range(cand.shape[0]):
        if not finite[b]:
            reasons.append("no solution on this branch (out of reach)")
            continue
        if tool_z[b] < table_z_m - 1e-6:
            reasons.append(f"tool tip {1000 * (table_z_m - tool_z[b]):.1f} mm below the table")
            continue
        bad_joint = np.flatnonzero(~np.isfinite(shifted[b]))
        if bad_joint.size:
            j = int(bad_joint[0])
            lo, hi = np.degrees(robot.limits.position_rad[j])
            reasons.append(f"joint {j + 1} has no angle within its limits [{lo:.0f}, {hi:.0f}] deg")
            continue
        q4 = float(se3.wrap_angle(cand[b, 3]))
        if abs(q4) > q4_limit_rad + 1e-12:
            reasons.append(
                f"joint 4 at {math.degrees(q4):.1f} deg is outside +-{math.degrees(q4_limit_rad):.0f}"
                " deg (the wrist would hit the upper arm)"
            )
            continue
        if has_shaft and shaft_low[b] < table_z_m:
            reasons.append(
                f"the marker's shaft {1000 * (table_z_m - shaft_low[b]):.1f} mm into the table"
                " (the pen is tilted too far for its tip to reach)"
            )
            continue
        hit = capsule_low[b] < table_z_m
        if np.any(hit):
            i = int(np.argmin(capsule_low[b]))
            reasons.append(
                f"link {movable[i].frame} housing {1000 * (table_z_m - capsule_low[b, i]):.0f} mm"
                " into the table"
            )
            continue
        low = joint_z[b] < table_z_m + joint_margin_m
        if np.any(low):
            j = int(np.flatnonzero(low)[0])
            reasons.append(
                f"joint {j + 3} origin {1000 * (joint_z[b, j] - table_z_m):.0f} mm above the table,"
                f" needs {1000 * joint_margin_m:.0f} mm"
            )
            continue
        reasons.append("")
    return shifted, tuple(reasons)


def choose(
    robot: RobotModel,
    candidates: ArrayLike,
    q_current: ArrayLike,
    *,
    table_z_m: float,
    joint_margin_m: float = 0.05,
    q4_limit_rad: float = math.radians(135.0),
    pose_name: str = "pose",
) -> IKChoice:
    """The seeds' branch filter made explicit, then the feasible branch nearest to q_current.

    A branch is feasible when it exists, the tool tip is not below the table, every joint has a
    2*pi-equivalent within its position limits, joint 4 (wrapped) is within ``+-q4_limit_rad``,
    neither the marker's shaft nor any link housing (the robot's capsules) reaches into the
    table, and the origins of joints 3 to 6 are at least ``joint_margin_m`` above it. Raises
    :class:`UnreachableError` listing every branch's reason when none is feasible."""
    q_ref = np.asarray(q_current, dtype=np.float64)
    shifted, reasons = branch_reasons(
        robot,
        candidates,
        q_ref,
        table_z_m=table_z_m,
        joint_margin_m=joint_margin_m,
        q4_limit_rad=q4_limit_rad,
    )
    feasible = [b for b, r in enumerate(reasons) if not r]
    rejected = tuple((b, r) for b, r in enumerate(reasons) if r)
    if not feasible:
        raise UnreachableError(pose_name, rejected)
    dist = [float(np.linalg.norm(shifted[b] - q_ref)) for b in feasible]
    best = feasible[int(np.argmin(dist))]
    return IKChoice(shifted[best].copy(), best, rejected, shifted)


def solve_and_choose(
    robot: RobotModel,
    T_base_tool: ArrayLike,
    q_current: ArrayLike,
    *,
    table_z_m: float,
    pose_name: str = "pose",
    **filters: float,
) -> IKChoice:
    """:func:`solve_branches` then :func:`choose`."""
    return choose(
        robot,
        solve_branches(robot, T_base_tool),
        q_current,
        table_z_m=table_z_m,
        pose_name=pose_name,
        **filters,
    )


__all__: Sequence[str] = (
    "BRANCH_LABELS",
    "IKChoice",
    "IKResult",
    "JointCentering",
    "Manipulability",
    "ReferencePosture",
    "branch_reasons",
    "choose",
    "solve_analytic",
    "solve_and_choose",
    "solve_branches",
    "solve_numeric",
    "wrist_singular",
)
