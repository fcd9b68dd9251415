r"""The ``upspu-pin`` command line: one module per subcommand.

Each subcommand is a module of this package with ``add_parser(subparsers)``,
which registers its parser and sets ``func`` to a function ``run(args) -> int``.
Modules are found by :func:`subcommand_modules`; a new subcommand needs no
edit here.

Errors: every error is reported as one line on standard error,
``upspu-pin <command>: error: <message>``, with exit code 2 for usage errors
(bad arguments, bad values, unknown names) and 1 for failures (singular pose,
no convergence, unreadable or unsafe file, unwritable output). ``--debug``
(before or after the subcommand) adds the traceback. See ``docs/errors.md``.

Streams (:mod:`upspu_pin.io.streams`): output that cannot be written (a
closed or full standard output) is a failure, never a silent exit 0; text
that the output encoding cannot show is escaped (``\xb7``), never a
traceback. Warnings are one line each, ``upspu-pin <command>: warning: ...``;
numerical RuntimeWarnings are held back and dropped when the command fails
(its error line says what went wrong), shown after the output when it
succeeds. SIGTERM and SIGHUP end the command like Ctrl-C: files being
written are left as they were and their temporary files removed (exit
128 + the signal number).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import traceback
from collections.abc import Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any, NoReturn

if TYPE_CHECKING:
    from _typeshed import SupportsWrite

from upspu_pin.description.axes import NEGATIVE_VALUE
from upspu_pin.errors import ConfigurationError, ParameterError, UnknownNameError, UpspuError
from upspu_pin.io.streams import (
    Terminated,
    deferred_warnings,
    finish_output,
    prepare_streams,
    silence_stdout,
    terminate_on_signals,
)

#: Exit code for bad usage (bad arguments or values).
EXIT_USAGE = 2
#: Exit code for a failure (singular pose, no convergence, unreadable file...).
EXIT_FAILURE = 1

_USAGE_ERRORS = (ParameterError, UnknownNameError, ConfigurationError)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr (exit code 2).

    Subparsers are made with the parent's class, so every subcommand's parser
    is one of these too. Negative numbers in scientific notation (``-1e-3``)
    and ``-inf`` are values, not options (argparse before 3.13 takes
    ``--force 0 0 -1e3`` for an unknown option ``-1e3``). Options are never
    abbreviated: ``--c`` is ``--c`` or an error, never ``--compliant-passive``.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs["allow_abbrev"] = False  # a prefix of an option is not that option
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_VALUE  # the pose grammar's rule

    def _print_message(self, message: str, file: SupportsWrite[str] | None = None) -> None:
        # argparse drops a failed write silently (help lost, exit 0): let main() report it.
        if message:
            (file or sys.stderr).write(message)

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


def one_line(text: str) -> str:
    """``text`` with its line breaks and runs of blanks collapsed to single spaces."""
    return " ".join(text.split())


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
    from upspu_pin import _installed_version

    parser = _Parser(
        prog="upspu-pin",
        description="Stiffness models (TSM, KCM, DSM) of the nUPS-PU family, with Pinocchio.",
    )
    parser.add_argument("--version", action="version", version=f"upspu-pin {_installed_version()}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in subcommand_modules():
        module.add_parser(sub)
    for subparser in sub.choices.values():
        # SUPPRESS: the subparser sets args.debug only when --debug is given
        # after the subcommand, so it never hides a --debug given before it.
        subparser.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                               help="show tracebacks on errors")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit code (0 success, 1 failure, 2 usage)."""
    prepare_streams()
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help, --version, or a usage error
        code = int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
        return _finish("upspu-pin", code, debug=False)
    except BrokenPipeError:
        silence_stdout()
        return 0
    except (UpspuError, OSError) as exc:  # --help or --version to a closed or full stdout
        silence_stdout()
        print(f"upspu-pin: error: {one_line(_report(exc)[1])}", file=sys.stderr)
        return EXIT_FAILURE
    prog = f"upspu-pin {args.command}"
    with terminate_on_signals(), deferred_warnings(prog) as held:
        code = _run(args, prog)
        code = _finish(prog, code, debug=bool(args.debug))
        if code == 0:
            held.show()
    return code


def _run(args: argparse.Namespace, prog: str) -> int:
    """Run the subcommand; turn every exception into one stderr line and an exit code."""
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Terminated as exc:
        print(f"{prog}: terminated by {exc.name}", file=sys.stderr)
        return 128 + exc.signum
    except BrokenPipeError:  # the reader went away (| head): not an error of ours
        silence_stdout()
        return 0
    except Exception as exc:
        if args.debug:
            traceback.print_exception(exc)
        code, message = _report(exc)
        print(f"{prog}: error: {one_line(message)}", file=sys.stderr)
        return code


def _finish(prog: str, code: int, *, debug: bool) -> int:
    """Flush standard output; a failure to write it is an error (exit 1), never lost output."""
    try:
        finish_output()
    except BrokenPipeError:
        silence_stdout()
    except Exception as exc:
        silence_stdout()
        if debug:
            traceback.print_exception(exc)
        _, message = _report(exc)
        print(f"{prog}: error: {one_line(message)}", file=sys.stderr)
        return code or EXIT_FAILURE
    return code


def _report(exc: Exception) -> tuple[int, str]:
    """The exit code and the message for an exception raised by a subcommand."""
    if isinstance(exc, UpspuError):
        notes = "; ".join(getattr(exc, "__notes__", ()))  # context such as a sweep frame
        message = f"{exc} ({notes})" if notes else str(exc)
        return (EXIT_USAGE if isinstance(exc, _USAGE_ERRORS) else EXIT_FAILURE), message
    if isinstance(exc, OSError):  # a file the subcommand opened itself
        return EXIT_FAILURE, str(exc)
    # A bug: say so in one line; --debug shows where.
    return EXIT_FAILURE, (
        f"internal error {type(exc).__name__}: {exc} "
        "(please report it; --debug shows the traceback)"
    )
