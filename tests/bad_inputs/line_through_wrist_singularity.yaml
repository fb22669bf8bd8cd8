# expect: wrist singularity (q5 = 0)
# A straight line whose IK has to pass q5 = 0 (the wrist singularity) on the branch it starts on.
tool: {xyz_m: [0, 0, 0.10]}
table_z_m: 0.0
poses:
  home:   {joints_deg: [17.1887, -68.7549, 80.2141, -57.2958, -8.5944, 11.4592]}
  far:    {xyz_m: [-0.51186, -0.46127, 0.36095], rpy_deg: [82.5852, 33.8312, 7.0337]}
sequence: [{lin: far}]
