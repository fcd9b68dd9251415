"""The optimiser problem files the design tests share."""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: Two objectives, one constraint, 48 evaluations over a 27-pose workspace.
PROBLEM = """\
variant = "3ups_pu"
[run]
evaluations = 48
population = 16
seed = 2
[[parameters]]
name = "rb"
lower = 0.1
upper = 0.3
[[parameters]]
name = "rp"
lower = 0.04
upper = 0.15
[[objectives]]
name = "worst_compliance"
[[objectives]]
name = "installation_radius"
[[constraints]]
name = "leg_clearance"
bound = 0.09
[workspace]
grid = ["z=0.6:1.0:3", "theta2=-20:20:3deg", "theta3=-20:20:3deg"]
"""

#: The same, smaller: 16 evaluations over a 4-pose workspace.
SMALL_PROBLEM = (PROBLEM.replace("evaluations = 48", "evaluations = 16")
                 .replace("population = 16", "population = 8").replace("seed = 2", "seed = 1")
                 .replace("bound = 0.09", "bound = 0.05")
                 .replace('grid = ["z=0.6:1.0:3", "theta2=-20:20:3deg", "theta3=-20:20:3deg"]',
                          'grid = ["z=0.6:1.0:2", "theta2=-10:10:2deg"]'))


def problem_file(folder: Path, text: str = PROBLEM, name: str = "problem.toml") -> Path:
    """``text`` written to ``folder / name``."""
    path = folder / name
    path.write_text(text)
    return path


class InterruptedRunError(Exception):
    """Raised by a progress callback to stop an optimiser run half way."""


def assert_resumes_to(whole: Any, problem: Any, tmp_path: Path, *, stop_at: int, **options: Any) -> None:
    """A run stopped after ``stop_at`` evaluations, then resumed from its checkpoint, is ``whole``."""
    import numpy as np
    import pytest

    from upspu_pin.design import optimize

    def stop(done: int, total: int) -> None:
        if done >= stop_at:
            raise InterruptedRunError

    checkpoint = tmp_path / "run.json"
    with pytest.raises(InterruptedRunError):
        optimize(problem, checkpoint=checkpoint, progress=stop, **options)
    resumed = optimize(problem, checkpoint=checkpoint, resume=True, **options)
    np.testing.assert_array_equal(resumed.X, whole.X)
    np.testing.assert_array_equal(resumed.objectives, whole.objectives)
    np.testing.assert_array_equal(resumed.front, whole.front)


def assert_a_client_gives_the_same_run(problem: Any, **options: Any) -> None:
    """``optimize`` on a Dask client (two in-process workers) repeats the in-process run exactly."""
    import numpy as np
    import pytest

    from upspu_pin.design import optimize

    distributed = pytest.importorskip("distributed")
    here = optimize(problem, **options)
    with distributed.Client(processes=False, n_workers=2, threads_per_worker=1,
                            dashboard_address=None) as client:
        there = optimize(problem, client=client, **options)
    np.testing.assert_array_equal(there.X, here.X)
    np.testing.assert_array_equal(there.objectives, here.objectives)
