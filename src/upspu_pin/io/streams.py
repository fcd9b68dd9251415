r"""The command line's standard streams, warnings and termination signals.

* A closed standard output (``upspu-pin urdf >&-``: Python then has
  ``sys.stdout is None``, and ``print`` would drop the text silently) is
  replaced by :class:`ClosedOutput`, whose first write raises
  :class:`~upspu_pin.errors.OutputError`. Standard output is wrapped in
  :class:`GuardedOutput`, so that a full one (``>/dev/full``), or any other
  ``OSError`` in a write or a flush, is an ``OutputError`` too ("cannot write
  standard output: No space left on device"), wherever the write happens
  (a print, ``--help``, the final flush). Either way the command fails with
  one error line.
* Text that the output encoding cannot show (``PYTHONIOENCODING=ascii``) is
  written with backslash escapes (``\xb7``), as Python writes standard error.
* Warnings are shown as one line each; numerical ``RuntimeWarning`` lines are
  held back (see :func:`deferred_warnings`).
* SIGTERM and SIGHUP raise :class:`Terminated` in the main thread, so that
  every ``finally`` and ``except BaseException`` runs (the atomic writer
  removes its temporary file), as for Ctrl-C.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import warnings
from collections.abc import Iterable, Iterator
from types import FrameType
from typing import Any, TextIO

from upspu_pin.errors import OutputError

#: The signals that end a command cleanly.
TERMINATING_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name)
)


class Terminated(BaseException):
    """The process received SIGTERM or SIGHUP.

    Attributes:
        signum: The signal's number.
        name: Its name, for example ``"SIGTERM"``.
    """

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.name = signal.Signals(signum).name
        super().__init__(self.name)


class ClosedOutput:
    """Stands for a standard output that is closed: writing to it is an error."""

    encoding = "utf-8"
    errors = "strict"

    def write(self, text: str) -> int:
        """Raise :class:`OutputError`: the text would be lost."""
        if not text:
            return 0
        raise OutputError("standard output", "it is closed; nothing can be printed")

    def flush(self) -> None:
        """Nothing to flush."""

    def isatty(self) -> bool:
        """Not a terminal."""
        return False

    def fileno(self) -> int:
        """No descriptor."""
        raise OSError("standard output is closed")


class GuardedOutput:
    """Standard output whose write errors are :class:`OutputError`, not a raw ``[Errno 28]``.

    Everything else (``encoding``, ``fileno``, ``buffer``, ...) is the wrapped
    stream's. A :class:`BrokenPipeError` (the reader went away) passes
    through: it is no error of ours.

    Attributes:
        stream: The wrapped stream.
    """

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        """Write ``text``.

        Raises:
            OutputError: The stream cannot be written (full disk, I/O error...).
        """
        try:
            return self.stream.write(text)
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise _output_error(exc) from exc

    def writelines(self, lines: Iterable[str]) -> None:
        """Write each of ``lines``."""
        for line in lines:
            self.write(line)

    def flush(self) -> None:
        """Flush the stream.

        Raises:
            OutputError: It cannot be written.
        """
        try:
            self.stream.flush()
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise _output_error(exc) from exc

    def __getattr__(self, name: str) -> Any:
        return getattr(self.stream, name)


def _output_error(exc: OSError) -> OutputError:
    return OutputError("standard output", exc.strerror or str(exc))


def prepare_streams() -> None:
    """Replace a closed stdout, guard an open one, and make both escape what their encoding cannot show."""
    if sys.stdout is None:
        sys.stdout = ClosedOutput()  # type: ignore[assignment]
    if sys.stderr is None:
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115 - lives as long as the process
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None and getattr(stream, "errors", "strict") == "strict":
            with contextlib.suppress(ValueError, OSError):
                reconfigure(errors="backslashreplace")
    if not isinstance(sys.stdout, (ClosedOutput, GuardedOutput)):
        sys.stdout = GuardedOutput(sys.stdout)  # type: ignore[assignment]


def finish_output() -> None:
    """Flush standard output.

    Raises:
        OutputError: It cannot be written (closed, full disk...).
        BrokenPipeError: The reader went away.
    """
    stream = sys.stdout
    if stream is None:
        return
    try:
        stream.flush()
    except BrokenPipeError:
        raise
    except OSError as exc:
        raise _output_error(exc) from exc


def silence_stdout() -> None:
    """Point stdout at the null device, so that the flush at exit cannot fail again."""
    with contextlib.suppress(OSError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        with contextlib.suppress(OSError, ValueError, AttributeError):
            os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    with contextlib.suppress(OSError):
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit


@contextlib.contextmanager
def terminate_on_signals() -> Iterator[None]:
    """While inside, SIGTERM and SIGHUP raise :class:`Terminated` (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        raise Terminated(signum)

    previous: dict[int, Any] = {}
    for signum in TERMINATING_SIGNALS:
        with contextlib.suppress(OSError, ValueError):
            previous[signum] = signal.signal(signum, handler)
    try:
        yield
    finally:
        for signum, old in previous.items():
            with contextlib.suppress(OSError, ValueError, TypeError):
                signal.signal(signum, old)


class HeldWarnings:
    """The numerical warnings held back while a command ran.

    Attributes:
        prog: ``upspu-pin <command>``, the prefix of each line.
        messages: The distinct messages, in order.
    """

    def __init__(self, prog: str) -> None:
        self.prog = prog
        self.messages: list[str] = []

    def hold(self, message: str) -> None:
        """Keep ``message`` (once)."""
        if message not in self.messages:
            self.messages.append(message)

    def show(self, stream: TextIO | None = None) -> None:
        """Print each held message as one warning line."""
        out = stream or sys.stderr
        for message in self.messages:
            print(f"{self.prog}: warning: {message}", file=out)
        self.messages.clear()


@contextlib.contextmanager
def deferred_warnings(prog: str) -> Iterator[HeldWarnings]:
    """Show warnings as one line each; hold back RuntimeWarnings until :meth:`HeldWarnings.show`.

    A numerical RuntimeWarning (overflow, invalid value) comes before the
    error it leads to; the error line says what went wrong, so on failure the
    caller drops them, and on success shows them after the output.
    """
    held = HeldWarnings(prog)
    with warnings.catch_warnings():
        def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                 file: TextIO | None = None, line: str | None = None) -> None:
            text = " ".join(str(message).split())
            if issubclass(category, RuntimeWarning):
                held.hold(text)
            else:
                print(f"{prog}: warning: {text}", file=file or sys.stderr)

        warnings.showwarning = show
        yield held
