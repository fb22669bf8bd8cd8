# expect: missing pose 'home'
poses:
  start:  {xyz_m: [-0.65, -0.25, 0.0], rpy_deg: [180, 0, 90]}
  target: {xyz_m: [-0.65, 0.15, 0.0], rpy_deg: [180, 0, 90]}
