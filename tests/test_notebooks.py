"""Every notebook in notebooks/ runs top to bottom, and is committed with its outputs cleared."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
PATHS = sorted(NOTEBOOKS.glob("*.ipynb"))
#: Seconds a notebook may take in all, and one cell at most, on a machine as fast as the one
#: they were measured on; both follow the machine (:func:`machine_slowness`), so that a loaded
#: or slow machine does not fail a notebook that works.
NOTEBOOK_TIMEOUT = 120.0
CELL_TIMEOUT = 90.0
#: Seconds of :func:`_reference_work` on the 2-core machine the timeouts were set on.
REFERENCE_SECONDS = 0.1  # measured: 0.093-0.095 s (load average about 4)

nbformat = pytest.importorskip("nbformat")


def _reference_work() -> float:
    """Seconds of a fixed piece of the notebooks' own work: per-pose models at 3000 poses."""
    import numpy as np

    import upspu_pin as up

    robot = up.load("3ups_pu")
    poses = np.array(up.VARIANTS["3ups_pu"].home) + np.linspace(-0.05, 0.05, 3000)[:, None]
    start = time.perf_counter()
    for q in poses:
        up.stiffness_models(robot, q)
    return time.perf_counter() - start


@pytest.fixture(scope="module")
def machine_slowness() -> float:
    """How much slower than the reference machine this one runs now (at least 1)."""
    return max(1.0, min(_reference_work(), _reference_work()) / REFERENCE_SECONDS)


def test_there_are_notebooks() -> None:
    assert any(p.name == "01_paper_reproduction.ipynb" for p in PATHS)


@pytest.mark.parametrize("path", PATHS, ids=[p.name for p in PATHS])
def test_committed_with_outputs_cleared(path: Path) -> None:
    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert cell.outputs == [], f"cell {i} has outputs"
            assert cell.execution_count is None, f"cell {i} has an execution count"


@pytest.mark.slow
@pytest.mark.parametrize("path", PATHS, ids=[p.name for p in PATHS])
def test_runs_top_to_bottom(path: Path, machine_slowness: float) -> None:
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=int(CELL_TIMEOUT * machine_slowness), kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    start = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - start
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert not errors
    limit = NOTEBOOK_TIMEOUT * machine_slowness
    assert elapsed < limit, f"{path.name} took {elapsed:.0f} s (limit {limit:.0f} s on this machine now)"
