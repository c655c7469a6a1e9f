"""Ctrl-C: SIGINT recorded, held around C-extension imports, deferred while outputs are swapped in;
and :func:`_guard`, which turns every way a command can end into one line and an exit code."""

from __future__ import annotations

import contextlib
import gc
import signal
import sys
import threading

import typer

from shoal.cli.common import EXIT_INTERRUPTED, _fail
from shoal.errors import ShoalError

# -- interruption -------------------------------------------------------------------------------


#: Set by a command that finished with nothing left to clean up (its files are closed and renamed into
#: place, it started no process and left no thread running): :func:`main` then exits at once.
_QUICK_EXIT = False


class _Interrupt:
    seen = False  # a SIGINT arrived (even if the KeyboardInterrupt it raised was swallowed)
    deferred = 0  # > 0 inside a section that must finish (swapping outputs in, cleaning up)
    reported = False


def _on_sigint(signum, frame):  # pragma: no cover - exercised by the SIGINT process tests
    _Interrupt.seen = True
    if _Interrupt.deferred == 0:
        raise KeyboardInterrupt


def install_sigint_handler() -> None:
    """Record every SIGINT, and raise it as KeyboardInterrupt only outside deferred sections.

    A KeyboardInterrupt that lands in a callback (a garbage-collector hook of jax) is swallowed
    there; :func:`_unraisable` keeps it from printing an "Exception ignored" traceback and the
    record makes the next :func:`_checkpoint` raise it again, so no interruption is lost.
    """
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _on_sigint)
        sys.unraisablehook = _unraisable


def _unraisable(unraisable) -> None:
    """An interrupt swallowed in a callback is recorded (and acted on later), not printed."""
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        _Interrupt.seen = True
        return
    sys.__unraisablehook__(unraisable)


def _checkpoint() -> None:
    if _Interrupt.seen:
        raise KeyboardInterrupt


@contextlib.contextmanager
def _deferred():
    """SIGINT is recorded but not raised inside (the caller checks :func:`_checkpoint` after)."""
    _Interrupt.deferred += 1
    try:
        yield
    finally:
        _Interrupt.deferred -= 1


@contextlib.contextmanager
def _sigint_held():
    """Hold SIGINT at the OS level (it is delivered on leaving), e.g. around C-extension imports.

    An interrupt that lands inside an extension's initialisation can leave it half built and crash
    the interpreter later (a segmentation fault at exit); held, it arrives after the import.
    Threads started meanwhile inherit the mask, so they never take the signal themselves.
    """
    can = hasattr(signal, "pthread_sigmask") and threading.current_thread() is threading.main_thread()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if can else None
    try:
        yield
    finally:
        if can:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


_FROZEN = False  # whether _import_heavy froze the imported modules' objects (gc.freeze) already


def _import_heavy(figures: bool = False) -> None:
    """Import the numerical stack with SIGINT held, then act on an interrupt that arrived meanwhile.

    The garbage collector is paused while importing, and the modules' objects are then moved out of
    its reach (``gc.freeze``): otherwise every later collection walks the hundreds of thousands of
    objects that jax, xarray and matplotlib create at import (about 0.4 s of a paper run).
    """
    global _FROZEN
    enabled = gc.isenabled()
    gc.disable()
    try:
        with _sigint_held():
            import h5netcdf  # noqa: F401
            import jax  # noqa: F401

            import shoal.metrics
            import shoal.runner
            import shoal.scenario  # noqa: F401

            if figures:
                import matplotlib.backends.backend_agg
                import matplotlib.figure  # noqa: F401
        if not _FROZEN:  # once per process: a command imports once (tests invoke many in one process)
            gc.freeze()
            _FROZEN = True
    finally:
        if enabled:
            gc.enable()
    _checkpoint()


def _interrupted(detail: str = "") -> None:
    if not _Interrupt.reported:
        _Interrupt.reported = True
        sys.stderr.write(f"interrupted{detail}\n")
        sys.stderr.flush()
    raise typer.Exit(EXIT_INTERRUPTED)


@contextlib.contextmanager
def _guard():
    """Turn every way a command can end into one line and an exit code."""
    try:
        yield
    except typer.Exit:
        raise
    except KeyboardInterrupt:
        _interrupted()
    except ShoalError as exc:
        if _Interrupt.seen:
            _interrupted()
        _fail(str(exc))
    except MemoryError:
        _fail("out of memory; shorten simulation.duration, raise simulation.log_every or use fewer vehicles")
    except Exception as exc:  # noqa: BLE001 - a bug: still one line, never a traceback
        if _Interrupt.seen:  # e.g. a KeyboardInterrupt that surfaced inside XLA as a runtime error
            _interrupted()
        _fail(
            f"internal error ({exc.__class__.__name__}: {exc}); this is a bug in Shoal: please report it "
            "with the command and the scenario file"
        )
