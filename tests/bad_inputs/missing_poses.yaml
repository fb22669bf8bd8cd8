# expect: poses
table_z_m: 0.0
