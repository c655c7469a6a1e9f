"""A second process that draws some of the paper's figures while the command's own process works.

Drawing the nine figures of a paper run is about 1.5 s of Python in matplotlib, one core's work; on a
machine with a second core, half of them can be drawn there meanwhile. ``shoal run`` starts the worker
first thing (:func:`start`), so that its Python start and its matplotlib import (about 0.5 s) happen
while the command imports JAX and simulates; the worker then waits on its standard input. When the
Result is ready, :func:`shoal.plots.paper.start_paper_figures` sends it the specifications of its share
of the figures (numpy arrays and labels, pickled: the worker imports neither JAX nor xarray), and
collects the file names it wrote.

It is started only where a core is idle (:func:`idle_core`): on a machine busy with other work it would
only compete with the command for a core.

The worker ignores SIGINT, SIGTERM and SIGHUP (the command's process handles them and stops it) and exits when its
standard input closes, so it never outlives the command. Anything that goes wrong in it (it cannot
start, it fails, it is killed) costs only time: the command draws the figures itself.
"""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import signal
import subprocess
import sys
import threading
from pathlib import Path

__all__ = ["FigureWorker", "idle_core", "start"]


def _warm_up(Figure) -> None:
    """Draw a throw-away figure with what the time-series figures use (a symmetric-log axis whose tick
    labels are powers of ten in mathtext, a legend, titles), so that matplotlib's font, text-layout and
    mathtext caches are filled while the command is still simulating."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=(4.0, 3.0), dpi=120)
    ax_lin, ax_log = fig.subplots(1, 2)
    ax_lin.plot([0.0, 1.0], [0.0, 1.0], label="x actual")
    ax_lin.legend(loc="best", fontsize=8)
    ax_lin.set_title("transient", fontsize=10)
    ax_lin.set_xlabel("time (s)")
    ax_lin.set_ylabel("x (m)")
    ax_log.plot([0.0, 1.0], [-1e6, 1e6])
    ax_log.set_yscale("symlog", linthresh=1.0)
    ax_log.set_yticks([-(10.0**k) for k in range(6, 0, -1)] + [0.0] + [10.0**k for k in range(1, 7)])
    fig.suptitle("warm-up", fontsize=13)
    FigureCanvasAgg(fig).draw()
    fig.clear()


def _serve() -> None:
    """The worker's main: import, warm up, draw what arrives on stdin, answer on stdout as JSON."""
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):  # the command's process handles them, and stops this one
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    from matplotlib.figure import Figure

    from shoal.plots import paper

    with contextlib.suppress(Exception):  # only a cache warm-up
        _warm_up(Figure)
    data = sys.stdin.buffer.read()
    if not data:
        return  # nothing to draw: the command needed no figures, or it stopped
    try:
        job = pickle.loads(data)
        written = paper._render(Figure, job["figures"], Path(job["folder"]), reuse=job["reuse"])
        answer = {"written": [str(p) for p in written]}
    except Exception as exc:  # noqa: BLE001 - handed back to the command, which draws them itself
        answer = {"error": f"{exc.__class__.__name__}: {exc}"}
    sys.stdout.write(json.dumps(answer) + "\n")
    sys.stdout.flush()


class FigureWorker:
    """Handle of a started worker process: :meth:`submit` figures once, :meth:`result` or :meth:`stop`."""

    def __init__(self, process: subprocess.Popen):
        self._process = process
        self._feed: threading.Thread | None = None
        self._feed_error: BaseException | None = None

    def submit(self, figures, folder: Path, *, reuse: bool) -> bool:
        """Send ``figures`` (series specifications of :func:`shoal.plots.paper._figure_specs`) to be
        drawn into ``folder``; ``False`` if the worker is gone (then draw them here)."""
        if self._process.poll() is not None or self._feed is not None:
            return False
        data = pickle.dumps(
            {"figures": figures, "folder": str(folder), "reuse": reuse}, protocol=pickle.HIGHEST_PROTOCOL
        )

        def feed():  # on a thread: a pipe takes 64 KiB at a time, and the worker reads as it can
            try:
                self._process.stdin.write(data)
                self._process.stdin.close()
            except BaseException as exc:  # noqa: BLE001 - a worker that died: result() says so
                self._feed_error = exc

        self._feed = threading.Thread(target=feed, name="shoal-figure-feed", daemon=True)
        self._feed.start()
        return True

    def result(self) -> list[Path] | None:
        """Wait for the worker; the paths it wrote, or ``None`` if it failed (nothing it wrote is kept)."""
        if self._feed is not None:
            self._feed.join()
        try:
            out = self._process.stdout.read()
            self._process.wait()
        except (OSError, ValueError):
            out = b""
        try:
            answer = json.loads(out.decode().strip().splitlines()[-1])
        except (ValueError, IndexError, UnicodeDecodeError):
            answer = {}
        if self._feed_error is not None or self._process.returncode != 0 or "written" not in answer:
            return None
        return [Path(p) for p in answer["written"]]

    def stop(self) -> None:
        """End the worker (at once, whatever it is doing) and reap it; safe to call more than once."""
        if self._process.poll() is None:
            self._process.kill()
        try:
            self._process.wait()
        except OSError:  # pragma: no cover
            pass
        for pipe in (self._process.stdin, self._process.stdout):
            try:
                if pipe is not None:
                    pipe.close()
            except (OSError, ValueError):
                pass


def idle_core() -> bool:
    """Whether a core is likely free for the worker: more than one, and a 1-minute load average below
    the number of cores. On a machine busy with other work a second process only competes with this
    one: on this project's 2 cores, a second run of the paper took 5.3 s with the worker against 5.6 s
    without at a load average of 2.8, but 9.2 s against 6.0 s at a load average of 6."""
    cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # pragma: no cover - no load average on this platform
        load = 0.0
    return cores >= 2 and load < cores


def start(*, check_load: bool = True) -> FigureWorker | None:
    """Start a worker (it imports matplotlib and waits); ``None`` where no core is free for it
    (:func:`idle_core`, unless ``check_load`` is false) or the process cannot be started."""
    if (os.cpu_count() or 1) < 2 or (check_load and not idle_core()):
        return None
    root = str(Path(__file__).resolve().parents[2])  # the folder holding this `shoal` package
    code = f"import sys; sys.path.insert(0, {root!r}); from shoal.plots.worker import _serve; _serve()"
    env = {**os.environ, "MPLBACKEND": "agg"}
    try:
        process = subprocess.Popen(
            [sys.executable, "-c", code],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=env,
            close_fds=True,
        )
    except OSError:
        return None
    return FigureWorker(process)
