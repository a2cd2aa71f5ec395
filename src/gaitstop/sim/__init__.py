"""Simulation: the plants (a pinned foot, MuJoCo's free foot), the closed loop, its record."""
