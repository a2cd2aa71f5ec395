"""Gait termination: walk, the stopping step, the stop impact, then stand (thesis §3.3, §3.7).

:func:`~gaitstop.termination.terminate.terminate` runs the whole sequence;
its pieces are the stopping step's planner, the stopping impact, the
legs-together reduction to the standing chain, the MuJoCo replay, the result
and its report.
"""
