"""The README's Python examples run as written, and its recovery succeeds (issue 13, item 9)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_readme_examples_run_and_the_recovery_succeeds(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) >= 3
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)  # noqa: S102 - the README's own code
    assert namespace["result"].success, namespace["result"].summary()
    assert namespace["run"].outcome in ("converged", "fell", "diverged", "stalled", "timeout")
    assert "outcome: converged (success)" in capsys.readouterr().out
