"""``shoal report``: the interactive page of a finished run, made again from its output folder."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from shoal.cli.common import _say, app
from shoal.cli.interrupts import _guard, _import_heavy


@app.command()
def report(
    folder: Annotated[Path, typer.Argument(
            help="The output folder of `shoal run` (result.nc, metrics.json, scenario.toml), `shoal compare` "
            "(compare.csv) or `shoal sweep` (results.parquet)."
        )],
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Where to write the page (default: FOLDER/report.html).")
    ] = None,
):
    """Write FOLDER/report.html: one self-contained page (a run: 3-D view that plays, figures, metrics, scenario;
    a comparison: metrics side by side, traces overlaid; a sweep: metrics against swept keys, distributions)."""
    with _guard():
        _import_heavy()
        from shoal.report import write_report

        path = write_report(folder, out)
        _say(f"wrote {path}")
