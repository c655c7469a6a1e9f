"""``shoal new``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from shoal.cli.common import _say, app
from shoal.cli.interrupts import _guard
from shoal.cli.output import slug
from shoal.errors import OutputError, one_line


@app.command()
def new(
    name: Annotated[
        str, typer.Argument(help="Scenario name; writes NAME.toml (or --out FILE). A NAME ending in .toml is the file.")
    ],
    out: Annotated[Path | None, typer.Option("--out", "-o", help="File to write (default: NAME.toml).")] = None,
    force: Annotated[bool, typer.Option(help="Overwrite an existing file.")] = False,
):
    """Write a commented scenario template that documents every key, with units."""
    with _guard():
        from shoal.scenario.template import template_toml
        from shoal.sim.result import write_atomic

        if not name.isprintable() or not name.strip():
            raise OutputError(
                f"scenario name {one_line(repr(name), limit=80)}: use letters, digits, spaces and punctuation"
            )
        if name.lower().endswith(".toml") and Path(name).stem.strip():
            # `shoal new survey.toml`: the file to write (never survey.toml.toml), named after its stem
            default, name = Path(name), Path(name).stem
        else:
            default = Path(f"{slug(name)}.toml")
        path = out if out is not None else default
        if path.exists() and not force:
            raise OutputError(f"{path} already exists; choose another name or pass --force")
        text = template_toml(name)
        try:
            write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
        except OSError as exc:
            raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
        _say(f"wrote {path}: edit it, then `shoal validate {path}` and `shoal run {path} --out runs/{slug(name)}`")
