"""Signals: SIGINT (Ctrl-C), SIGTERM (a job scheduler's stop) and SIGHUP (a closed terminal) are one
policy: recorded, held around C-extension imports, deferred while outputs are swapped in, then acted
on where Shoal can clean up, with one line and the exit code 128 + the signal's number; and
:func:`_guard`, which turns every way a command can end into one line and an exit code."""

from __future__ import annotations

import contextlib
import errno
import gc
import os
import signal
import sys
import threading

import typer

from shoal.cli.common import EXIT_BROKEN_PIPE, _fail
from shoal.errors import EnvironmentProblem, ShoalError, one_line

# -- interruption -------------------------------------------------------------------------------


#: Set by a command that finished with nothing left to clean up (its files are closed and renamed into
#: place, it started no process and left no thread running): :func:`main` then exits at once.
_QUICK_EXIT = False


#: The signals that stop a command, each with the one line it prints; the exit code is 128 + the
#: signal's number, as a shell reports a process the signal ended (130, 143, 129).
STOP_SIGNALS = {
    signal.SIGINT: "interrupted",
    signal.SIGTERM: "terminated (SIGTERM)",
    **({signal.SIGHUP: "hung up (SIGHUP)"} if hasattr(signal, "SIGHUP") else {}),
}


class _Interrupt:
    seen = False  # a stop signal arrived (even if the KeyboardInterrupt it raised was swallowed)
    signum = signal.SIGINT  # the first one that arrived (a bare KeyboardInterrupt counts as SIGINT)
    deferred = 0  # > 0 inside a section that must finish (swapping outputs in, cleaning up)
    reported = False

    @classmethod
    def _signal(cls):
        return cls.signum if cls.seen and cls.signum in STOP_SIGNALS else signal.SIGINT

    @classmethod
    def line(cls) -> str:
        """The one line an interruption prints: ``interrupted``, ``terminated (SIGTERM)``, ..."""
        return STOP_SIGNALS[cls._signal()]

    @classmethod
    def code(cls) -> int:
        """128 + the signal's number: 130 (SIGINT), 143 (SIGTERM), 129 (SIGHUP)."""
        return 128 + int(cls._signal())


#: The exit codes an interruption can end with.
STOP_CODES = frozenset(128 + int(s) for s in STOP_SIGNALS)


def _on_signal(signum, frame):  # pragma: no cover - exercised by the signal process tests
    if not _Interrupt.seen:
        _Interrupt.signum = signum
    _Interrupt.seen = True
    if _Interrupt.deferred == 0:
        raise KeyboardInterrupt


_on_sigint = _on_signal  # (its older name)


def install_sigint_handler() -> None:
    """Record every SIGINT, SIGTERM and SIGHUP, and raise it as KeyboardInterrupt only outside
    deferred sections (:data:`STOP_SIGNALS`; a signal the parent set to be ignored, as ``nohup``
    does for SIGHUP, stays ignored).

    A KeyboardInterrupt that lands in a callback (a garbage-collector hook of jax) is swallowed
    there; :func:`_unraisable` keeps it from printing an "Exception ignored" traceback and the
    record makes the next :func:`_checkpoint` raise it again, so no interruption is lost.
    """
    if threading.current_thread() is threading.main_thread():
        for signum in STOP_SIGNALS:
            if signum != signal.SIGINT and signal.getsignal(signum) == signal.SIG_IGN:
                continue  # nohup, or a parent that asked for it
            signal.signal(signum, _on_signal)
        sys.unraisablehook = _unraisable


def _unraisable(unraisable) -> None:
    """An interrupt swallowed in a callback is recorded (and acted on later), not printed; so is
    HDF5's complaint, while h5py frees a file, about the write that failed (the command's one line
    names that failure: a full disk would otherwise print dozens of tracebacks)."""
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        _Interrupt.seen = True
        return
    if "h5py" in repr(unraisable.object) + str(getattr(unraisable, "err_msg", "")) and "file write failed" in str(
        unraisable.exc_value
    ):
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
    """Hold the stop signals (:data:`STOP_SIGNALS`) at the OS level (they are delivered on leaving),
    e.g. around C-extension imports.

    An interrupt that lands inside an extension's initialisation can leave it half built and crash
    the interpreter later (a segmentation fault at exit); held, it arrives after the import.
    Threads started meanwhile inherit the mask, so they never take the signal themselves.
    """
    can = hasattr(signal, "pthread_sigmask") and threading.current_thread() is threading.main_thread()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, set(STOP_SIGNALS)) if can else None
    try:
        yield
    finally:
        if can:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


_signals_held = _sigint_held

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
            import jax

            import shoal.metrics
            import shoal.runner
            import shoal.scenario  # noqa: F401

            if figures:
                import matplotlib.backends.backend_agg
                import matplotlib.figure  # noqa: F401
            _check_backend(jax)
        if not _FROZEN:  # once per process: a command imports once (tests invoke many in one process)
            gc.freeze()
            _FROZEN = True
    finally:
        if enabled:
            gc.enable()
    _checkpoint()


def _check_backend(jax) -> None:
    """Start JAX's backend now, so that one it cannot start (``JAX_PLATFORMS`` naming a platform this
    machine or this install lacks) is named as the environment's problem, not the scenario's or Shoal's.
    (Every command that imports jax starts the backend soon after anyway.)"""
    try:
        jax.devices()
    except Exception as exc:  # noqa: BLE001 - jax says RuntimeError, or a bare AssertionError (cuda)
        platforms = os.environ.get("JAX_PLATFORMS", "").strip()
        detail = one_line(f"{exc.__class__.__name__}: {exc}".rstrip(": "), limit=200)
        if platforms:
            raise EnvironmentProblem(
                f"JAX_PLATFORMS={platforms}: JAX cannot start that backend on this machine ({detail}); unset "
                "JAX_PLATFORMS (or set it to cpu), or, for an NVIDIA GPU, install the GPU extra "
                "(pip install 'shoal[gpu]') and check that the GPU is visible (nvidia-smi)"
            ) from None
        raise EnvironmentProblem(
            f"JAX cannot start a backend on this machine ({detail}); set JAX_PLATFORMS=cpu, or reinstall jax "
            "(pip install --force-reinstall jax jaxlib)"
        ) from None


def _interrupted(detail: str = "") -> None:
    if not _Interrupt.reported:
        _Interrupt.reported = True
        with contextlib.suppress(OSError, ValueError):  # a terminal that hung up takes no more lines
            sys.stderr.write(f"{_Interrupt.line()}{detail}\n")
            sys.stderr.flush()
    raise typer.Exit(_Interrupt.code())


#: What an operating-system error says about the machine, and what to do (by errno).
_OS_REMEDIES = {
    errno.ENAMETOOLONG: ("path too long for the file system", (
        "each name may have at most 255 bytes and a whole path at most 4096 (PATH_MAX): choose a shorter --out"
    )),
    errno.ENOSPC: ("no space left on the device", "free some space or choose an --out on another disk"),
    errno.EDQUOT: ("disk quota exceeded", "free some space or choose an --out on another disk"),
    errno.EIO: ("input/output error (the disk or the file system failed)", (
        "check the disk, or choose an --out on another disk"
    )),
    errno.EROFS: ("read-only file system", "choose a writable --out"),
    errno.EACCES: ("permission denied", "choose a folder you may write, or change its permissions"),
    errno.EPERM: ("operation not permitted", "choose a folder you may write, or change its permissions"),
    errno.EMFILE: ("too many open files", "raise the limit (ulimit -n) or close other programs"),
    errno.ENOMEM: ("out of memory", "close other programs or use a smaller scenario"),
}


def _errno(exc: OSError) -> int | None:
    """The errno of ``exc``, or the one HDF5 names in its message (h5py raises errno-less OSErrors)."""
    if exc.errno is not None:
        return exc.errno
    import re

    found = re.search(r"errno\s*=\s*(\d+)", str(exc))
    return int(found.group(1)) if found else None


def os_problem(exc: OSError, what: str | None = None) -> str | None:
    """One line for an operating-system error the machine caused (the disk, the path, a limit):
    ``WHAT: cause (ENAME); remedy``, ``WHAT`` by default the file it names; None for an errno not in
    :data:`_OS_REMEDIES`."""
    code = _errno(exc)
    known = _OS_REMEDIES.get(code)
    if known is None:
        return None
    cause, fix = known
    where = what if what is not None else exc.filename
    where = f"{one_line(str(where), limit=300)}: " if where else ""
    name = errno.errorcode.get(code, str(code))
    detail = f"{name}: {exc.strerror}" if exc.strerror and exc.strerror != os.strerror(code) else name
    return f"{where}{cause} ({one_line(detail, limit=200)}); {fix}"


def _stdout_closed() -> None:
    """The reader of stdout went away (``shoal scenarios | head -2``): stop quietly, as command-line
    tools do, with 141 (128 + SIGPIPE, what a shell reports for a tool that SIGPIPE ended)."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # the interpreter's last flush then goes nowhere, quietly
        os.close(devnull)
    raise typer.Exit(EXIT_BROKEN_PIPE)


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
        if isinstance(exc, BrokenPipeError):
            _stdout_closed()
        if isinstance(exc, OSError) and (message := os_problem(exc)) is not None:
            _fail(message)  # the machine's (a path too long, a full or failing disk): named as such
        _fail(
            f"internal error ({exc.__class__.__name__}: {exc}); this is a bug in Shoal: please report it "
            "with the command and the scenario file"
        )
