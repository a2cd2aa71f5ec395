# Four-link standing chain: tibias, femurs, lower torso, upper torso.
# Units as in acrobot.yaml.
standing:
  gravity: 9.81
  friction_coefficient: 0.6
  max_normal_force: 700.0
links:
  - {name: tibias, length: 0.4, mass: 6.4, com: 0.272, inertia: 0.40, torque_limit: 0.0, joint: pivot, radius: 0.03}
  - {name: femurs, length: 0.4, mass: 13.6, com: 0.237, inertia: 0.94, torque_limit: 200.0, joint: knee, radius: 0.04}
  - {name: lower_torso, length: 0.3, mass: 8.0, com: 0.15, inertia: 0.30, torque_limit: 200.0, joint: hip, radius: 0.06}
  - {name: upper_torso, length: 0.3, mass: 4.0, com: 0.15, inertia: 0.12, torque_limit: 100.0, joint: waist, radius: 0.05}
