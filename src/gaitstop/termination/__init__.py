"""Gait termination: walk, the stopping step, the stop impact, then stand (thesis §3.3, §3.7).

:func:`~gaitstop.termination.terminate.terminate` runs the whole sequence,
on the pinned walker or (``plant="mujoco"``) replayed on the MuJoCo walker
and standing there. Its pieces are the stopping step's planner, the
stopping impact, the legs-together reduction to the standing chain, the
MuJoCo replay and its hand-over, the result and its report.
"""
