"""``granex explore`` in a real browser: Debian's headless Chromium driven by Selenium.

The app runs as a user starts it (``granex explore --no-browser --port N``, a subprocess on a
free port, killed at the end). Checked: the model view renders; typing an amplitude shows the
tau_x ExtremeEventModel gives for it; the shipped example record shows the tau_x of
``granex analyze``; a bad file shows one error line; the page loads nothing from outside
127.0.0.1 and logs no console error. Selenium is given Debian's chromedriver
(/usr/bin/chromedriver, package chromium-driver) and chromium, so selenium-manager never
downloads a driver; the test skips, with the reason, where either is missing.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from granex import model
from granex.explore.record_view import example_path
from granex.workflows.analyze import analyze_file

pytestmark = pytest.mark.slow

CHROMIUM, DRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")
webdriver = pytest.importorskip("selenium.webdriver")
if not (CHROMIUM.exists() and DRIVER.exists()):
    pytest.skip("Debian's chromium and chromium-driver are not installed (apt-get install "
                "chromium chromium-driver); the explore browser test needs them",
                allow_module_level=True)
pytest.importorskip("bokeh")

from selenium.webdriver.chrome.options import Options  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.keys import Keys  # noqa: E402

# find an element by CSS selector through bokeh's nested shadow roots
_FIND = """
function find(root, sel) {
  var hit = root.querySelector(sel);
  if (hit) { return hit; }
  var all = root.querySelectorAll('*');
  for (var i = 0; i < all.length; i++) {
    if (all[i].shadowRoot) { var h = find(all[i].shadowRoot, sel); if (h) { return h; } }
  }
  return null;
}
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def app():
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "granex.cli", "explore", "--no-browser",
                             "--port", str(port)], stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        line = proc.stderr.readline()
        assert f"127.0.0.1:{port}" in line, line + (proc.stderr.read() if proc.poll() else "")
        yield f"http://127.0.0.1:{port}/"
    finally:
        proc.terminate()
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture(scope="module")
def driver(app):
    opts = Options()
    opts.binary_location = str(CHROMIUM)
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,1200",
                "--disable-background-networking", "--disable-component-update"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service(str(DRIVER)), options=opts)
    try:
        d.get(app)
        yield d
    finally:
        d.quit()


def _js(d, body: str, *args):
    return d.execute_script(_FIND + body, *args)


def _wait(fn, timeout: float = 60.0, what: str = ""):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = fn()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


def _number(d, div: str, key: str) -> str | None:
    return _js(d, "var h = find(document, arguments[0]); if (!h || !h.shadowRoot) return null;"
                  "var c = h.shadowRoot.querySelector('[data-key=\"' + arguments[1] + '\"]');"
                  "return c ? c.dataset.value : null;", f".{div}", key)


def _input(d, cls: str, tag: str = "input"):
    return _js(d, "return find(document, arguments[0]).shadowRoot.querySelector(arguments[1]);",
               f".{cls}", tag)


def _status(d, cls: str) -> tuple[str, str]:
    return tuple(_js(d, "var h = find(document, arguments[0]);"
                        "var s = h.shadowRoot.querySelector('.granex-status');"
                        "return [s.dataset.kind, s.textContent];", f".{cls}"))


def test_the_model_view_renders_and_follows_the_amplitude(driver):
    _wait(lambda: _number(driver, "granex-model-numbers", "tau_x_exact"), what="the numbers")
    canvases = _js(driver, "var n = 0; (function walk(r) { r.querySelectorAll('*').forEach("
                           "function (e) { if (e.tagName === 'CANVAS') n++;"
                           " if (e.shadowRoot) walk(e.shadowRoot); }); })(document); return n;")
    assert canvases >= 4
    box = _input(driver, "granex-a_s")
    box.clear()
    box.send_keys("1000", Keys.ENTER)
    expected = model.paper_material().tau(1e-6, 113.0)  # 1000 nm, the default 113 Hz
    shown = _wait(lambda: (v := _number(driver, "granex-model-numbers", "tau_x_exact"))
                  and float(v) == expected and v, what="tau_x at 1000 nm")
    assert float(shown) == expected
    assert _status(driver, "granex-status")[0] == "info"


def test_the_example_record_shows_granex_analyzes_tau(driver, tmp_path):
    _js(driver, "var tabs = []; (function walk(r) { r.querySelectorAll('.bk-tab').forEach("
                "function (e) { tabs.push(e); }); r.querySelectorAll('*').forEach(function (e) {"
                " if (e.shadowRoot) walk(e.shadowRoot); }); })(document);"
                "tabs.filter(function (t) { return t.textContent.trim() === 'record'; })[0]"
                ".click();")
    _input(driver, "granex-example", "button").click()
    shown = _wait(lambda: _number(driver, "granex-record-numbers", "tau_x"), what="tau_x")
    record = analyze_file(example_path(), out=tmp_path / "a").record
    assert float(shown) == record["tau_x"]
    assert json.loads((tmp_path / "a" / "analysis.json").read_text())["tau_x"] == float(shown)


def test_a_bad_file_shows_one_error_line(driver, tmp_path):
    bad = tmp_path / "broken.csv"
    bad.write_text("time,theta\n0,1\nfoo,bar\n")
    _input(driver, "granex-file").send_keys(str(bad))
    kind, text = _wait(lambda: (s := _status(driver, "granex-record-status"))[0] == "error"
                       and s, what="the error line")
    assert text.startswith("error: ") and "broken.csv" in text and "line 3" in text
    assert "\n" not in text and "Traceback" not in text and "granex-explore-" not in text


def test_nothing_from_outside_and_no_console_error(driver, app):
    urls = driver.execute_script(
        "return performance.getEntriesByType('resource').map(function (e) { return e.name; });")
    assert urls and all(u.startswith(app) or u.startswith(app.replace("127.0.0.1", "localhost"))
                        for u in urls), urls
    errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors
