# expect: line 3
poses:
  home: {joints_deg: [0, -90, 90, -90, -90, 0]
  start: {xyz_m: [1, 2, 3]
