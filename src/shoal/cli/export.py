"""``shoal export``: a finished run's result.nc as CSV, Parquet or MCAP."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from shoal.cli.common import _say, app
from shoal.cli.interrupts import _guard, _import_heavy


@app.command()
def export(
    folder: Annotated[Path, typer.Argument(help="The output folder of `shoal run` (its result.nc).")],
    format: Annotated[str, typer.Option("--format", "-f", help="csv, parquet (tidy long tables) or mcap.")] = "parquet",
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Where to write (default: FOLDER/result.FORMAT).")] = None,
):
    """Write FOLDER's run as a tidy long table (csv, parquet; units in the header or field metadata) or as MCAP
    (JSON-schema'd pose, state and controls per vehicle, stamped with the run's time)."""
    with _guard():
        _import_heavy()
        from shoal.export import export as write

        _say(f"wrote {write(folder, format, out)}")
