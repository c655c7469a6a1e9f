"""Each component is built once per run: validation's plant and controller are the ones the run uses."""

from __future__ import annotations

import collections

from typer.testing import CliRunner

from shoal.cli import app
from shoal.control.base import CONTROLLERS
from shoal.scenario import schema
from shoal.vehicles.base import MODELS


def test_shoal_run_builds_the_model_and_the_controller_once(tmp_path, monkeypatch):
    """`shoal run paper --duration 1` validates the scenario twice (as loaded, then with the
    override) and builds its closed loop once: the model and the controller are each made once."""
    counts = collections.Counter()

    def counted(cls, label):
        original = cls.from_config.__func__

        def from_config(c, *args, **kwargs):
            counts[label] += 1
            return original(c, *args, **kwargs)

        monkeypatch.setattr(cls, "from_config", classmethod(from_config))

    counted(MODELS["subudhi_sahu_4dof"], "model")
    counted(CONTROLLERS["adaptive"], "controller")
    monkeypatch.setattr(schema, "_PARTS", type(schema._PARTS)())  # nothing built before
    args = ["run", "paper", "--duration", "1", "--out", str(tmp_path / "o"), "--no-figures", "--no-report"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert counts == {"model": 1, "controller": 1}
    # a different [controller] is built anew
    args = [*args[:5], str(tmp_path / "o2"), *args[6:], "--set", "controller.K_D=[20,20,50,10]"]
    assert CliRunner().invoke(app, args).exit_code == 0
    assert counts == {"model": 2, "controller": 2}
