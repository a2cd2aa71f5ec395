# Two-link Acrobot-like standing chain: both legs as one link, torso on top.
# Lengths m, masses kg, com m from the link's lower joint, inertia kg m^2 about
# the sagittal axis through the centre of mass, torque_limit N m.
standing:
  gravity: 9.81
  friction_coefficient: 0.6
  max_normal_force: 700.0
links:
  - {name: legs, length: 0.8, mass: 20.0, com: 0.5, inertia: 1.3, torque_limit: 0.0, joint: pivot, radius: 0.04}
  - {name: torso, length: 0.6, mass: 12.0, com: 0.2, inertia: 1.33, torque_limit: 200.0, joint: hip, radius: 0.06}
