"""``upspu-pin calibrate``: identify the stiffness from a CSV of measurements (:func:`upspu_pin.calibrate`).

The file's columns are described in :mod:`upspu_pin.accuracy.measurements`
(poses [m, rad], ``fx..mz`` [N, N·m], ``dx..rz`` [m, rad], optional
``sigma_m``/``sigma_rad``). ``--k`` (and ``--passive-stiffness``, and a hybrid
machine's ``--joint-stiffness``) are the start values of what is fitted and
the values of what is not. The output (text, or ``--json``) holds
``parameters.<name>.value``, ``.std`` and ``.interval`` (one entry per leg or
joint), the fit statistics and the identifiability report. ``--plot`` writes
the calibration plot (PNG). Progress goes to standard error on a terminal.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from upspu_pin.accuracy.calibration import calibrate
from upspu_pin.accuracy.csv_table import read_measurements
from upspu_pin.accuracy.identification import NOT_IN_STATICS
from upspu_pin.batch.progress import StatusLine
from upspu_pin.cli.fit_options import add_fit_options, fit_machine, sigma_pair, start_passive
from upspu_pin.cli.options import add_model, design_payload, number, scalar_or_list
from upspu_pin.cli.text import print_answer
from upspu_pin.errors import ParameterError


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "calibrate",
        help="identify the stiffness (per-leg k, passive leg, arm joints) from measurements",
        description="Fit stiffness parameters to measured displacements under known loads, by weighted "
        "nonlinear least squares on the nonlinear statics. MEASUREMENTS.csv: one row per measurement, "
        "the unloaded pose (the passive coordinates, then the arm joints with --mount), the wrench "
        "fx fy fz [N] mx my mz [N m] (world axes, at the platform centre or the tool tip), the measured "
        "displacement dx dy dz [m] rx ry rz [rad] (empty cells: not measured) and optional sigma_m "
        "[m] sigma_rad [rad]. Prints the estimates, standard errors, 95 % intervals, the chi-square "
        "test and what the data identify; text and --json show the same content. --k, --passive-stiffness "
        "and --joint-stiffness are the start values of what --fit names, the values of the rest.",
    )
    add_model(p)
    p.add_argument(
        "measurements", metavar="MEASUREMENTS.csv", help="the measurements (CSV with a header row)"
    )
    p.add_argument(
        "--bounds",
        nargs="+",
        default=[],
        metavar="NAME=LO:HI",
        help="bounds of a fitted parameter, in its unit (default: 1/100 to 100 times the start)",
    )
    p.add_argument(
        "--plot", metavar="PNG", help="write the calibration plot (residuals, confidence ellipses)"
    )
    add_fit_options(p, sigma=None)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read, fit and print."""
    robot, machine = fit_machine(args)
    for name in args.fit:
        if name in NOT_IN_STATICS:
            raise ParameterError("--fit", name, NOT_IN_STATICS[name])
    passive = start_passive(args)
    table = read_measurements(machine, args.measurements)
    sigma = sigma_pair(args)  # a missing one: only rows that measure that kind need it
    progress = _Progress() if sys.stderr.isatty() else None
    try:
        cal = calibrate(
            machine,
            table,
            fit=tuple(args.fit),
            k=scalar_or_list(args.k),
            passive=passive,
            bounds=_bounds(args.bounds),
            sigma=sigma,
            progress=progress,
        )
    finally:
        if progress is not None:
            progress.close()
    if args.plot:
        from upspu_pin.figures.calibration_plot import plot_calibration

        plot_calibration(cal, args.plot)
    payload: dict[str, Any] = design_payload(robot) | {
        "machine": machine.name,
        "measurements": args.measurements,
        "rows": table.size,
        "coordinates": list(table.coordinates),
        "passive_leg": "rigid" if passive is None else "compliant",
    }
    payload |= cal.as_dict()
    if args.plot:
        payload["plot"] = args.plot
    print_answer(payload, as_json=args.json)
    return 0


def _bounds(items: list[str]) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    for item in items:
        name, _, rest = item.partition("=")
        low, colon, high = rest.partition(":")
        if not name or not colon:
            raise ParameterError("--bounds", item, "NAME=LO:HI, for example k=100:10000")
        if name.strip() in out:
            raise ParameterError("--bounds", item, "each parameter's bounds once")
        try:
            out[name.strip()] = (number(low), number(high))
        except argparse.ArgumentTypeError as exc:
            raise ParameterError("--bounds", item, f"NAME=LO:HI with two numbers ({exc})") from None
    return out


class _Progress(StatusLine):
    """One line on standard error, rewritten after each evaluation of the fit."""

    def __call__(self, evaluations: int, chi2: float) -> None:
        self.draw(f"calibrate: evaluation {evaluations}, chi2 = {chi2:.6g}   ")
