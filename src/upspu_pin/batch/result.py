"""The result of a batch sweep: arrays over poses, with the masks that explain every NaN."""

# The array names (tsm_C_diag, kcm_C, ...) are the public keys of the sweep results.
# ruff: noqa: N815

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from upspu_pin.batch.grid import PoseGrid

#: Keys of :meth:`SweepResult.as_arrays` always present, in this order.
ARRAY_KEYS = (
    "q",
    "leg_lengths",
    "tsm_C_diag",
    "kcm_C_diag",
    "dsm_C_diag",
    "tsm_C_trace",
    "kcm_C_trace",
    "dsm_C_trace",
    "sigma_min",
    "condition",
)
#: Boolean masks, also in :meth:`SweepResult.as_arrays`.
MASK_KEYS = ("valid", "singular", "outside_joint_limits", "outside_strokes", "outside_u_limits")
#: The full matrices a kernel computes (the DSM's are formed from the TSM's: :func:`full_matrices`).
COMPUTED_FULL_KEYS = ("tsm_K", "tsm_C", "kcm_C")
#: Full matrices, in :meth:`SweepResult.as_arrays` when the sweep ran with ``full=True``.
FULL_KEYS = (*COMPUTED_FULL_KEYS, "dsm_K", "dsm_C")


def dsm_compliance(tsm_C: np.ndarray, sigma_sq_sum: np.ndarray) -> np.ndarray:
    """The DSM's compliance (matrices, diagonals or traces, pose first) from the TSM's: ``C sum``.

    The DSM is the TSM scaled by sum(sigma_i^2) (:mod:`upspu_pin.stiffness.dsm`):
    C' = C sum, K' = K / sum. The one place a sweep forms C' (K' is formed in
    :func:`full_matrices` only).
    """
    scaled: np.ndarray = tsm_C * sigma_sq_sum.reshape(-1, *(1,) * (tsm_C.ndim - 1))
    return scaled


def full_matrices(tsm_K: np.ndarray, tsm_C: np.ndarray, kcm_C: np.ndarray,
                  sigma_sq_sum: np.ndarray) -> dict[str, np.ndarray]:
    """The full matrices by :data:`FULL_KEYS`: the computed ones, and the DSM's from the TSM's."""
    dsm_K = tsm_K / sigma_sq_sum[:, None, None]  # K' = K / sum (:func:`dsm_compliance`)
    return dict(zip(FULL_KEYS, (tsm_K, tsm_C, kcm_C, dsm_K, dsm_compliance(tsm_C, sigma_sq_sum)),
                    strict=True))


@dataclass(frozen=True)
class SweepResult:
    r"""TSM, KCM and DSM figures at N poses.

    Model values (``tsm_*``, ``kcm_*``, ``dsm_*`` and the full matrices) are
    NaN exactly where ``valid`` is False; ``singular``,
    ``outside_joint_limits``, ``outside_strokes`` and ``outside_u_limits``
    say why (the parts of the one validity rule,
    :mod:`upspu_pin.kinematics.validity`). ``q``,
    ``leg_lengths``, ``sigma_min`` and ``condition`` are computed at every
    pose (``condition`` is ``inf`` where ``sigma_min`` is exactly 0, a
    singular pose).

    Attributes:
        q: (N, n) passive coordinates [m, rad], columns ``passive_joints``.
        leg_lengths: (N, m) leg lengths [m], in leg order.
        tsm_C_diag: (N, n) diag of the TSM compliance C = (J^T K_q J)^-1,
            columns ``passive_joints`` [m/N or rad/(N·m)].
        kcm_C_diag: (N, 6) diag of the KCM compliance, columns ``kcm_axes``
            (x, y, z, theta_x, theta_y, theta_z), ``LOCAL_WORLD_ALIGNED`` at the
            platform centre [m/N, rad/(N·m)].
        tsm_C_trace: (N,) trace of the TSM compliance.
        kcm_C_trace: (N,) trace of the KCM compliance.
        sigma_min: (N,) smallest singular value of J_rigid [1 or m/rad].
        condition: (N,) sigma_max / sigma_min of J_rigid.
        sigma_sq_sum: (N,) sum of sigma_i^2 of J_rigid (= ``|J_rigid|_F^2``), the
            scale of the DSM: ``dsm_C_diag`` and ``dsm_C_trace`` are the TSM's
            times it (computed on first use; a sweep stores the DSM once, as
            this one number a pose).
        singular: (N,) bool, sigma_min <= 1e-6 sigma_max (SINGULAR_RTOL), or
            NaN (as :func:`upspu_pin.kinematics.validity.check_regular`).
        outside_joint_limits: (N,) bool, a passive coordinate outside its limits.
        outside_strokes: (N,) bool, a leg length outside its stroke.
        outside_u_limits: (N,) bool, a leg's U cannot point the leg at its
            socket with both U angles within their limits.
        passive_joints: Names of the passive coordinates.
        units: Their units, ``"m"`` or ``"rad"``.
        kcm_axes: Column labels of ``kcm_C_diag`` (Pinocchio's [linear; angular]).
        frame: The frame of the KCM (``"LOCAL_WORLD_ALIGNED"``).
        k: (m,) actuator stiffness used [N/m].
        c: (m,) actuator compliance used [m/N].
        limits: Whether poses outside the limits were masked (NaN).
        kernel: The kernel that computed it, ``"numba"`` or ``"numpy"``.
        full: The full matrices (``tsm_K``, ``tsm_C`` (N, n, n), ``kcm_C``
            (N, 6, 6), ``dsm_K``, ``dsm_C``), or None when not asked for.
        extra: The arrays of the models computed per pose (``models`` beyond the
            kernel's), by key: ``<model>_C_diag``, ``<model>_C_trace``, with full
            matrices ``<model>_C`` (and ``<model>_K``), and ``<model>_failed``, (N,)
            bool, the valid poses where the model's own function refused the pose
            (its values are NaN there, as at every invalid pose).
        models: The models of the sweep, by registry name
            (:mod:`upspu_pin.stiffness.registry`).
        grid: The pose grid the poses are (``q`` is ``grid.q``), or None (an array of poses).
    """

    q: np.ndarray
    leg_lengths: np.ndarray
    tsm_C_diag: np.ndarray
    kcm_C_diag: np.ndarray
    tsm_C_trace: np.ndarray
    kcm_C_trace: np.ndarray
    sigma_min: np.ndarray
    condition: np.ndarray
    sigma_sq_sum: np.ndarray
    singular: np.ndarray
    outside_joint_limits: np.ndarray
    outside_strokes: np.ndarray
    outside_u_limits: np.ndarray
    passive_joints: tuple[str, ...]
    units: tuple[str, ...]
    kcm_axes: tuple[str, ...]
    frame: str
    k: np.ndarray
    c: np.ndarray
    limits: bool
    kernel: str
    full: dict[str, np.ndarray] | None = None
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)
    models: tuple[str, ...] = ("tsm", "kcm", "dsm")
    grid: PoseGrid | None = None

    def __len__(self) -> int:
        return int(self.q.shape[0])

    @cached_property
    def dsm_C_diag(self) -> np.ndarray:
        """(N, n) diag of the DSM compliance C' = C sum(sigma_i^2): ``tsm_C_diag * sigma_sq_sum``."""
        return dsm_compliance(self.tsm_C_diag, self.sigma_sq_sum)

    @cached_property
    def dsm_C_trace(self) -> np.ndarray:
        """(N,) trace of the DSM compliance: ``tsm_C_trace * sigma_sq_sum``."""
        return dsm_compliance(self.tsm_C_trace, self.sigma_sq_sum)

    @property
    def valid(self) -> np.ndarray:
        """(N,) bool: the poses whose model values are finite and meaningful.

        Not singular and, when the sweep checked limits, inside the joint
        limits, the leg strokes and the U limits.
        """
        bad = self.singular.copy()
        if self.limits:
            bad |= self.outside_joint_limits | self.outside_strokes | self.outside_u_limits
        return ~bad

    def as_arrays(self) -> dict[str, np.ndarray]:
        """The arrays by name: :data:`ARRAY_KEYS`, :data:`MASK_KEYS`, :data:`FULL_KEYS` if any, ``extra``."""
        out = {key: getattr(self, key) for key in ARRAY_KEYS}
        out["valid"] = self.valid
        for key in MASK_KEYS[1:]:
            out[key] = getattr(self, key)
        if self.full is not None:
            out.update(self.full)
        out.update(self.extra)
        return out

    def to_xarray(self) -> Any:
        """The sweep as a labelled ``xarray.Dataset`` (the ``xarray`` extra).

        A grid sweep has one dimension per grid axis, named by the passive
        joint (``passive_pz``, ...), its coordinate the axis's values [m, rad];
        a sweep over an array of poses has one ``pose`` dimension and ``q`` as
        a data variable. Each array of :meth:`as_arrays` is a data variable with
        ``units`` and ``long_name``; the axes of a model are the dimensions
        ``passive_joint`` or ``twist_axis`` (a full matrix's columns:
        ``passive_joint_column``, ``twist_axis_column``); the masks are boolean
        variables. The labels are those of :mod:`upspu_pin.batch.labels`, which a
        Zarr store of the same sweep carries too (``xarray.open_zarr`` gives the same
        dataset). The data are this result's arrays (reshaped views, not copies)::

            ds = up.sweep(robot, pose_grid(robot, {"z": "0.4:1.0:61", "theta2": "0:20:5deg"})).to_xarray()
            ds.tsm_C_diag.sel(passive_pz=0.66, method="nearest")
            ds.kcm_C_trace.where(ds.valid).max("passive_pz")

        Raises:
            MissingDependencyError: xarray is not installed.
        """
        from upspu_pin.batch.labels import sweep_dataset

        return sweep_dataset(self)

    def __getitem__(self, key: str) -> np.ndarray:
        """The array called ``key`` (a key of :meth:`as_arrays`), e.g. ``result["ksm_C_trace"]``.

        Raises:
            KeyError: No such array in this sweep (the message lists those there are).
        """
        if key in self.extra:
            return self.extra[key]
        arrays = self.as_arrays()
        if key not in arrays:
            raise KeyError(f"{key!r} is not an array of this sweep; it has: {', '.join(arrays)}")
        return arrays[key]
