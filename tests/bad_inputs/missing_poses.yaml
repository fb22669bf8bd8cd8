# expect: missing required key 'poses'
table_z_m: 0.0
