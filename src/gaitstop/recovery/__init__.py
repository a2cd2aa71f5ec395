"""Recovery: bring a standing biped from a pushed state to x* (:func:`stabilize`).

The controller factory, the named initial states and the run's report on
disk; the controllers themselves are in :mod:`gaitstop.control`.
"""
