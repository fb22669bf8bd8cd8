# expect: mapping
- home
- start
