"""``shoal.compile``: a scenario's numbers by its own keys, replaced, solved, vmapped, as a Result."""

from __future__ import annotations

import numpy as np
import pytest

import jax
import jax.numpy as jnp

import shoal
from shoal import losses, metrics
from shoal.errors import ParameterError
from shoal.scenario import validate


def _scenario(name: str, duration: float, **simulation):
    doc = shoal.load_scenario(name).model_dump(mode="python", exclude_none=True)
    doc["simulation"].update(duration=duration, **simulation)
    return validate(doc, f"{name}, {duration} s")


@pytest.fixture(scope="module")
def paper():
    return shoal.compile(_scenario("paper", 5.0))


def test_params_read_by_the_scenarios_keys(paper):
    p = paper.params
    np.testing.assert_array_equal(np.asarray(p["controller.K_D"]), [10.0, 20.0, 50.0, 10.0])
    np.testing.assert_array_equal(np.asarray(p["model.mass"]), [99.0, 108.5, 126.5, 29.1])
    np.testing.assert_array_equal(np.asarray(p["vehicles.1.eta0"])[:3], [-1.5, 19.0, 11.0])
    assert float(p["path.omega"]) == 0.01
    q = p.replace({"controller.K_D": [20.0, 20.0, 50.0, 10.0], "path.radius": 25.0})
    np.testing.assert_array_equal(np.asarray(q["controller.K_D"]), [20.0, 20.0, 50.0, 10.0])
    np.testing.assert_array_equal(np.asarray(p["controller.K_D"]), [10.0, 20.0, 50.0, 10.0])  # p unchanged
    assert float(q["path.radius"]) == 25.0


@pytest.mark.slow
def test_solve_with_replaced_numbers_is_the_run_of_the_changed_scenario(paper):
    """A gain, the path's radius and the masses (which also set alpha_hat(0) = 0.5 alpha: an affine
    map) replaced in the compiled run give the trajectory of the scenario written with those values."""
    change = {"controller.K_D": [20.0, 25.0, 50.0, 12.0], "path.radius": 22.0, "model.mass": [95.0, 110.0, 120.0, 30.0]}
    q = paper.params
    for key, value in change.items():  # one key at a time: two keys that set one product are refused together
        q = q.replace({key: value})
    doc = paper.scenario.model_dump(mode="python", exclude_none=True)
    doc["controller"]["K_D"], doc["path"]["radius"], doc["model"]["mass"] = (
        change["controller.K_D"], change["path.radius"], change["model.mass"]
    )
    expected = shoal.run(validate(doc, "changed"))
    got = paper.result(q)
    np.testing.assert_allclose(got["eta"].values, expected["eta"].values, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["alpha_hat"].values, expected["alpha_hat"].values, rtol=1e-9, atol=1e-9)


@pytest.mark.slow
def test_result_and_losses_equal_shoal_run_and_its_metrics(paper):
    ds = shoal.run(paper.scenario)
    got = paper.result()
    np.testing.assert_array_equal(got["eta"].values, ds["eta"].values)
    m = metrics.compute(ds)
    got = {k: float(v) for k, v in paper.losses().items()}
    # every loss is the one shoal.losses computes from the Result (which tests/test_losses.py
    # checks against metrics.json, entry by entry) ...
    from_result = {k: float(v) for k, v in losses.compute(*losses.from_result(ds)).items()}
    assert set(got) == set(from_result)
    for name, value in from_result.items():
        assert got[name] == pytest.approx(value, rel=1e-9, nan_ok=True), name
    # ... and a few read against metrics.json here
    pairs = {
        "tracking_rms_m": m["tracking_error"]["rms_m"],
        "tracking_final_max_m": m["tracking_error"]["final_max_m"],
        "formation_edges_rms_m": m["formation_error_edges"]["rms_over_run_m"],
        "control_effort_total_N2s": m["control_effort_total_N2s"],
        "min_separation_m": m["min_separation_m"],
        "settling_time_s": m["settling_time_s"],
    }
    for name, value in pairs.items():
        assert got[name] == pytest.approx(value, rel=1e-9), name


@pytest.mark.slow
def test_vmap_over_a_gain_runs_each_value(paper):
    gains = jnp.asarray([[10.0, 20.0, 50.0, 10.0], [30.0, 20.0, 50.0, 10.0], [60.0, 20.0, 50.0, 10.0]])
    p = paper.params
    rms = jax.jit(jax.vmap(lambda k: paper.loss("tracking_rms_m", p.replace({"controller.K_D": k}))))(gains)
    one = float(paper.loss("tracking_rms_m", p.replace({"controller.K_D": gains[2]})))
    assert float(rms[2]) == pytest.approx(one, rel=1e-12)
    assert len(set(np.round(np.asarray(rms), 12).tolist())) == 3  # the gain matters


def test_keys_that_cannot_be_replaced_say_why(paper):
    p = paper.params
    with pytest.raises(ParameterError, match=r"controler\.K_D: not a key of scenario .*did you mean 'controller\.K_D'"):
        p.replace({"controler.K_D": [1.0, 2.0, 3.0, 4.0]})
    with pytest.raises(ParameterError, match=r"simulation\.duration changes the run's structure"):
        p.replace({"simulation.duration": 10.0})
    with pytest.raises(ParameterError, match=r"controller\.K_D: has shape \(3,\); it needs \(4,\)"):
        p.replace({"controller.K_D": [1.0, 2.0, 3.0]})
    with pytest.raises(ParameterError, match=r"vehicles\.0\.eta0: entries \[3, 4\] set the run's structure"):
        p.replace({"vehicles.0.eta0": [2.0, 11.5, 9.0, 0.1, 0.1, 1.2]})  # roll and pitch of a level vehicle
    with pytest.raises(ParameterError, match="both set numbers the build derives"):
        p.replace({"model.mass": [95.0, 110.0, 120.0, 30.0], "controller.initial_estimate_scale": 0.4})
    with pytest.raises(ParameterError, match="compile.. takes a Scenario"):
        shoal.compile(3.0)


@pytest.mark.slow
def test_the_readmes_example_runs_and_says_what_it_shows():
    """The README's shoal.compile example, run as written: its comments hold (K_D read back, a
    Dataset, a number per gain, a gradient per key with NaN only at a level vehicle's roll and pitch)."""
    from pathlib import Path

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
    start = readme.index("```python\nimport jax, jax.numpy as jnp, shoal\n\nsim = shoal.compile(")
    code = readme[start + len("```python\n") : readme.index("```\n", start + 10)]
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)  # noqa: S102  (the README's own example)
    np.testing.assert_array_equal(np.asarray(scope["p"]["controller.K_D"]), [10.0, 20.0, 50.0, 10.0])
    assert scope["ds"]["eta"].shape[1] == 3 and np.asarray(scope["rms"]).shape == (2,)
    assert float(scope["rms"][0]) != float(scope["rms"][1])
    grads = {k: np.asarray(v) for k, v in scope["grads"].items()}
    assert grads["controller.Lambda"].shape == (4,) and np.all(np.isfinite(grads["controller.Lambda"]))
    assert np.isnan(grads["vehicles.0.eta0"][3:5]).all() and np.isfinite(grads["vehicles.0.eta0"][[0, 1, 2, 5]]).all()
