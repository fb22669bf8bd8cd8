"""Plan and Segment types, and ``build_plan(task)`` gluing IK, the sequence, ruckig and toppra.

A plan is one trajectory sampled at the control rate, continuous across segments (every
segment starts and ends at rest), plus the named poses it passes through.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ur5traj.robot import JointLimits, RobotModel

F64 = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Samples at a fixed period: ``t_s`` (N,), ``q_rad``/``qd_rad_s``/``qdd_rad_s2`` (N, 6)."""

    dt_s: float
    t_s: F64
    q_rad: F64
    qd_rad_s: F64
    qdd_rad_s2: F64

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if self.t_s.size else 0.0

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


@dataclass(frozen=True)
class Segment:
    """One move of the sequence. Samples ``i_start..i_end`` (inclusive) of the plan belong to it;
    sample ``i_start`` is shared with the previous segment's last sample."""

    name: str
    kind: str  # "ptp" | "lin"
    from_pose: str
    to_pose: str
    t_start_s: float
    t_end_s: float
    i_start: int
    i_end: int
    branch: int  # IK branch of the end pose (ik.BRANCH_LABELS), -1 for a joint-space pose

    @property
    def duration_s(self) -> float:
        return self.t_end_s - self.t_start_s


@dataclass(frozen=True, eq=False)
class NamedPose:
    """A waypoint: its joint configuration, tool pose, IK branch and the rejected branches."""

    name: str
    q_rad: F64  # (6,)
    T_base_tool: F64  # (4, 4)
    branch: int  # -1 when given in joints or derived in joint space
    rejected: tuple[tuple[int, str], ...] = ()


@dataclass(frozen=True, eq=False)
class Plan:
    """A timed, limit-respecting plan. ``robot`` carries the task's tool; ``limits`` are the
    limits the plan was made within (the robot's, after ``speed_scale``); ``task`` is the
    resolved :class:`ur5traj.task.Task`."""

    task: object
    robot: RobotModel
    limits: JointLimits
    poses: Mapping[str, NamedPose]
    segments: tuple[Segment, ...]
    trajectory: Trajectory

    @functools.cached_property
    def T_base_tool_ref(self) -> F64:
        """Reference tool pose at every sample (N, 4, 4)."""
        from ur5traj.kinematics import fk

        return fk(self.robot, self.trajectory.q_rad)

    @functools.cached_property
    def body_twist_ref(self) -> F64:
        """Reference body twist ``J_b(q) qd`` at every sample (N, 6), rows [v; w] in the tool frame."""
        from ur5traj.kinematics import jacobian_body

        J = jacobian_body(self.robot, self.trajectory.q_rad)
        return np.einsum("nij,nj->ni", J, self.trajectory.qd_rad_s)

    @property
    def duration_s(self) -> float:
        return self.trajectory.duration_s

    def segment_at(self, i: int) -> Segment:
        """The segment sample ``i`` belongs to (the later one at a shared boundary sample)."""
        for seg in reversed(self.segments):
            if seg.i_start <= i:
                return seg
        return self.segments[0]
