"""The built documentation site, opened in headless Chromium as a reader would, offline.

The site is built by ``.ci/run`` before the tests (``python -m sphinx -b html -n -W --keep-going
docs docs/_build/html``); without a build these tests skip, saying how to build it.
"""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

import pytest

import brachiation as br

SITE = Path(__file__).resolve().parents[1] / "docs" / "_build" / "html"
BUILD = "python -m sphinx -b html -n -W --keep-going docs docs/_build/html (.ci/run does it)"
PAGES = ["index.html", "auto_gallery/plot_tracking.html"]

pytestmark = pytest.mark.skipif(
    not (SITE / "index.html").is_file(), reason=f"the docs are not built: {BUILD}"
)


def _checker():
    spec = importlib.util.spec_from_file_location("check_links", SITE.parents[1] / "check_links.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _load(drv, page: Path) -> None:
    drv.get_log("browser")  # drop what earlier pages logged
    drv.get(page.as_uri())
    for _ in range(200):
        if drv.execute_script("return document.readyState") == "complete":
            break
        time.sleep(0.05)
    # Every image loads now, lazy or not, and decodes (a broken one rejects).
    drv.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "const imgs = Array.from(document.images);"
        "imgs.forEach(i => { i.loading = 'eager'; });"
        "Promise.allSettled(imgs.map(i => i.decode())).then(() => done(null));"
    )


@pytest.mark.parametrize("name", PAGES)
def test_page_opens_offline_with_its_images(browser, name):
    page = SITE / name
    assert page.is_file(), f"{name} missing from the built site"
    _load(browser, page)
    severe = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert severe == [], severe
    images = browser.execute_script(
        "return Array.from(document.images).map(i => [i.currentSrc || i.src, i.naturalWidth])"
    )
    assert len(images) >= (3 if "gallery" in name else 1), images
    broken = [src for src, width in images if width == 0]
    assert broken == [], broken
    # Chromium records no timing entry for file:// loads, so any entry is a remote request.
    fetched = browser.execute_script(
        "return performance.getEntriesByType('resource').map(e => e.name)"
    )
    assert fetched == []
    # And what the page asks for (scripts, stylesheets, icons, images) are local files.
    urls = browser.execute_script(
        "return [...document.querySelectorAll('script[src], link[href], img')]"
        ".map(e => e.src || e.href)"
    )
    assert len(urls) > 3, urls  # furo's stylesheets and scripts at least
    remote = [u for u in urls if not u.startswith("file://")]
    assert remote == [], remote


def test_gallery_page_shows_what_the_script_printed(browser):
    _load(browser, SITE / "auto_gallery" / "plot_tracking.html")
    text = browser.find_element("tag name", "body").text
    assert "final tip error" in text and "knots" in text
    assert br.__version__ in browser.title


def test_every_internal_link_and_anchor_resolves():
    assert _checker().check(SITE) == []


def test_link_checker_finds_broken_and_remote_links(tmp_path):
    (tmp_path / "a.html").write_text(
        '<a href="b.html#here">ok</a><a href="b.html#gone">bad anchor</a>'
        '<a href="missing.html">bad file</a><a href="https://example.org">allowed</a>'
        '<script src="https://cdn.example.org/x.js"></script>'
    )
    (tmp_path / "b.html").write_text('<h1 id="here">b</h1>')
    problems = _checker().check(tmp_path)
    assert len(problems) == 3, problems
    assert any("'gone'" in p for p in problems)
    assert any("missing.html" in p for p in problems)
    assert any("remote resource https://cdn.example.org/x.js" in p for p in problems)


def test_api_page_lists_every_public_name():
    html = (SITE / "api.html").read_text("utf-8")
    missing = [n for n in br.__all__ if f'id="brachiation.{n}"' not in html]
    assert missing == []
