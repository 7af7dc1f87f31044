"""report.html in a real browser: headless Chromium at 800 and 1400 px.

For each page (``granex reproduce --quick``, ``granex analyze`` and ``granex fit`` of the shipped
examples) a small script is added to a copy of the page; Chromium loads it from disk with
networking off, the script measures the laid-out page after its ``load`` event and writes the
measurements into the DOM, and ``--dump-dom`` hands them back. No driver, no network.

Checked: the page is not wider than the window (no horizontal overflow: wide tables scroll
inside their own container), every image has loaded (a decoded, non-empty bitmap), and every
table-of-contents link points at an element of the page. Skipped, with the reason, where
Debian's ``chromium`` is not installed.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
if CHROMIUM is None and Path("/usr/bin/chromium").exists():
    CHROMIUM = "/usr/bin/chromium"

needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium not found (Debian: apt-get install chromium); "
                             "the report's browser test needs it")

WIDTHS = (800, 1400)

_PROBE = """
<script>
window.addEventListener("load", function () {
  var doc = document.documentElement, vw = window.innerWidth, wide = [];
  document.querySelectorAll("body *").forEach(function (el) {
    if (el.closest(".scroll") && !el.classList.contains("scroll")) { return; }
    var r = el.getBoundingClientRect();
    if (r.right > vw + 0.5) { wide.push(el.tagName + (el.id ? "#" + el.id : "")); }
  });
  var images = Array.prototype.map.call(document.images, function (img) {
    return {alt: img.alt, complete: img.complete, width: img.naturalWidth,
            shown: img.getBoundingClientRect().width};
  });
  var links = Array.prototype.map.call(document.querySelectorAll("nav.toc a"), function (a) {
    var id = decodeURIComponent(a.getAttribute("href").slice(1));
    return {href: a.getAttribute("href"), found: document.getElementById(id) !== null};
  });
  var out = document.createElement("pre");
  out.id = "granex-probe";
  out.textContent = JSON.stringify({viewport: vw, scroll_width: doc.scrollWidth,
                                    height: doc.scrollHeight, wide: wide.slice(0, 20),
                                    images: images, links: links});
  document.body.appendChild(out);
});
</script>
"""


def _measure(html: Path, width: int, tmp_path: Path) -> dict:
    probe = tmp_path / f"{html.parent.name}-{width}.html"
    probe.write_text(html.read_text(encoding="utf-8").replace("</body>", _PROBE + "</body>"),
                     encoding="utf-8")
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--hide-scrollbars", f"--user-data-dir={tmp_path / 'profile'}",
           f"--window-size={width},1000", "--virtual-time-budget=10000", "--dump-dom",
           probe.as_uri()]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    m = re.search(r'<pre id="granex-probe">(.*?)</pre>', res.stdout, re.S)
    assert m, f"no measurement from chromium (rc {res.returncode}): {res.stderr[-2000:]}"
    import html as html_mod

    return json.loads(html_mod.unescape(m.group(1)))


def _check(page: Path, tmp_path: Path, n_images: int, n_links: int) -> list[dict]:
    out = []
    for width in WIDTHS:
        r = _measure(page, width, tmp_path)
        assert r["viewport"] == width, r["viewport"]
        # no horizontal overflow: nothing outside a scrolling container pokes out
        assert r["scroll_width"] <= width, (width, r["scroll_width"], r["wide"])
        assert r["wide"] == [], (width, r["wide"])
        # every image decoded and shown, none wider than the window
        assert len(r["images"]) == n_images
        for img in r["images"]:
            assert img["complete"] and img["width"] > 0, img
            assert 0 < img["shown"] <= width, img
        # every table-of-contents entry resolves to an element of the page
        assert len(r["links"]) == n_links
        assert all(link["found"] for link in r["links"]), r["links"]
        out.append(r)
    return out


@needs_chromium
def test_reproduce_report_in_chromium(quick_results, tmp_path):
    from granex.workflows.reproduce import FIGURES

    out, summary, _ = quick_results
    r800, r1400 = _check(out / "report.html", tmp_path, n_images=len(FIGURES), n_links=8)
    # the page is reasonably short: the bulky tables are folded away and the figures stand
    # two abreast on a wide window. Measured with the eleven figures in Debian's chromium 156
    # (its fonts, the set .ci/run installs): 12037 px at 800 px, 10093 px at 1400 px (the same
    # page one warning shorter, at 1cb7a2a: 11946 and 10025); another font set gave ~10600 and
    # ~8400, the page of nine figures ~9800 and ~9500. The bound keeps that first margin (13 %)
    assert r800["height"] < 13600 and r1400["height"] < 0.85 * r800["height"], (
        r800["height"], r1400["height"])


@needs_chromium
def test_analyze_and_fit_reports_in_chromium(example_outputs, tmp_path):
    ana, fit_dir = example_outputs
    _check(ana / "report.html", tmp_path, n_images=3, n_links=2)  # series, spectrum, S(tau)
    # laws, by frequency, collapse (two figures)
    _check(fit_dir / "report.html", tmp_path, n_images=4, n_links=3)
