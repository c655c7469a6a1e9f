"""The ``shoal`` application, its exit codes, the files it writes, and how it prints a line."""

from __future__ import annotations

import sys

import typer
import typer.core

from shoal.errors import one_line


class _ShoalGroup(typer.core.TyperGroup):
    """The command group, checking what click's own parsing cannot tell apart (:func:`_refuse_empty_out`)."""

    def resolve_command(self, ctx, args):
        name, command, rest = super().resolve_command(ctx, args)
        _refuse_empty_out(rest)
        return name, command, rest


def _refuse_empty_out(args: list[str]) -> None:
    """Refuse ``--out ''`` (an unset shell variable, ``--out "$DIR"``): as a path it is the current
    folder, where a run would write its files among the user's. ``--out .`` says so on purpose."""
    for k, arg in enumerate(args):
        if arg == "--":
            return
        if arg == "--out=" or (arg in ("--out", "-o") and k + 1 < len(args) and args[k + 1] == ""):
            _fail(f"{arg.rstrip('=')} '': an empty path is not a folder; give a folder name (--out . for the current folder)")


app = typer.Typer(
    cls=_ShoalGroup,
    help=(
        "Shoal: simulate and control formations of autonomous underwater vehicles.\n\n"
        "Start with `shoal run paper --out runs/paper`, which reproduces Subudhi & Sahu (ACODS-2012): "
        "three AUVs on concentric circles under the adaptive formation law."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

#: Exit codes: a bad input or a failed run; an interruption, 128 + the signal's number as shells
#: report it (SIGINT 130, SIGTERM 143, SIGHUP 129: :data:`shoal.cli.interrupts.STOP_SIGNALS`); and
#: a stdout whose reader went away (128 + SIGPIPE, as for a tool that SIGPIPE ended).
EXIT_ERROR, EXIT_INTERRUPTED, EXIT_TERMINATED, EXIT_HANGUP, EXIT_BROKEN_PIPE = 1, 130, 143, 129, 141

#: The figure files ``shoal run`` draws (:func:`shoal.plots.paper.write_paper_figures`). A run
#: removes a file of this list from OUT/figures when it did not redraw it (it would belong to an
#: earlier result); any other file in OUT/figures is the user's and is never touched.
SHOAL_FIGURES = (
    "fig05_trajectories_3d.png",
    "fig06_position_heading.png",
    "fig07_velocities.png",
    "fig08_position_errors.png",
    "fig09_velocity_errors.png",
    "fig10_forces.png",
    "fig11_distance_12.png",
    "fig12_distance_23.png",
    "fig13_distance_error.png",
    "current_field.png",  # shoal.plots.currents.CURRENT_FIGURE, for a run in a current
    "thruster_usage.png",  # shoal.plots.thrusters.THRUSTER_FIGURE, for a vehicle with thrusters
)
#: The files of a run's result (besides its figures).
RESULT_FILES = ("result.nc", "metrics.json", "scenario.toml")
#: What ``shoal compare`` writes beside the runs' folders (``compare_estimates.png`` only when some run
#: has parameter estimates; an older one is removed when none has).
COMPARE_FILES = ("compare.csv", "compare.md", "compare.png", "compare_traces.png", "compare_estimates.png")
#: Longest slug (folder name) made from a scenario name.
SLUG_LIMIT = 80


# -- messages -----------------------------------------------------------------------------------


def _say(text: str) -> None:
    """One plain line on stdout (no markup: names may hold brackets)."""
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _error_line(message: str) -> None:
    sys.stderr.write(f"error: {one_line(message)}\n")
    sys.stderr.flush()


def _fail(message: str, code: int = EXIT_ERROR):
    _error_line(message)
    raise typer.Exit(code)


def _console(stderr: bool = False):
    from rich.console import Console

    return Console(stderr=stderr, highlight=False, markup=False, emoji=False)
