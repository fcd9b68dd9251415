"""The ``upspu-pin`` command line: one module per subcommand.

Each subcommand is a module of this package with ``add_parser(subparsers)``,
which registers its parser and sets ``func`` to a function ``run(args) -> int``.
Modules are found by :func:`subcommand_modules`; a new subcommand needs no
edit here.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import traceback
from collections.abc import Sequence
from types import ModuleType

from upspu_pin.errors import ConfigurationError, ParameterError, UnknownNameError, UpspuError

#: Exit code for bad usage (bad arguments or values).
EXIT_USAGE = 2
#: Exit code for a failure (singular pose, no convergence, unreadable file...).
EXIT_FAILURE = 1

_USAGE_ERRORS = (ParameterError, UnknownNameError, ConfigurationError)


def subcommand_modules() -> list[ModuleType]:
    """The modules of this package that define a subcommand, by name."""
    import upspu_pin.cli as package

    modules = []
    for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda i: i.name):
        module = importlib.import_module(f"{package.__name__}.{info.name}")
        if hasattr(module, "add_parser"):
            modules.append(module)
    return modules


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every subcommand."""
    from upspu_pin import __version__

    parser = argparse.ArgumentParser(
        prog="upspu-pin",
        description="Stiffness models (TSM, KCM, DSM) of the nUPS-PU family, with Pinocchio.",
    )
    parser.add_argument("--version", action="version", version=f"upspu-pin {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in subcommand_modules():
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit code (0 success, 1 failure, 2 usage)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help, --version, or a usage error
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    try:
        return int(args.func(args))
    except UpspuError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"upspu-pin {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE if isinstance(exc, _USAGE_ERRORS) else EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"upspu-pin {args.command}: interrupted", file=sys.stderr)
        return 130
