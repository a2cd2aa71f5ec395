# Standing options for example-robot-data's Bolt (the URDF comes from that
# package). Bolt's legs are merged and its hip abduction (HAA) joints locked.
standing:
  gravity: 9.81
  friction_coefficient: 0.6
  max_normal_force: 100.0
