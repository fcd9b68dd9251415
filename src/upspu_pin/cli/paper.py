"""``upspu-pin paper``: section 4 of the paper, computed, beside what the paper prints."""

from __future__ import annotations

import argparse

from upspu_pin.io.json_text import json_text
from upspu_pin.paper.compare import reproduce_section4


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "paper",
        help="reproduce section 4 and Table 2 of Zhang and Wei (2014)",
        description="Compute every number of the paper's section 4 (TSM K and C, KCM C, "
        "DSM K' and C', Table 2, the differences of 4.4) on 3ups_pu at z = 0.66 m, "
        "theta2 = 10 deg, theta3 = 0, k = 1000, c = 0.001, and compare with the printed "
        "digits. Exits 1 if any number differs. The KCM is shown in the paper's row order.",
    )
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Reproduce and print."""
    entries = reproduce_section4()
    if args.json:
        print(json_text([e.__dict__ | {"ok": e.ok} for e in entries], indent=1))
        return 0 if all(e.ok for e in entries) else 1
    print("Zhang and Wei (2014), section 4, reproduced by upspu_pin on 3ups_pu")
    print("pose z = 0.66 m, theta2 = 10 deg, theta3 = 0; k = 1000 N/m, c = 0.001 m/N")
    print("TSM and DSM axes: (z, theta2, theta3). KCM: LOCAL_WORLD_ALIGNED at the platform")
    print("centre, rows in the paper's printed order (theta_y, theta_x, theta_z, x, y, z).")
    print("'sign' = the printed digits with the opposite sign, at an entry listed in")
    print("upspu_pin.paper.reference.OPPOSITE_SIGN (TSM and DSM: the theta3 couplings, the")
    print("paper's theta3 turns the other way; KCM: C[theta_y, z]). Every other sign must match.")
    section = ""
    for e in entries:
        if e.section != section:
            section = e.section
            print(f"\n== {section}")
            print(f"  {'entry':<44} {'paper':>11} {'computed':>14} {'rounded':>11}  status")
        rounded = f"{round(e.computed, e.decimals):.{e.decimals}f}"
        print(f"  {e.label:<44} {e.printed:>11.{e.decimals}f} {e.computed:>14.7g} {rounded:>11}  "
              f"{e.status}" + (f"  ({e.note})" if e.note else ""))
    n_ok = sum(e.ok for e in entries)
    n_sign = sum(e.status == "sign" for e in entries)
    print(f"\n{n_ok} of {len(entries)} printed numbers reproduced to the printed digits "
          f"({n_sign} of them with the listed opposite sign).")
    bad = [e for e in entries if not e.ok]
    for e in bad:
        print(f"DIFFERS: {e.section} {e.label}: printed {e.printed}, computed {e.computed:.7g}")
    return 0 if not bad else 1
