"""ur5traj: plan and simulate UR5 place-and-mark motions.

The numerics (se3, robot, kinematics, ik, sequence, ptp, lin, plan, controllers) are pure
functions over numpy arrays and frozen dataclasses; only cli.py talks to the terminal.
"""

__version__ = "0.1.0"
