"""The README's Python examples run as written, and its recovery succeeds (issue 13, item 9).

The walk → stop → stand block is run by tests/termination/test_late_stop.py,
whose checks all read its one run.
"""

from helpers import WALK_STOP_STAND, readme_python_blocks, run_readme_blocks


def test_the_readme_examples_run_and_the_recovery_succeeds(capsys):
    blocks = readme_python_blocks()
    assert len(blocks) >= 3 and sum(WALK_STOP_STAND in block for block in blocks) == 1
    namespace = run_readme_blocks([b for b in blocks if WALK_STOP_STAND not in b], {})
    assert namespace["result"].success, namespace["result"].summary()
    assert namespace["run"].outcome in ("converged", "fell", "diverged", "stalled", "timeout")
    assert "outcome: converged (success)" in capsys.readouterr().out
