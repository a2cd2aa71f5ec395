# RABBIT (Chevallereau et al.), per leg, as published; the thesis's Table 3.1
# gives masses and lengths only (mu = 0.3, g = 9.8). Centre-of-mass offsets and
# inertias are RABBIT's published values (notes §2), an assumption of gaitstop.
# Lengths m, masses kg, inertia kg m^2 about the sagittal axis through the
# centre of mass, torque limits N m per actuator (two legs: 200 N m per joint
# of the legs-together model, Appendix A).
standing:
  gravity: 9.8
  friction_coefficient: 0.3
  max_normal_force: 700.0
tibia: {length: 0.4, mass: 3.2, com_below_knee: 0.128, inertia: 0.20, radius: 0.025}
femur: {length: 0.4, mass: 6.8, com_below_hip: 0.163, inertia: 0.47, radius: 0.035}
torso: {length: 0.3, mass: 12.0, com_above_hip: 0.20, inertia: 1.33, radius: 0.07}
knee_torque_limit: 100.0
hip_torque_limit: 100.0
