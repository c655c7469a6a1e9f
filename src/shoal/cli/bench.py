"""``shoal bench``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from shoal.cli.common import _say, app
from shoal.cli.interrupts import _guard, _import_heavy
from shoal.errors import did_you_mean


@app.command()
def bench(
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for bench.json and bench.md.")] = Path("runs/bench"),
    quick: Annotated[bool, typer.Option(help="Smaller sizes (a minute or two instead of many).")] = False,
    repeats: Annotated[int, typer.Option(min=1, help="Runs per figure (medians, with min and max).")] = 5,
    only: Annotated[
        list[str] | None,
        typer.Option("--only", help="Run only these sections (repeatable): paper, fleet, memory, montecarlo, cli."),
    ] = None,
):
    """Time Shoal against hand-written loops of the same closed loop (numba, numpy); write JSON and Markdown."""
    with _guard():
        from shoal.bench import suite
        from shoal.errors import ParameterError

        sections = tuple(only) if only else suite.SECTIONS
        for name in sections:
            if name not in suite.SECTIONS:
                raise ParameterError(
                    f"--only: unknown section '{name}'{did_you_mean(name, suite.SECTIONS)}; "
                    f"known: {', '.join(suite.SECTIONS)}"
                )
        try:
            import numba  # noqa: F401
        except ImportError:
            raise ParameterError(
                "shoal bench needs numba for its hand-compiled yardstick: pip install 'shoal[bench]'"
            ) from None
        _import_heavy()
        result = suite.run(sections, quick=quick, repeats=repeats, progress=lambda line: _say(line))
        for path in suite.write(result, out):
            _say(f"wrote {path}")
