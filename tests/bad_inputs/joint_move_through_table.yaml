# expect: segment 'a->b': the joint move
tool: {xyz_m: [0, 0, 0.10]}
poses:
  home:   {joints_deg: [0, -90, 90, -90, -90, 0]}
  a: {xyz_m: [-0.35, 0.10, 0.01], rpy_deg: [180, 0, 90]}
  b: {xyz_m: [-0.75, -0.10, 0.01], rpy_deg: [180, 0, 90]}
sequence: [{ptp: a}, {ptp: b}, {ptp: home}]
