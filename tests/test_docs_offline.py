"""The built documentation is self-contained: no page loads an asset over the network.

Scans a built HTML site for scripts, stylesheets, fonts and images referenced by an
``http(s)://`` (or protocol-relative ``//``) address: in the pages' ``<script src>``,
``<link href>`` (stylesheets, fonts, preloads), ``<img src>``, inline ``@import`` and
``url(...)``, and in the site's own CSS files. Links to other sites (``<a href>``)
are fine: they are followed only when the reader clicks.

The site is the one in ``$GYROCTL_DOCS_BUILD`` (CI sets it after ``sphinx-build``;
the test then fails if the site is missing) or ``docs/_build/html``; without
either the test is skipped, since building the docs is not part of the suite.
"""

from __future__ import annotations

import os
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
REMOTE = re.compile(r"^\s*(https?:)?//", re.IGNORECASE)
CSS_URL = re.compile(r"""(?:@import\s+(?:url\()?|url\()\s*['"]?([^'")\s]+)""", re.IGNORECASE)


def _site() -> Path:
    configured = os.environ.get("GYROCTL_DOCS_BUILD")
    if configured:
        site = Path(configured)
        assert (site / "index.html").is_file(), f"no built docs in {site}"
        return site
    site = ROOT / "docs" / "_build" / "html"
    if not (site / "index.html").is_file():
        pytest.skip("docs not built (sphinx-build -b html docs docs/_build/html)")
    return site


class _Assets(HTMLParser):
    """Every asset address of one page, as (what, address)."""

    def __init__(self):
        super().__init__()
        self.assets: list[tuple[str, str]] = []
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "script" and a.get("src"):
            self.assets.append(("script", a["src"]))
        elif tag == "link" and a.get("href") and (a.get("rel") or "").lower() != "canonical":
            rel = (a.get("rel") or "").lower()
            if any(r in rel for r in ("stylesheet", "preload", "icon", "font", "modulepreload")):
                self.assets.append((f"link rel={rel}", a["href"]))
        elif tag in ("img", "source", "iframe", "embed") and a.get("src"):
            self.assets.append((tag, a["src"]))
        elif tag == "style":
            self._in_style = True
        for key in ("style",):
            if a.get(key):
                self.assets += [("inline style url", u) for u in CSS_URL.findall(a[key])]

    def handle_endtag(self, tag):
        if tag == "style":
            self._in_style = False

    def handle_data(self, data):
        if self._in_style:
            self.assets += [("style url", u) for u in CSS_URL.findall(data)]


def remote_assets_of_page(html: str) -> list[tuple[str, str]]:
    parser = _Assets()
    parser.feed(html)
    return [(what, url) for what, url in parser.assets if REMOTE.match(url)]


def remote_urls_of_css(css: str) -> list[str]:
    return [u for u in CSS_URL.findall(css) if REMOTE.match(u)]


def test_the_scanner_finds_remote_assets():
    page = ('<html><head><script src="https://cdn.example/mathjax.js"></script>'
            '<link rel="stylesheet" href="//fonts.example/css">'
            '<link rel="preload" as="font" href="_static/x.woff2">'
            '<style>@import url("https://fonts.example/f.css");</style></head>'
            '<body><a href="https://doi.org/10.1/x">paper</a>'
            '<img src="_images/a.png"></body></html>')
    found = remote_assets_of_page(page)
    assert ("script", "https://cdn.example/mathjax.js") in found
    assert ("link rel=stylesheet", "//fonts.example/css") in found
    assert ("style url", "https://fonts.example/f.css") in found
    assert len(found) == 3  # the link to the paper and the local assets are fine
    assert remote_urls_of_css("@font-face{src:url(https://x/y.woff2)} a{b:url(i.png)}") == \
        ["https://x/y.woff2"]


def test_no_built_page_loads_a_remote_script_stylesheet_or_font():
    site = _site()
    pages = sorted(site.rglob("*.html"))
    assert len(pages) > 20
    problems = []
    for page in pages:
        for what, url in remote_assets_of_page(page.read_text(encoding="utf-8")):
            problems.append(f"{page.relative_to(site)}: {what} {url}")
    for css in sorted(site.rglob("*.css")):
        for url in remote_urls_of_css(css.read_text(encoding="utf-8", errors="replace")):
            problems.append(f"{css.relative_to(site)}: url {url}")
    assert problems == []


def test_math_is_rendered_by_the_local_mathjax():
    site = _site()
    theory = (site / "theory.html").read_text(encoding="utf-8")
    scripts = [url for what, url in _page_assets(theory) if what == "script"]
    mathjax = [u for u in scripts if "mathjax" in u.lower()]
    assert mathjax and all(not REMOTE.match(u) for u in mathjax)
    local = (site / "theory.html").parent / mathjax[0].split("?")[0]
    assert local.is_file()


def _page_assets(html: str) -> list[tuple[str, str]]:
    parser = _Assets()
    parser.feed(html)
    return parser.assets
