collisions:
  tc_time: 0
  restitution: 1.01
