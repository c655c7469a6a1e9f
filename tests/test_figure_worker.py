"""The figure worker (shoal.plots.worker): the figures it draws are byte for byte those drawn in the
command's own process, whatever happens to it; it imports neither JAX nor xarray; it never outlives
its command."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest
from test_plots import synthetic

from shoal.plots import paper
from shoal.plots import worker as worker_mod


def _files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _draw_here(ds, folder):
    folder.mkdir()
    return paper.write_paper_figures(ds, folder)


def test_the_worker_draws_the_same_files_as_the_process_itself(tmp_path):
    ds = synthetic()
    here = _draw_here(ds, tmp_path / "here")
    worker = worker_mod.start(check_load=False)
    assert worker is not None
    try:
        (tmp_path / "split").mkdir()
        finish = paper.start_paper_figures(ds, tmp_path / "split", worker=worker)
        answered = []
        result = worker.result
        worker.result = lambda: answered.append(result()) or answered[-1]
        split = finish()
    finally:
        worker.stop()
    # the worker drew the second half (Figs 9-13), and said so
    assert [p.name for p in answered[0]] == [p.name for p in here[4:]]
    assert [p.name for p in split] == [p.name for p in here]
    assert _files(tmp_path / "split") == _files(tmp_path / "here")  # the same bytes, no temporary files


@pytest.mark.slow
@pytest.mark.parametrize("when", ["before", "after"])
def test_a_dead_worker_costs_no_figure(tmp_path, when):
    ds = synthetic()
    here = _draw_here(ds, tmp_path / "here")
    worker = worker_mod.start(check_load=False)
    (tmp_path / "split").mkdir()
    if when == "before":  # it died before it got its share: the process keeps all of them
        worker.stop()
    finish = paper.start_paper_figures(ds, tmp_path / "split", worker=worker)
    if when == "after":  # killed while it had its share: the process draws that share itself
        worker._process.kill()
    split = finish()
    worker.stop()
    assert [p.name for p in split] == [p.name for p in here]
    assert _files(tmp_path / "split") == _files(tmp_path / "here")


def test_the_worker_needs_neither_jax_nor_xarray_and_ends_with_its_input():
    code = (
        "import sys; from shoal.plots import worker; worker._serve(); "
        "print(sorted(m for m in ('jax', 'xarray', 'pandas', 'shoal.sim.result') if m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], input=b"", capture_output=True, timeout=60, check=True
    )  # an empty input: nothing to draw, it returns at once
    assert done.stdout.decode().strip() == "[]"


def test_stop_ends_the_worker_at_once():
    """stop() kills the worker whatever it is doing (here still importing matplotlib) and reaps it: it
    ends by SIGKILL, not by finishing its work or reading its input to the end, so nothing waits on it."""
    worker = worker_mod.start(check_load=False)
    assert worker._process.poll() is None  # busy, not yet waiting for work
    worker.stop()
    assert worker._process.returncode == -signal.SIGKILL
    worker.stop()  # safe again: nothing left to end
    assert worker._process.returncode == -signal.SIGKILL and worker._process.stdin.closed


@pytest.mark.parametrize(
    ("cores", "load", "started"), [(1, 0.0, False), (2, 0.3, True), (2, 1.9, True), (2, 2.0, False), (16, 6.0, True)]
)
def test_the_worker_starts_only_where_a_core_is_idle(monkeypatch, cores, load, started):
    monkeypatch.setattr(worker_mod.os, "cpu_count", lambda: cores)
    monkeypatch.setattr(worker_mod.os, "getloadavg", lambda: (load, load, load))
    assert worker_mod.idle_core() is started
    launched = []
    monkeypatch.setattr(worker_mod.subprocess, "Popen", lambda *a, **k: launched.append(a) or object())
    assert (worker_mod.start() is not None) is started
    assert len(launched) == int(started)
