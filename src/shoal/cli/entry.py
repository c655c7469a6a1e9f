"""The console script: ``shoal = "shoal.cli:main"``."""

from __future__ import annotations

import contextlib
import os
import sys

from shoal.cli import interrupts
from shoal.cli.common import EXIT_BROKEN_PIPE, EXIT_ERROR, _error_line, app
from shoal.cli.interrupts import STOP_CODES, _Interrupt, _stdout_closed, install_sigint_handler


def main(argv: list[str] | None = None) -> None:  # pragma: no cover - the console-script entry point
    """The ``shoal`` console script: the stop signals handled first, then the command; one line for any error."""
    install_sigint_handler()
    try:
        try:
            code = app(args=argv, standalone_mode=False)
            code = code if isinstance(code, int) else 0
        except KeyboardInterrupt:
            code = _Interrupt.code()
        except BrokenPipeError:  # `shoal --help | head -1`: quiet, as command-line tools are
            code = _quiet_broken_pipe()
        except Exception as exc:  # noqa: BLE001 - a malformed command line (click's usage errors)
            code = _usage_error(exc)
    except KeyboardInterrupt:  # a second signal while the first was being handled
        code = _Interrupt.code()
    if code in STOP_CODES:  # (a signal after the outputs were swapped in does not undo a finished run)
        with contextlib.suppress(BaseException):
            if not _Interrupt.reported:
                sys.stderr.write(_Interrupt.line() + "\n")
            sys.stdout.flush()
            sys.stderr.flush()
        # Skip the interpreter's teardown: jax's threads and atexit hooks, stopped mid-flight,
        # can print "Exception ignored" tracebacks or crash it; everything Shoal owns is cleaned up.
        os._exit(code)
    if code in (EXIT_BROKEN_PIPE, EXIT_ERROR):
        # A failed command has already cleaned up what it created (staging removed, workers stopped),
        # and tearing down after a failed write can crash the interpreter (HDF5 freeing a file the
        # full disk left half written: a segmentation fault in place of the exit code).
        with contextlib.suppress(BaseException):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code)
    if code == 0 and interrupts._QUICK_EXIT:
        # Tearing the interpreter down (freeing jax's, XLA's and matplotlib's objects one by one) takes
        # about 0.6 s after a run and saves nothing: the run's files are already complete.
        with contextlib.suppress(BaseException):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(0)
    sys.exit(code)


def _usage_error(exc: Exception) -> int:
    """Print a command-line error (click's) as one line; exit code 2, as click gives it."""
    if type(exc).__name__ == "NoArgsIsHelpError" and hasattr(exc, "show"):
        exc.show()  # `shoal` alone: the help text
        return getattr(exc, "exit_code", 2)
    if not hasattr(exc, "format_message"):
        _error_line(f"internal error ({exc.__class__.__name__}: {exc}); this is a bug in Shoal: please report it")
        return EXIT_ERROR
    ctx = getattr(exc, "ctx", None)
    where = f"; see `{ctx.command_path} --help`" if ctx is not None else "; see `shoal --help`"
    _error_line(exc.format_message().rstrip(".") + where)
    return getattr(exc, "exit_code", 2)


def _quiet_broken_pipe() -> int:
    try:
        _stdout_closed()
    except BaseException as exc:  # noqa: BLE001 - typer.Exit(EXIT_BROKEN_PIPE)
        return getattr(exc, "exit_code", EXIT_BROKEN_PIPE)
    return EXIT_BROKEN_PIPE
