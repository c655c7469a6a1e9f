"""The figures of a run: drawn beside the result, half of them in a second process where a core is idle."""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path

from shoal.cli.interrupts import _checkpoint
from shoal.errors import ShoalError


@contextlib.contextmanager
def _figure_worker(wanted: bool):
    """A second process for half of the figures (:mod:`shoal.plots.worker`), started now so that its
    start-up overlaps the simulation; ``None`` where not wanted or not possible. By default it starts
    where a core is idle (:func:`shoal.plots.worker.idle_core`); ``SHOAL_FIGURE_WORKER=0`` turns it off,
    ``=1`` starts it whatever the load. Stopped on leaving, however the command ends."""
    worker = None
    choice = os.environ.get("SHOAL_FIGURE_WORKER", "").strip()
    if wanted and choice != "0":
        from shoal.plots import worker as worker_mod

        worker = worker_mod.start(check_load=choice != "1")
    try:
        yield worker
    finally:
        if worker is not None:
            worker.stop()


def _draw_figures(ds, folder: Path, worker=None, meanwhile=None) -> tuple[list[str], str | None]:
    """Draw the paper's figures into ``folder``: ``(file names written, None)`` or ``([], why not)``.

    With a figure ``worker``, ``meanwhile()`` (writing the result) runs while it draws its share.
    A figure that cannot be drawn does not cost the run its result: the reason is reported instead.
    A figure that was drawn but cannot be written (a full or failing disk) is an output the run
    promised and lost: that fails the run (:func:`shoal.cli.output.write_failed`).
    """
    from shoal.cli.output import shown, write_failed
    from shoal.plots.paper import start_paper_figures

    try:
        folder.mkdir(exist_ok=True)
    except OSError as exc:
        raise write_failed(exc, folder) from None
    finish = error = None
    try:
        finish = start_paper_figures(ds, folder, worker=worker)  # the pairs: the Result's formation edges
    except (KeyboardInterrupt, OSError):
        raise
    except Exception as exc:  # noqa: BLE001 - reported, and the result is still written
        error = exc
    if meanwhile is not None:
        meanwhile()
    try:
        if error is not None:
            raise error
        written = finish()
    except KeyboardInterrupt:
        raise
    except OSError as exc:
        if isinstance(exc, ShoalError):
            raise
        shutil.rmtree(folder, ignore_errors=True)
        if exc.filename:
            raise write_failed(exc, Path(exc.filename)) from None
        raise write_failed(exc, folder, f"the figures into {shown(folder)}") from None
    except Exception as exc:  # noqa: BLE001 - reported, and the result is still written
        shutil.rmtree(folder, ignore_errors=True)
        return [], f"figures not drawn ({exc.__class__.__name__}: {exc})"
    _checkpoint()
    return sorted(Path(p).name for p in written), None
