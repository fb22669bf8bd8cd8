# Draw a 0.12 m square on the table with an explicit sequence of moves.
#
# With an explicit sequence, only home is required; start and target (and gesture) are for the
# default place_and_mark sequence. Each step is a one-key mapping:
#   {ptp: NAME}  joint-space move (jerk-limited, time-optimal) to pose NAME
#   {lin: NAME}  straight tool line to pose NAME (at most limits.tool_speed_m_s)
# The arm starts at home; each step moves from where the previous one ended. NAME is a pose
# below (or start_hover / target_hover when start / target are given).
#
# The square (centre (-0.72, -0.04) m on the table, marker straight down) and above_a are all
# reached on home's IK branch along every side, joint 4 within 130 deg.

name: square
robot: ur5
tool: {xyz_m: [0.0, 0.0, 0.10]}
table_z_m: 0.0

poses:
  home:     {joints_deg: [0, -90, 90, -90, -90, 0]}
  above_a:  {xyz_m: [-0.66, -0.10, 0.10], rpy_deg: [180, 0, 90]}   # 0.10 m above corner_a
  corner_a: {xyz_m: [-0.66, -0.10, 0.0], rpy_deg: [180, 0, 90]}
  corner_b: {xyz_m: [-0.66, 0.02, 0.0], rpy_deg: [180, 0, 90]}
  corner_c: {xyz_m: [-0.78, 0.02, 0.0], rpy_deg: [180, 0, 90]}
  corner_d: {xyz_m: [-0.78, -0.10, 0.0], rpy_deg: [180, 0, 90]}

limits: {speed_scale: 1.0, tool_speed_m_s: 0.1}   # draw slowly
control_rate_hz: 125

sequence:
  - {ptp: above_a}
  - {lin: corner_a}    # pen down
  - {lin: corner_b}
  - {lin: corner_c}
  - {lin: corner_d}
  - {lin: corner_a}    # close the square
  - {lin: above_a}     # pen up
  - {ptp: home}
