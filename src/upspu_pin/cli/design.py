"""``upspu-pin design``: a design sweep (:func:`upspu_pin.design_sweep`) from the command line.

Each ``--vary NAME=VALUES`` gives one generator parameter a list of values
(``rb=0.14,0.16,0.18``) or a range (``rp=0.06:0.08:3``); the designs are
their product, the last ``--vary`` fastest. Every design is swept over the
pose grid ``--grid`` (the one grammar of :mod:`upspu_pin.description.axes`;
axes not given stay at the home pose) and summarised. Every input is checked
before any work; a design that fails while it runs is reported in its row
(``error``) and the others are kept. A progress bar counts the designs.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import itertools
import math
import sys
from collections.abc import Sequence
from typing import Any

from upspu_pin.batch.budget import check_designs, check_poses
from upspu_pin.batch.kernels import KERNELS
from upspu_pin.batch.progress import ProgressBar
from upspu_pin.cli.options import accept_negative_values, add_actuators, add_limit, number, scalar_or_list
from upspu_pin.cli.text import table
from upspu_pin.description import axes
from upspu_pin.description.parameters import PASSIVE_CODES, DesignParameters, parse_parameters
from upspu_pin.description.registry import VARIANTS, get_variant
from upspu_pin.design.problem import parameter_label
from upspu_pin.design.sweep import SUMMARY_KEYS, DesignSummary, design_sweep
from upspu_pin.errors import ParameterError, UnknownNameError, UpspuError
from upspu_pin.io.atomic import atomic_write_text
from upspu_pin.io.json_text import json_text
from upspu_pin.kinematics.jacobians import TWIST_AXES

#: The columns of the text table, after the varied parameters.
TEXT_COLUMNS = ("n_poses", "n_valid", "tsm_C_trace_max", "kcm_C_trace_max", "dsm_C_trace_max",
                "sigma_min_min", "condition_max")
#: Their units in the table's header, as in sweep CSVs: "mixed" for the traces (sums of m/N
#: and rad/(N·m)) and for sigma_min (1, m/rad or both, by the passive joints' kinds).
TEXT_UNITS = {"tsm_C_trace_max": "mixed", "kcm_C_trace_max": "mixed", "dsm_C_trace_max": "mixed",
              "sigma_min_min": "mixed", "condition_max": "1"}


def text_header(names: Sequence[str]) -> list[str]:
    """The text table's header: the varied parameters and :data:`TEXT_COLUMNS` with their units.

    Units are attached without blanks (``rb[m]``, ``tsm_C_trace_max[mixed]``),
    so that each header stays one word.
    """
    return [*(parameter_label(n).replace(" ", "") for n in names),
            *(f"{c}[{TEXT_UNITS[c]}]" if c in TEXT_UNITS else c for c in TEXT_COLUMNS)]


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "design",
        help="a design sweep: many generator parameter sets, each over a pose grid, summarised",
        description="Sweep every design of the --vary product over the pose grid --grid and "
        "print one row per design: poses, valid poses, the largest TSM/KCM/DSM compliance "
        "traces over the valid poses, the smallest sigma_min and the largest condition number "
        "over the workspace. Grid axes follow the pose grammar of every subcommand (z, theta2, "
        "rx, passive_pz, ...; 0:30:7deg); axes not given stay at the home pose (z = 0.66 m, "
        "rx = 10 deg, others 0). Example: upspu-pin design 3ups_pu --vary rb=0.14,0.16,0.18 "
        "--vary rp=0.06:0.08:3 --grid z=0.4:1.0:31 theta2=-20:20:21deg theta3=-20:20:21deg",
    )
    accept_negative_values(p)
    p.add_argument("variant", metavar="VARIANT", help="the registered variant the designs start from: "
                   + ", ".join(VARIANTS))
    p.add_argument("--vary", action="append", default=[], required=True, metavar="NAME=VALUES",
                   help="a generator parameter and its values: V1,V2,... or LO:HI:COUNT (repeatable)")
    p.add_argument("--grid", nargs="+", default=[], metavar="AXIS=VALUES",
                   help="pose grid items, for example z=0.4:1.0:31 theta2=-20:20:21deg "
                   "(default: the home pose only)")
    add_actuators(p)
    add_limit(p, "--max-poses", "poses in one design's grid")
    add_limit(p, "--max-designs", "designs")
    p.add_argument("--kernel", choices=KERNELS, default="auto",
                   help="batch kernel (auto: numba when installed)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="FILE.csv", help="also write one CSV row per design")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def parse_vary(items: Sequence[str], base: DesignParameters) -> list[dict[str, str]]:
    """``--vary`` items to the list of designs (their product, the last item fastest).

    Every design is checked with :func:`parse_parameters` before it is returned.

    Raises:
        ParameterError: A malformed item, a name given twice, a bad range or value.
        UnknownNameError: An unknown parameter name.
    """
    names: list[str] = []
    lists: list[list[str]] = []
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name or not text.strip():
            raise ParameterError("--vary", item,
                                 "NAME=V1,V2,... or NAME=LO:HI:COUNT, for example rb=0.14,0.16")
        if name in names:
            raise ParameterError("--vary", item, f"each parameter once ({name} is given twice)")
        names.append(name)
        lists.append(_values(name, text))
    designs = [dict(zip(names, combo)) for combo in itertools.product(*lists)]
    for design in designs:
        parse_parameters(design, base=base)
    return designs


def parse_design_grid(items: Sequence[str], designs: Sequence[dict[str, str]],
                      base: DesignParameters) -> dict[str, str]:
    """``--grid`` items to ``design_sweep``'s ``q_grid``, keyed by joint code (``pz``, ``rx``...).

    Names and values follow :mod:`upspu_pin.description.axes`; an axis that
    no design has is refused, and so is one given twice.

    Raises:
        ParameterError: A malformed item or value, or an axis given twice.
        UnknownNameError: An axis that no design has.
    """
    codes: list[str] = []
    for design in designs:
        for code in PASSIVE_CODES[parse_parameters(design, base=base).passive]:
            if code not in codes:
                codes.append(code)
    known = {name: code for code in codes for name in (f"passive_{code}", *axes.code_aliases(code))}
    out: dict[str, str] = {}
    for item in items:
        name, sep, text = item.partition("=")
        key = name.strip().lower()
        if not sep or not key:
            raise ParameterError("--grid", item, "AXIS=VALUES, for example z=0.4:1.0:31")
        if key not in known:
            raise UnknownNameError("grid axis", name.strip(), tuple(known))
        code = known[key]
        if code in out:
            raise ParameterError("--grid", item, f"each axis once (passive_{code} is given twice)")
        axes.parse_values(text, unit=_unit(code), axis=name.strip())
        out[code] = text
    return out


def run(args: argparse.Namespace) -> int:
    """Check everything, sweep design by design with a progress bar, print (and write) the table."""
    out = args.out
    if out is not None and not str(out).lower().endswith(".csv"):
        raise ParameterError("--out", out, "a file name ending in .csv")
    base = get_variant(args.variant)
    designs = parse_vary(args.vary, base.params)
    q_grid = parse_design_grid(args.grid, designs, base.params)
    k, c = scalar_or_list(args.k), scalar_or_list(args.c)
    for name, value in (("--k", k), ("--c", c)):
        if isinstance(value, list):
            for design in designs:
                m = parse_parameters(design, base=base.params).m
                if len(value) != m:
                    raise ParameterError(name, " ".join(f"{v:g}" for v in value),
                                         f"one value, or {m} (one per leg of the design "
                                         f"{' '.join(f'{n}={v}' for n, v in design.items())})")
    total = 0
    for design in designs:  # the size limits, before any work
        params = parse_parameters(design, base=base.params)
        poses = math.prod(axes.parse_values(q_grid[code], unit=_unit(code)).count
                          for code in PASSIVE_CODES[params.passive] if code in q_grid)
        check_poses(poses, n=params.n, m=params.m, max_poses=args.max_poses)
        total += poses
    check_designs(len(designs), poses=total, max_designs=args.max_designs)
    bar = ProgressBar(f"design {args.variant}")
    rows: list[dict[str, Any]] = []
    try:
        for i, design in enumerate(designs):
            try:
                result = design_sweep([design], q_grid, variant=args.variant, k=k, c=c, kernel=args.kernel,
                                      max_poses=args.max_poses)
                summary = result.designs[0]
                error = getattr(summary, "error", "")
                rows.append({"params": dict(design), "error": error} if error else _row(design, summary))
            except UpspuError as exc:  # this design failed at run time: keep the others
                rows.append({"params": dict(design), "error": str(exc)})
            if not args.no_progress:
                bar(i + 1, len(designs))
    finally:
        bar.close()
    if out is not None:
        atomic_write_text(out, _csv(rows))
    payload = {"variant": args.variant, "grid": q_grid, "k": k, "c": c, "kcm_axes": list(TWIST_AXES),
               "designs": rows}
    if args.json:
        print(json_text(payload))
    else:
        print(_text(rows), end="")
    failed = sum(1 for r in rows if r.get("error"))
    if out is not None or failed:
        print(f"{out + ': ' if out else ''}{len(rows)} designs ({failed} failed)", file=sys.stderr)
    return 1 if failed == len(rows) else 0


def _unit(code: str) -> str:
    """The SI unit of a passive joint code: m for px/py/pz, rad for rx/ry/rz."""
    return "m" if code[0] == "p" else "rad"


def _values(name: str, text: str) -> list[str]:
    parts = text.split(":")
    if len(parts) == 1:
        values = [v.strip() for v in text.split(",")]
        if not all(values):
            raise ParameterError("--vary", f"{name}={text}", "comma-separated values without blanks")
        return values
    if len(parts) != 3:
        raise ParameterError("--vary", f"{name}={text}", "V1,V2,... or LO:HI:COUNT")
    try:
        lo, hi = number(parts[0]), number(parts[1])
    except argparse.ArgumentTypeError:
        raise ParameterError("--vary", f"{name}={text}", "LO:HI:COUNT with numbers LO and HI") from None
    count_text = parts[2].strip()
    if not (count_text.isascii() and count_text.isdigit()) or int(count_text) < 1:
        raise ParameterError("--vary", f"{name}={text}", "a whole number COUNT >= 1 after the second ':'")
    count = int(count_text)
    step = (hi - lo) / (count - 1) if count > 1 else 0.0
    return [f"{lo + i * step:.15g}" for i in range(count)]


def _row(design: dict[str, str], summary: DesignSummary) -> dict[str, Any]:
    row: dict[str, Any] = {"params": dict(design), "design": dataclasses.asdict(summary.design)}
    for key in SUMMARY_KEYS:
        row[key] = _finite(getattr(summary, key))
    row["kcm_C_diag_max"] = [_finite(v) for v in summary.kcm_C_diag_max]
    row["kcm_C_diag_mean"] = [_finite(v) for v in summary.kcm_C_diag_mean]
    row["error"] = None
    return row


def _finite(value: Any) -> Any:
    """A figure for JSON: ints stay, NaN (a figure over no pose) becomes None."""
    if isinstance(value, (int, bool)) and not isinstance(value, float):
        return int(value)
    value = float(value)
    return None if math.isnan(value) else value


def _text(rows: list[dict[str, Any]]) -> str:
    names = list(dict.fromkeys(n for r in rows for n in r["params"]))
    header = [*text_header(names), "error"]
    body = [[r["params"].get(n, "") for n in names]
            + [r.get(key, math.nan) if not r.get("error") else "-" for key in TEXT_COLUMNS]
            + [r.get("error") or ""] for r in rows]
    if not any(r.get("error") for r in rows):
        header, body = header[:-1], [b[:-1] for b in body]
    return "\n".join(table(body, col_labels=header, indent="")) + "\n"


def _csv(rows: list[dict[str, Any]]) -> str:
    names = list(dict.fromkeys(n for r in rows for n in r["params"]))
    diag = [f"kcm_C_diag_{kind}_{a}" for kind in ("max", "mean") for a in TWIST_AXES]
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow([*names, *SUMMARY_KEYS, *diag, "error"])
    for r in rows:
        figures = ([_cell(r[k]) for k in SUMMARY_KEYS]
                   + [_cell(v) for kind in ("max", "mean") for v in r[f"kcm_C_diag_{kind}"]]
                   if not r.get("error") else [""] * (len(SUMMARY_KEYS) + len(diag)))
        writer.writerow([r["params"].get(n, "") for n in names] + figures + [r.get("error") or ""])
    return text.getvalue()


def _cell(value: Any) -> str:
    """A CSV cell: ints as they are, floats with 17 significant digits, None as nan."""
    if value is None:
        return "nan"
    return str(value) if isinstance(value, int) else f"{value:.17g}"
