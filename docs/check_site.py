"""Check the built documentation site in headless Chromium.

    python docs/check_site.py docs/_build/html [--screenshots DIR]

For every HTML page of the site (the API's highlighted sources included): it renders (a title,
a body with text, no error in the browser's console, which also reports a stylesheet, script
or image that failed to load), every internal link points to an existing page and, with a
``#fragment``, to an element of that page with that id, every image has loaded
(``naturalWidth > 0``), nothing refers to an http(s) asset (the site is built and read
offline), and nothing overflows a window 800 px wide
(``document.documentElement.scrollWidth <= 800``). Exit status 1 with one line per failure.

Uses Debian's ``chromium`` and ``chromium-driver`` (``/usr/bin/chromium``,
``/usr/bin/chromedriver``, overridable with ``--chromium`` and ``--chromedriver``) through
selenium (the ``docs`` extra); the driver's path is given, so selenium-manager never
downloads anything. ``--screenshots DIR`` also saves every page at 1400 and 800 px.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path
from urllib.parse import unquote, urlsplit

NARROW, WIDE, HEIGHT = 800, 1400, 1000
_ID = re.compile(r"""\bid=["']([^"']+)["']""")

_PAGE_STATE = """
const out = {title: document.title, text: (document.body && document.body.innerText || '').length,
             links: [], images: [], remote: []};
for (const a of document.querySelectorAll('a[href]')) out.links.push(a.href);
for (const img of document.querySelectorAll('img')) {
  out.images.push({src: img.currentSrc || img.src, ok: img.complete && img.naturalWidth > 0});
}
const assets = 'script[src], link[rel~="stylesheet"][href], link[rel~="preload"][href], '
               + 'img[src], source[src], iframe[src]';
for (const el of document.querySelectorAll(assets)) {
  const url = el.src || el.href;
  if (/^https?:/.test(url)) out.remote.push(url);
}
return out;
"""

# Elements reaching past the window's right edge, visible, and not inside a box that scrolls
# horizontally within the window (a wide table or code block that scrolls is fine; one that
# is cut off by a container's overflow: hidden is not, nor one that makes the theme's whole
# article container scroll sideways).
_CLIPPED = """
const limit = arguments[0] + 1, out = [];
const page = document.querySelector('.bd-article-container');
for (const el of document.querySelectorAll('body *')) {
  const r = el.getBoundingClientRect();
  if (r.right <= limit || r.width === 0 || r.height === 0) continue;
  const style = getComputedStyle(el);
  if (style.visibility === 'hidden' || style.position === 'fixed') continue;
  let held = false;
  for (let a = el.parentElement; a && a !== document.body; a = a.parentElement) {
    const ox = getComputedStyle(a).overflowX;
    if ((ox === 'auto' || ox === 'scroll') && a.getBoundingClientRect().right <= limit
        && !(page && a.contains(page))) {
      held = true; break;
    }
    if (getComputedStyle(a).display === 'none') { held = true; break; }
  }
  if (!held) out.push(el.tagName.toLowerCase() + (el.id ? '#' + el.id : '')
                      + (el.className && typeof el.className === 'string'
                         ? '.' + el.className.trim().split(/\\s+/).join('.') : ''));
  if (out.length >= 5) break;
}
return out;
"""


def _driver(chromium: str, chromedriver: str):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--disable-background-networking", "--hide-scrollbars",
                 f"--window-size={WIDE},{HEIGHT}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(chromedriver), options=options)


def _viewport(driver, width: int) -> None:
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                           {"width": width, "height": HEIGHT, "deviceScaleFactor": 1,
                            "mobile": False})


def _load(driver, url: str) -> None:
    driver.get(url)
    # images may be lazy: load them all, then wait (at most 10 s) until each is settled
    driver.execute_script("for (const i of document.images) i.loading = 'eager';")
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and not driver.execute_script(
            "return document.readyState === 'complete' && "
            "Array.from(document.images).every(i => i.complete);"):
        time.sleep(0.05)


def _screenshot(driver, width: int, path: Path) -> None:
    """The whole page (at most 8000 px tall) at ``width``."""
    height = min(driver.execute_script("return document.documentElement.scrollHeight;"), 8000)
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                           {"width": width, "height": height, "deviceScaleFactor": 1,
                            "mobile": False})
    driver.save_screenshot(str(path))
    _viewport(driver, width)


def _ids(path: Path, cache: dict[Path, set[str]]) -> set[str]:
    if path not in cache:
        cache[path] = set(_ID.findall(path.read_text(encoding="utf-8", errors="replace")))
    return cache[path]


def check_page(driver, page: Path, root: Path, ids: dict[Path, set[str]],
               shots: Path | None) -> list[str]:
    """The failures of one page (empty when it passes)."""
    name = page.relative_to(root).as_posix()
    problems = []
    _viewport(driver, WIDE)
    _load(driver, page.as_uri())
    state = driver.execute_script(_PAGE_STATE)
    if not state["title"].strip() or state["text"] < 20:
        problems.append(f"{name}: does not render (title {state['title']!r}, "
                        f"{state['text']} characters of text)")
    for entry in driver.get_log("browser"):
        if entry.get("level") == "SEVERE":
            problems.append(f"{name}: browser console: {entry.get('message')}")
    for url in sorted(set(state["remote"])):
        problems.append(f"{name}: refers to a remote asset {url}")
    for img in state["images"]:
        if not img["ok"]:
            problems.append(f"{name}: image does not load: {img['src']}")
    for href in sorted(set(state["links"])):
        parts = urlsplit(href)
        if parts.scheme != "file":
            continue
        target = Path(unquote(parts.path))
        if target.is_dir():
            target = target / "index.html"
        if not target.exists():
            problems.append(f"{name}: broken link to {href}")
        elif parts.fragment and target.suffix == ".html" and \
                unquote(parts.fragment) not in _ids(target, ids):
            problems.append(f"{name}: link to a missing anchor {href}")
    if shots is not None:
        _screenshot(driver, WIDE, shots / f"{name.replace('/', '__')}-{WIDE}.png")
    _viewport(driver, NARROW)
    time.sleep(0.1)
    width = driver.execute_script("return document.documentElement.scrollWidth;")
    clipped = driver.execute_script(_CLIPPED, NARROW)
    if width > NARROW or clipped:
        problems.append(f"{name}: overflows {NARROW} px (scrollWidth {width}; content beyond "
                        f"the window that no scrolling box holds: {clipped[:3]})")
    if shots is not None:
        _screenshot(driver, NARROW, shots / f"{name.replace('/', '__')}-{NARROW}.png")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("site", type=Path, help="the built site (docs/_build/html)")
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    parser.add_argument("--chromedriver", default="/usr/bin/chromedriver")
    parser.add_argument("--screenshots", type=Path, help="save every page at 1400 and 800 px")
    args = parser.parse_args(argv)
    root = args.site.resolve()
    pages = sorted(p for p in root.rglob("*.html")
                   if not p.relative_to(root).parts[0].startswith(("_static", "_images")))
    if not pages:
        print(f"check_site: no HTML page under {root} (build the site first)", file=sys.stderr)
        return 1
    for tool in (args.chromium, args.chromedriver):
        if not Path(tool).exists():
            print(f"check_site: {tool} not found (Debian: apt-get install chromium "
                  f"chromium-driver)", file=sys.stderr)
            return 1
    if args.screenshots:
        args.screenshots.mkdir(parents=True, exist_ok=True)
    driver = _driver(args.chromium, args.chromedriver)
    problems: list[str] = []
    ids: dict[Path, set[str]] = {}
    try:
        for page in pages:
            problems += check_page(driver, page, root, ids, args.screenshots)
    finally:
        driver.quit()
    for line in problems:
        print(f"check_site: {line}")
    print(f"check_site: {len(pages)} pages, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
