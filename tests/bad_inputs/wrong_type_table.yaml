# expect: table_z_m
table_z_m: low
poses:
  home:   {joints_deg: [0, -90, 90, -90, -90, 0]}
  start:  {xyz_m: [-0.65, -0.25, 0.0], rpy_deg: [180, 0, 90]}
  target: {xyz_m: [-0.65, 0.15, 0.0], rpy_deg: [180, 0, 90]}
