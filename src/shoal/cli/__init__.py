"""The ``shoal`` command. The only package that talks to the user or exits with a code.

What it guarantees (the README's "What Shoal guarantees on bad input and interruption"):

* Bad input: one line ``error: ...`` on stderr, exit code 1, never a traceback. Messages are
  printed as plain text (no markup, no highlighting), one line, at most
  :data:`shoal.errors.MESSAGE_LIMIT` characters (:func:`shoal.errors.one_line`).
* Output locations come only from ``--out`` or from the scenario's name made into a safe slug
  (:func:`slug`), so a scenario file cannot make Shoal write outside ``runs/``.
* Outputs are written into a temporary sibling folder of ``--out`` and swapped in only when all
  of them are complete (:class:`_Staging`): a failed or interrupted run leaves ``--out`` as it
  was (an ``--out`` it had to create is removed again); a successful one replaces exactly the
  files it wrote, removes only stale figure files of its own (:data:`SHOAL_FIGURES`) and says
  which files it replaced.
* Ctrl-C at any stage: one line ``interrupted`` on stderr, exit code 130, ``--out`` as it was.
  SIGINT is held while the C extensions (jax, XLA, HDF5, matplotlib) are imported, and is
  deferred while outputs are swapped in, so it lands only where Shoal can clean up.

The modules: :mod:`~shoal.cli.common` (the application, exit codes, file lists, printing a line),
:mod:`~shoal.cli.interrupts` (SIGINT, the heavy imports, :func:`_guard`), :mod:`~shoal.cli.output`
(output locations, staging), :mod:`~shoal.cli.overrides` (a scenario with ``--duration``, ``--dt``
and ``--set``), :mod:`~shoal.cli.progress` (progress bars), :mod:`~shoal.cli.figures` (a run's
figures), one module per command (:mod:`~shoal.cli.run`, ``scenarios``, ``validate``, ``new``,
``compare``, ``bench``, ``sweep``, ``report``) and :mod:`~shoal.cli.entry` (:func:`main`, the console script).
The commands are registered on :data:`app` in the order ``shoal --help`` lists them.
"""

# ruff: noqa: F401 - the names below are the package's, as they were of the one module it was

from __future__ import annotations

# The commands register themselves on `app` when imported, in this order (the order of `shoal --help`).
# isort: off
from shoal.cli import run as _run_command
from shoal.cli import scenarios as _scenarios_command
from shoal.cli import validate as _validate_command
from shoal.cli import new as _new_command
from shoal.cli import compare as _compare_command
from shoal.cli import bench as _bench_command
from shoal.cli import sweep as _sweep_command
from shoal.cli import report as _report_command
from shoal.cli import export as _export_command

# isort: on
from shoal.cli.common import (
    COMPARE_FILES,
    EXIT_ERROR,
    EXIT_INTERRUPTED,
    RESULT_FILES,
    SHOAL_FIGURES,
    SLUG_LIMIT,
    _console,
    _error_line,
    _fail,
    _say,
    app,
)
from shoal.cli.compare import _write_comparison
from shoal.cli.entry import _usage_error, main
from shoal.cli.figures import _draw_figures, _figure_worker
from shoal.cli.interrupts import (
    _checkpoint,
    _deferred,
    _guard,
    _import_heavy,
    _Interrupt,
    _interrupted,
    _on_sigint,
    _sigint_held,
    _unraisable,
    install_sigint_handler,
)
from shoal.cli.output import (
    _number,
    _previous_scenario,
    _refuse_other_scenario,
    _report,
    _stage_result,
    _Staging,
    default_out,
    slug,
)
from shoal.cli.overrides import _load, parse_set, parse_value, with_sets
from shoal.cli.progress import _simulate, _sweep_progress
from shoal.cli.run import _summary
from shoal.cli.sweep import SWEEP_FILES, _discard_new_sweep, _missing_folders, _refuse_other_sweep

__all__ = [
    "COMPARE_FILES",
    "EXIT_ERROR",
    "EXIT_INTERRUPTED",
    "RESULT_FILES",
    "SHOAL_FIGURES",
    "SLUG_LIMIT",
    "SWEEP_FILES",
    "app",
    "default_out",
    "install_sigint_handler",
    "main",
    "parse_set",
    "parse_value",
    "slug",
    "with_sets",
]
