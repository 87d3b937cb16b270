"""The README's "Test your own controller" example runs as written and says what it claims."""

from __future__ import annotations

import re

import numpy as np
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def example_block() -> str:
    text = README.read_text()
    marker = text.index("<!-- example: own-controller")
    return re.search(r"```python\n(.*?)```", text[marker:], re.S).group(1)


def test_the_readme_controller_example_runs_and_its_controller_sees_the_reference(capsys):
    namespace: dict = {"__name__": "readme_example"}
    exec(compile(example_block(), "README.md example", "exec"), namespace)
    shipped, mine = namespace["shipped"], namespace["mine"]
    assert shipped.status == mine.status == "ok"
    assert list(mine.controller.values()) == ["readme_example:SquatPD"]
    # the reference reaches a user's controller: the PD follows the 0-110 deg squat (a controller
    # blind to it would hold the start and miss by ~55 deg on average)
    knee = "mean_abs_error_knee_deg_after"
    assert mine.metrics[knee] < 1.0
    # what it computed is what it was given: its recorded error is reference - encoder, tick for tick
    tr = mine.trace
    assert np.array_equal(tr["controller/knee_error"], tr["reference/knee"] - tr["sensors/knee_angle"])
    printed = capsys.readouterr().out.splitlines()
    assert len(printed) == 2 and all(line.endswith(" deg") for line in printed)
