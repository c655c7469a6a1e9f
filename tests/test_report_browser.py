"""report.html in a real browser: Debian's headless chromium, driven by selenium through Debian's chromedriver,
with the network blocked. The reports of `paper` and of `bluerov2_helix` (both shortened) open with no console
error and no request for anything outside the file, draw the 3-D view and every figure, play when Play is
pressed, and are not blank.

Needs the Debian packages chromium and chromium-driver (`.ci/run` installs them); skipped without them.
"""

from __future__ import annotations

import io
import json
import re
import shutil
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from shoal.cli import app

CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")
selenium = pytest.importorskip("selenium", reason="needs selenium (pip install -e '.[test]')")
if CHROMIUM is None or CHROMEDRIVER is None:
    pytest.skip(
        "needs Debian's chromium and chromium-driver: apt-get install -y chromium chromium-driver",
        allow_module_level=True,
    )

from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402

runner = CliRunner()
#: Seconds a report may take to draw in this software-rendered (SwiftShader) headless browser on 2 cores.
READY_S = 120


@pytest.fixture(scope="module")
def browser():
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in (
        "--headless=new",
        "--no-sandbox",  # root in CI
        "--window-size=1300,1000",
        "--use-angle=swiftshader",  # WebGL without a GPU, for the 3-D view
        "--enable-unsafe-swiftshader",
        # no network: every host unresolvable, every proxied request refused
        "--host-resolver-rules=MAP * ~NOTFOUND",
        "--proxy-server=127.0.0.1:9",
        "--disable-background-networking",
    ):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.execute_cdp_cmd("Network.enable", {})
    driver.execute_cdp_cmd(
        "Network.emulateNetworkConditions", {"offline": True, "latency": 0, "downloadThroughput": 0, "uploadThroughput": 0}
    )
    driver.set_script_timeout(READY_S)
    yield driver
    driver.quit()


def _run(tmp_path_factory, scenario: str, duration: float):
    out = tmp_path_factory.mktemp(scenario)
    res = runner.invoke(app, ["run", scenario, "--out", str(out), "--duration", str(duration), "--no-progress",
                              "--no-figures"])  # fmt: skip
    assert res.exit_code == 0, res.output
    return out / "report.html"


@pytest.fixture(scope="module", params=[("paper", 60.0), ("bluerov2_helix", 6.0)], ids=["paper", "bluerov2_helix"])
def opened(request, tmp_path_factory, browser):
    """The report of a short run, opened and drawn: ``(driver, payload figures' ids and curve counts, page)``."""
    scenario, duration = request.param
    report = _run(tmp_path_factory, scenario, duration)
    page = report.read_text(encoding="utf-8")
    block = re.search(r'<script type="application/json" id="shoal-data">(.*?)</script>', page, re.S).group(1)
    payload = json.loads(block)
    browser.get_log("browser")  # drop what an earlier page logged
    browser.get(report.as_uri())
    deadline = time.monotonic() + READY_S
    state = None
    while time.monotonic() < deadline:
        state = browser.execute_script("return document.body && document.body.dataset.ready")
        if state:
            break
        time.sleep(0.25)
    assert state == "1", browser.execute_script("return document.body.dataset.error")
    return browser, payload, scenario


def _png(data: bytes) -> np.ndarray:
    from matplotlib.image import imread

    return imread(io.BytesIO(data), format="png")


def test_no_console_error_and_nothing_fetched(opened):
    driver, _, _ = opened
    severe = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert severe == []
    # the page asked for no other resource (scripts, styles, images, fonts): it works with the network off
    assert driver.execute_script("return performance.getEntriesByType('resource').length") == 0


def test_view_and_every_figure_are_drawn(opened):
    driver, payload, scenario = opened
    view = driver.execute_script(
        "var d = document.getElementById('view3d');"
        "return {traces: d.data.length, frames: d._transitionData._frames.length,"
        " canvas: d.querySelectorAll('canvas').length, names: d.data.map(function (t) { return t.name; })}"
    )
    assert view["frames"] == payload["view"]["frames"] and view["canvas"] >= 1
    assert view["names"] == ["reference paths", "trails", "formation edges (colour: d - d*, m)", "headings", "vehicles"]
    for fig in payload["figures"]:
        drawn = driver.execute_script(
            "var d = document.getElementById(arguments[0]);"
            "return d ? {traces: d.data.length, svg: d.querySelectorAll('.main-svg').length,"
            " lines: d.querySelectorAll('path.js-line').length} : null",
            fig["id"],
        )
        curves = sum(len(r["curves"]) for r in fig["rows"])
        assert drawn is not None, fig["id"]
        assert drawn["traces"] == curves and drawn["svg"] >= 1 and drawn["lines"] >= curves, fig["id"]
    rows = {f["id"]: len(f["rows"]) for f in payload["figures"]}
    dofs = 4 if scenario == "paper" else 6  # the paper's 4-DOF model; the BlueROV2 Heavy moves all six
    assert rows["fig-pose"] == rows["fig-velocities"] == rows["fig-forces"] == dofs


def test_hover_names_the_vehicle_and_its_state(opened):
    driver, payload, _ = opened
    text = driver.execute_script("return document.getElementById('view3d').data[4].hovertext[0]")
    first = payload["view"]["vehicles"][0]
    assert text.startswith(f"<b>{first}</b>  t = ") and "x = " in text and " m/s" in text


def test_play_changes_the_frame(opened):
    driver, _, _ = opened
    view = driver.find_element("id", "view3d")
    driver.execute_script("arguments[0].scrollIntoView()", view)
    before = view.screenshot_as_png
    play = [b for b in view.find_elements("css selector", ".updatemenu-button") if b.text == "Play"]
    assert len(play) == 1
    play[0].click()
    deadline = time.monotonic() + 60
    active = 0
    while time.monotonic() < deadline and active < 3:
        time.sleep(0.5)
        active = driver.execute_script("return document.getElementById('view3d')._fullLayout.sliders[0].active")
    assert active >= 3  # the slider moved on with the frames
    after = view.screenshot_as_png
    pause = [b for b in view.find_elements("css selector", ".updatemenu-button") if b.text == "Pause"]
    pause[0].click()
    a, b = _png(before), _png(after)
    assert a.shape == b.shape and np.mean(np.any(a != b, axis=-1)) > 1e-4  # the picture changed


def test_screenshot_is_not_blank(opened):
    driver, _, _ = opened
    for element in ("view3d", "fig-pose"):
        el = driver.find_element("id", element)
        driver.execute_script("arguments[0].scrollIntoView()", el)
        image = _png(el.screenshot_as_png)[..., :3]
        ink = np.mean(np.any(image < 0.9, axis=-1))  # share of pixels that are not (near) white
        assert ink > 0.01, element
        assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50, element  # more than a flat fill
