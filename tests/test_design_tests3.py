"""Tests for bugs that got through before (issue 23): each planted bug changed a user's numbers.

* The installation radius must reach ``column_radius`` beyond the column's axis
  (the planted bug dropped the column's radius from it).
* A design sweep's ``sigma_min_min`` and ``condition_max`` are over the
  workspace (the poses inside the limits and strokes), singular poses
  included, not over the valid poses nor over every pose of the grid.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from upspu_pin.batch.grid import pose_grid
from upspu_pin.design.clearance import clearances, leg_segments
from upspu_pin.design.sweep import design_sweep
from upspu_pin.kinematics.validity import SINGULAR_RTOL


def _column_axis_distance(robot: up.Robot, q: np.ndarray) -> float:
    """The platform centre's horizontal distance to the world z axis, from Pinocchio's frames."""
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, up.inverse_kinematics(robot, q).q)
    top = data.oMf[robot.passive.platform_frame].translation
    return float(np.hypot(top[0], top[1]))


@pytest.mark.parametrize(("name", "offset"), [
    ("3ups_pu", [0.0, 0.0, 0.0]),
    ("4ups_pu", [0.05, 0.1, -0.1]),
    ("6ups_ppps", [0.04, -0.03, 0.0, 0.05, -0.05, 0.1]),
])
def test_the_installation_radius_reaches_the_column_radius_beyond_the_column(name: str,
                                                                              offset: list[float]) -> None:
    """``column_radius=0.3`` gives a cylinder 0.3 m beyond the column's axis, whatever the legs.

    With thin legs (1 cm) well inside 0.3 m of the axis, the column's capsule
    is the outermost: the radius is the column's distance to the axis plus
    0.3 m exactly, and it grows one for one with the column's radius.
    """
    robot = up.load(name)
    q = np.asarray(up.VARIANTS[name].home) + np.array(offset)
    axis = _column_axis_distance(robot, q)
    B, S, _ = leg_segments(robot, q[None])
    legs = float(np.hypot(*np.concatenate([B, S], axis=1)[0, :, :2].T).max())  # the legs' ends
    assert legs + 0.01 < axis + 0.3  # the case: the column's capsule is the outermost
    for r_col in (0.3, 0.45):
        got = clearances(robot, q, leg_radius=0.01, column_radius=r_col)
        assert got.column_radius == r_col
        assert got.max_installation_radius == pytest.approx(axis + r_col, abs=1e-12)
    wide = clearances(robot, q, leg_radius=0.01, column_radius=1.0)
    wider = clearances(robot, q, leg_radius=0.01, column_radius=1.5)
    assert wider.max_installation_radius - wide.max_installation_radius == pytest.approx(0.5, abs=1e-12)


#: Poses of the 5-leg PPPU design: z = 5 m is outside the passive z limits [0.1, 1.5] m;
#: ry = 0 is singular (five evenly spaced legs, ``test_bad_inputs.py``).
_FIVE_GRID = {"z": [1.0, 1.2, 5.0], "rx": [0.0], "ry": [0.0, 0.1, 0.2]}


def test_design_sweep_sigma_min_min_is_over_the_workspace_with_its_singular_poses() -> None:
    """A design singular inside its workspace shows sigma_min_min near 0, not the valid poses' smallest.

    The 5-leg PPPU with evenly spaced legs: 9 poses, 3 outside the z limits,
    2 of the 6 inside singular. sigma_min_min and condition_max are the
    extremes over the 6 workspace poses (picked by their z, not by a mask of
    the sweep), and they differ from both the valid poses' and every pose's.
    """
    design = {"m": 5, "passive": "PPPU"}
    summary = design_sweep([design], _FIVE_GRID, kernel="numpy").designs[0]
    robot = up.load("3ups_pu", **design)  # type: ignore[arg-type]
    grid = pose_grid(robot, _FIVE_GRID)
    direct = up.sweep(robot, grid.q, kernel="numpy")
    inside = grid.q[:, 2] <= 1.5
    assert (summary.n_poses, summary.n_workspace, summary.n_valid) == (9, 6, 4)
    assert summary.sigma_min_min == direct.sigma_min[inside].min()
    assert summary.condition_max == direct.condition[inside].max()
    # the singular poses are in it: sigma_min_min is singular, unlike the valid poses' smallest
    assert summary.sigma_min_min <= SINGULAR_RTOL * direct.sigma_min[direct.valid].min()
    assert direct.sigma_min[direct.valid].min() > 1e-4


@pytest.mark.slow
def test_design_sweep_sigma_min_min_leaves_out_the_poses_outside_the_limits() -> None:
    """Poses beyond the z limits are not in the workspace, even where their sigma_min is the smallest.

    The 5-leg PPPU at ry = 0.1 and 0.2 (regular): at z = 5 m (outside
    [0.1, 1.5] m) sigma_min is smaller than anywhere inside.
    """
    design = {"m": 5, "passive": "PPPU"}
    q_grid = {"z": [1.0, 1.2, 5.0], "rx": [0.0], "ry": [0.1, 0.2]}
    summary = design_sweep([design], q_grid, kernel="numpy").designs[0]
    robot = up.load("3ups_pu", **design)  # type: ignore[arg-type]
    grid = pose_grid(robot, q_grid)
    direct = up.sweep(robot, grid.q, kernel="numpy")
    inside = grid.q[:, 2] <= 1.5
    assert direct.sigma_min[~inside].min() < direct.sigma_min[inside].min()  # the case tells them apart
    assert summary.n_workspace == summary.n_valid == 4
    assert summary.sigma_min_min == direct.sigma_min[inside].min()
    assert summary.condition_max == direct.condition[inside].max()
