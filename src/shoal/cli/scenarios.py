"""``shoal scenarios``."""

from __future__ import annotations

from shoal.cli.common import _say, app
from shoal.cli.interrupts import _guard


@app.command()
def scenarios():
    """List the built-in scenarios, one line each."""
    with _guard():
        from shoal.scenario import builtin_names, load

        for name in builtin_names():
            _say(f"{name}: {load(name).description}")
