"""Simulation: the plant protocol and plants, perturbations, and the closed loop."""
