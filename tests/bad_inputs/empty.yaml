# expect: empty task file
