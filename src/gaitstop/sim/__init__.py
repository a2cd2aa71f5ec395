"""Simulation: integrators and (later) the closed-loop plant."""
