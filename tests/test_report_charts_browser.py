"""report.html of `shoal compare` and `shoal sweep` in Debian's headless chromium with the network blocked (the
browser of tests/test_report_browser.py): no console error, nothing fetched, every figure drawn with every trace
of the page's data, a screenshot not blank."""

from __future__ import annotations

import time

import numpy as np
import pytest
from test_report import invoke, payload_of
from test_report_browser import READY_S, _png, browser  # noqa: F401 - the fixture, and skips without chromium


def _open(driver, report):
    driver.get_log("browser")  # drop what an earlier page logged
    driver.get(report.as_uri())
    deadline = time.monotonic() + READY_S
    state = None
    while time.monotonic() < deadline:
        state = driver.execute_script("return document.body && document.body.dataset.ready")
        if state:
            break
        time.sleep(0.25)
    assert state == "1", driver.execute_script("return document.body.dataset.error")


@pytest.fixture(scope="module")
def compare_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    res = invoke("compare", "paper", "-c", "pd", "-c", "adaptive", "--duration", 8, "--out", out)
    assert res.exit_code == 0, res.output
    return out / "report.html"


def check_page(driver, report, ink_figures):
    _open(driver, report)
    assert [e for e in driver.get_log("browser") if e["level"] == "SEVERE"] == []
    assert driver.execute_script("return performance.getEntriesByType('resource').length") == 0
    payload = payload_of(report.read_text(encoding="utf-8"))
    assert payload["figures"]
    for fig in payload["figures"]:
        drawn = driver.execute_script(
            "var d = document.getElementById(arguments[0]);"
            "return d ? {traces: d.data.length, svg: d.querySelectorAll('.main-svg').length,"
            " points: d.querySelectorAll('path.js-line, path.point, g.point path, path.box').length} : null",
            fig["id"],
        )
        assert drawn is not None, fig["id"]
        assert drawn["traces"] == len(fig["data"]) and drawn["svg"] >= 1 and drawn["points"] >= 1, (fig["id"], drawn)
    for element in ink_figures:
        el = driver.find_element("id", element)
        driver.execute_script("arguments[0].scrollIntoView()", el)
        image = _png(el.screenshot_as_png)[..., :3]
        assert np.mean(np.any(image < 0.9, axis=-1)) > 0.01, element  # not (near) white
        assert len(np.unique(image.reshape(-1, 3), axis=0)) > 20, element  # more than a flat fill


def test_comparison_report_draws_in_a_browser(browser, compare_report):  # noqa: F811
    check_page(browser, compare_report, ["fig-metrics", "fig-traces", "fig-paths"])
    # one colour per run in the traces, as drawn
    colours = browser.execute_script(
        "return document.getElementById('fig-traces')._fullData.map(function (t) { return t.line.color; })"
    )
    assert len(set(colours)) == 2


def test_sweep_report_draws_in_a_browser(browser, tmp_path):  # noqa: F811
    import pyarrow.parquet as pq
    from test_report_sweep import synthetic_table

    folder = tmp_path / "sweep"
    folder.mkdir()
    pq.write_table(synthetic_table(), folder / "results.parquet")
    res = invoke("report", folder)
    assert res.exit_code == 0, res.output
    check_page(browser, folder / "report.html", ["fig-vs-0", "fig-vs-4", "fig-distributions"])
    # a box per grid value, drawn: 3 gains in each of the 2 metrics' panels
    boxes = browser.execute_script("return document.getElementById('fig-vs-0').querySelectorAll('path.box').length")
    assert boxes == 3 * 2
