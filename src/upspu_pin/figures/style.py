"""Matplotlib, imported lazily on the Agg backend, a plot's figure and axes, and the one way to save a figure.

matplotlib is optional (the ``plots`` extra). Only the plotting functions call
:func:`pyplot`; computing a figure's data never imports it.
"""

from __future__ import annotations

import os
from types import ModuleType
from typing import IO, Any

from upspu_pin.errors import OutputError
from upspu_pin.io.atomic import atomic_write_with

#: What to run when matplotlib is missing.
INSTALL_HINT = "pip install 'upspu-pin[plots]' (or: pip install matplotlib)"

#: Figure size of one paper figure [inch] and its resolution [dot/inch].
FIGSIZE = (5.0, 4.3)
DPI = 110


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` on the non-interactive Agg backend.

    In a Jupyter kernel whose backend is the inline one (``MPLBACKEND`` set to
    ``module://matplotlib_inline.backend_inline``, as ipykernel does), that
    backend is kept so that figures show in the notebook.

    Raises:
        OutputError: matplotlib is not installed (the message says how to install it).
    """
    try:
        import matplotlib
    except ImportError as exc:
        raise OutputError("figure", f"matplotlib is not installed: {INSTALL_HINT}") from exc
    if "inline" not in os.environ.get("MPLBACKEND", ""):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_and_axes(ax: Any, *, figsize: tuple[float, float]) -> tuple[Any, Any]:
    """The figure of ``ax`` and ``ax``; with ``ax=None``, a new figure of ``figsize`` [inch] and its axes.

    The new figure's layout is matplotlib's ``"constrained"`` one.

    Raises:
        OutputError: matplotlib is not installed.
    """
    plt = pyplot()
    if ax is None:
        return plt.subplots(figsize=figsize, layout="constrained")  # type: ignore[no-any-return]
    return ax.figure, ax


def save_png(fig: Any, path: str | os.PathLike[str], *, dpi: int = DPI) -> None:
    """Write ``fig`` to ``path`` as a PNG, atomically, and close it.

    Args:
        fig: A matplotlib figure.
        path: The destination file.
        dpi: Resolution [dot/inch].

    Raises:
        OutputError: The folder does not exist or cannot be written.
    """
    plt = pyplot()

    def write(handle: IO[bytes]) -> None:
        fig.savefig(handle, format="png", dpi=dpi)

    try:
        atomic_write_with(path, write)
    finally:
        plt.close(fig)
