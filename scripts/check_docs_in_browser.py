"""Open the built documentation in headless Chromium, as a reader would, and check it.

For every HTML page of the build (default ``docs/_build/html``), loaded from the
file system with the network switched off, the script waits for MathJax to finish
and then fails the page if

* its visible text still shows raw TeX (``\\(``, ``\\)``, ``\\[``, ``\\]``, ``\\begin``,
  or a ``\\command`` of the math the pages use, outside code blocks), or MathJax
  reported an error;
* it scrolls horizontally at 1280 px (the document is wider than the window);
* an image did not load (not complete, or zero natural width);
* it asked for anything over the network (every request is logged and blocked).

It prints one line per page with what it found and a summary, and exits 1 if any
page failed. ``--screenshots DIR`` also saves a full-page PNG of each page at
1280 px (and at 390 px, a phone's width, with ``--phone``), to look at them.

Chromium comes from the distribution (Debian: ``apt-get install chromium``), and
the script drives it with Playwright (``pip install -e ".[browser]"``), which needs
no browser download of its own: ``--chromium`` (default ``/usr/bin/chromium``) is
the executable. Run::

    python scripts/check_docs_in_browser.py
    python scripts/check_docs_in_browser.py --screenshots /tmp/shots --phone
    python scripts/check_docs_in_browser.py --pages index.html theory.html
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Chromium's switches for a quiet, offline, sandbox-free (containers) headless run.
CHROMIUM_ARGS = ["--headless=new", "--no-sandbox", "--disable-gpu",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--disable-dev-shm-usage"]

#: Evaluated in the page once loaded: what the checks need, in one round trip.
#: Visible text excludes code (pre, code, kbd, samp), the rendered math itself
#: (mjx-container, whose assistive MathML copy repeats the TeX's symbols) and
#: script/style; raw TeX is searched in what remains.
_INSPECT = r"""
async () => {
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) {
    try { await MathJax.startup.promise; } catch (e) {}
  }
  const skip = new Set(["PRE", "CODE", "KBD", "SAMP", "SCRIPT", "STYLE", "NOSCRIPT",
                        "MJX-CONTAINER", "TEXTAREA"]);
  const parts = [];
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT, {
    acceptNode(node) {
      for (let el = node.parentElement; el; el = el.parentElement) {
        if (skip.has(el.tagName)) return NodeFilter.FILTER_REJECT;
        if (el.tagName === "MJX-CONTAINER") return NodeFilter.FILTER_REJECT;
      }
      const el = node.parentElement;
      if (!el || !el.getClientRects().length) return NodeFilter.FILTER_REJECT;
      const style = getComputedStyle(el);
      if (style.visibility === "hidden" || style.display === "none")
        return NodeFilter.FILTER_REJECT;
      return NodeFilter.FILTER_ACCEPT;
    }
  });
  while (walker.nextNode()) parts.push(walker.currentNode.nodeValue);
  const images = Array.from(document.images).map(img => ({
    src: img.getAttribute("src"), ok: img.complete && img.naturalWidth > 0,
    alt: img.getAttribute("alt"), visible: img.getClientRects().length > 0}));
  const root = document.scrollingElement || document.documentElement;
  return {
    text: parts.join(" "),
    scrollWidth: root.scrollWidth,
    clientWidth: root.clientWidth,
    images: images,
    math: document.querySelectorAll("mjx-container").length,
    mathErrors: document.querySelectorAll("mjx-merror, [data-mjx-error]").length,
    hasMathJax: !!window.MathJax,
  };
}
"""

#: Raw TeX that should never be visible once MathJax has run.
TEX_MARKERS = ("\\(", "\\)", "\\[", "\\]", "\\begin", "\\frac", "\\Omega", "\\omega",
               "\\lambda", "\\rho", "\\varepsilon", "\\mathrm", "\\hat", "\\dot")


def pages_of(build: Path, selected: list[str] | None) -> list[Path]:
    """The HTML pages to check: every page of the build, or the selected ones."""
    if selected:
        return [build / p for p in selected]
    skip = {"genindex.html", "search.html", "py-modindex.html"}
    return sorted(p for p in build.rglob("*.html")
                  if p.name not in skip and "_static" not in p.parts
                  and "_sources" not in p.parts and "_images" not in p.parts)


def check_page(page, path: Path, width: int) -> tuple[list[str], dict]:
    """Problems found on one page at one window width, and what was measured."""
    problems: list[str] = []
    page.set_viewport_size({"width": width, "height": 900})
    page.goto(path.as_uri(), wait_until="load")
    info = page.evaluate(_INSPECT)
    text = info["text"]
    for marker in TEX_MARKERS:
        at = text.find(marker)
        if at >= 0:
            problems.append(f"raw TeX {marker!r} in visible text: "
                            f"...{' '.join(text[max(0, at - 40):at + 40].split())}...")
            break
    if info["mathErrors"]:
        problems.append(f"{info['mathErrors']} MathJax errors")
    if info["scrollWidth"] > info["clientWidth"] + 1:
        problems.append(f"horizontal scrollbar at {width} px: document "
                        f"{info['scrollWidth']} px wide in a {info['clientWidth']} px window")
    for img in info["images"]:
        if not img["ok"]:
            problems.append(f"image does not load: {img['src']}")
        elif not (img["alt"] or "").strip():
            problems.append(f"image without alt text: {img['src']}")
    return problems, info


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--build", type=Path, default=ROOT / "docs" / "_build" / "html")
    p.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    p.add_argument("--pages", nargs="+", help="pages relative to --build (default: all)")
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--phone", action="store_true",
                   help="also check at 390 px (no horizontal scrollbar there either)")
    p.add_argument("--screenshots", type=Path, help="save full-page PNGs here")
    args = p.parse_args(argv)
    if not (args.build / "index.html").is_file():
        print(f"no built docs in {args.build}: run sphinx-build first", file=sys.stderr)
        return 2
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("playwright is not installed: pip install -e '.[browser]'", file=sys.stderr)
        return 2
    pages = pages_of(args.build, args.pages)
    widths = [args.width] + ([390] if args.phone else [])
    if args.screenshots:
        args.screenshots.mkdir(parents=True, exist_ok=True)
    failed = 0
    requests: list[str] = []
    with tempfile.TemporaryDirectory(prefix="gyroctl-chromium-") as profile, \
            sync_playwright() as pw:
        browser = pw.chromium.launch_persistent_context(
            profile, executable_path=args.chromium, headless=True, args=CHROMIUM_ARGS,
            offline=True)
        page = browser.new_page()

        def block_network(route):
            requests.append(route.request.url)
            route.abort()

        page.route("http://**/*", block_network)
        page.route("https://**/*", block_network)
        console_errors: list[str] = []
        page.on("console", lambda m: console_errors.append(m.text)
                if m.type == "error" else None)
        for path in pages:
            rel = path.relative_to(args.build).as_posix()
            found: list[str] = []
            for width in widths:
                requests.clear()
                problems, info = check_page(page, path, width)
                found += [f"[{width} px] {q}" for q in problems]
                if requests:
                    found.append(f"[{width} px] network requests (blocked): "
                                 + ", ".join(sorted(set(requests))))
                if args.screenshots:
                    name = rel.replace("/", "__").removesuffix(".html") + f"-{width}.png"
                    page.screenshot(path=str(args.screenshots / name), full_page=True)
            summary = (f"{info['math']} formulas, {len(info['images'])} images, "
                       f"width {info['scrollWidth']}/{info['clientWidth']} px")
            if found:
                failed += 1
                print(f"FAIL {rel}: {summary}")
                for q in found:
                    print(f"     {q}")
            else:
                print(f"ok   {rel}: {summary}")
        browser.close()
    print(f"{len(pages)} pages checked at {', '.join(f'{w} px' for w in widths)}: "
          f"{failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
