"""``upspu-pin figures``: the paper's Figures 2-8 as PNGs."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "figures",
        help="draw Figures 2-8 of Zhang and Wei (2014) as PNGs",
        description="Write fig2.png ... fig8.png (seven PNGs) into DIR: the compliance in Z, "
        "theta_x, theta_y and the compliance sum of TSM, KCM and DSM (Figures 2-5, k = 1000 "
        "N/m, c = 0.001 m/N), and TSM with k = 2000 N/m against KCM with c = 0.001 m/N "
        "(Figures 6-8), over z = 0.2 ... 1.2 m at theta2 = 10 deg, theta3 = 0 on 3ups_pu. "
        "By default the KCM uses the paper's axis mapping (its theta_x is the world-aligned "
        "theta_y entry, its theta_y the theta_x entry); --kcm-axes pinocchio swaps them back.",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--kcm-axes", choices=("paper", "pinocchio", "physical"), default="paper",
                   help="which KCM entries are drawn as theta_x / theta_y: the paper's mapping, or "
                   "pinocchio's world-aligned axes (physical is its old name) (default: paper); "
                   "the same option as stiffness --kcm-axes")
    p.add_argument("--auto-ylim", action="store_true",
                   help="let matplotlib choose the y ranges instead of the paper's")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Draw and write the figures; print one path a line."""
    from upspu_pin.figures.paper_figures import write_paper_figures

    folder = Path(args.out)  # created by write_paper_figures if missing
    kcm_axes = "physical" if args.kcm_axes == "pinocchio" else args.kcm_axes
    for path in write_paper_figures(folder, kcm_axes=kcm_axes, paper_ylim=not args.auto_ylim):
        print(path)
    return 0
