"""``shoal validate``."""

from __future__ import annotations

from typing import Annotated

import typer

from shoal.cli.common import _say, app
from shoal.cli.interrupts import _checkpoint, _guard, _import_heavy
from shoal.cli.overrides import _load
from shoal.errors import one_line


@app.command()
def validate(scenario: Annotated[str, typer.Argument(help="A scenario file (.toml) or built-in name.")]):
    """Check a scenario without running it."""
    with _guard():
        _import_heavy()
        from shoal.scenario import build

        sc = _load(scenario, None, None)
        build(sc)
        _checkpoint()
        _say(
            f"{one_line(scenario, limit=200)}: valid ({sc.n_vehicles} vehicle{'s' if sc.n_vehicles != 1 else ''}, "
            f"{sc.formation.strategy}, "
            f"{sc.path.type}, {sc.simulation.duration:g} s, {sc.simulation.solver})"
        )
