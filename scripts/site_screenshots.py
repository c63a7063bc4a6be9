"""Screenshots of the documentation site's home and env pages in a headless browser, with what rendered.

    python scripts/site_screenshots.py                # builds the site, writes docs/figures/site_*.png
    python scripts/site_screenshots.py --site DIR     # a site built already

The browser is Chromium driven by playwright (``pip install playwright``): ``$ARMSWING_BROWSER`` names its
executable, else playwright's own download (``playwright install chromium``) is used. Where neither can be
had (playwright's download host is unreachable from some machines), ``.ci/run`` fetches a self-contained
Chromium from npm (``@sparticuz/chromium``) and sets ``ARMSWING_BROWSER``. tests/test_docs.py checks the
pages through :func:`screenshots`: the title, the navigation, a table, and a picture that is not blank.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: The pages shot: name -> path in the built site.
PAGES = {"home": "index.html", "env": "env/index.html"}
#: The browser window, CSS pixels.
VIEWPORT = {"width": 1280, "height": 900}
#: Chromium's flags for a container without a display, a GPU, a setuid sandbox or a zygote's namespaces.
HEADLESS_ARGS = ("--no-sandbox", "--no-zygote", "--single-process", "--use-angle=swiftshader", "--in-process-gpu")


@dataclasses.dataclass(frozen=True)
class Shot:
    """One page as the browser rendered it: its title, its navigation's links, its tables, the PNG."""

    title: str
    nav_links: int
    tables: int
    path: pathlib.Path


def browser_path() -> str | None:
    """The Chromium to drive: ``$ARMSWING_BROWSER``, else playwright's own if it is installed, else None."""
    given = os.environ.get("ARMSWING_BROWSER")
    if given:
        if not pathlib.Path(given).is_file():
            raise FileNotFoundError(f"ARMSWING_BROWSER: expected a Chromium executable, got {given!r} (no such file)")
        return given
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        own = p.chromium.executable_path
    return own if pathlib.Path(own).is_file() else None


def screenshots(site: pathlib.Path, out: pathlib.Path, browser: str) -> dict[str, Shot]:
    """Render each page of :data:`PAGES` of the built ``site`` in ``browser`` and write ``out/site_NAME.png``."""
    from playwright.sync_api import sync_playwright

    out.mkdir(parents=True, exist_ok=True)
    shots = {}
    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=browser, args=list(HEADLESS_ARGS), headless=True)
        try:
            page = chromium.new_page(viewport=VIEWPORT)  # one page: --single-process ends with its first page
            for name, page_path in PAGES.items():
                page.goto((site / page_path).resolve().as_uri(), wait_until="load")
                path = out / f"site_{name}.png"
                page.screenshot(path=str(path))
                shots[name] = Shot(page.title(), page.locator("nav a").count(), page.locator("table").count(), path)
        finally:
            chromium.close()
    return shots


def build_site(site: pathlib.Path) -> None:
    """``mkdocs build --strict`` into ``site``."""
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    cmd = [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "--site-dir", str(site)]
    subprocess.run(cmd, cwd=ROOT, env=env, check=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--site", type=pathlib.Path, help="a built site (default: build one)")
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "docs" / "figures", help="folder of the PNGs")
    args = parser.parse_args(argv)
    browser = browser_path()
    if browser is None:
        print("error: no headless Chromium: set ARMSWING_BROWSER or run 'playwright install chromium'", file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        site = args.site or pathlib.Path(tmp)
        if args.site is None:
            build_site(site)
        for name, shot in screenshots(site, args.out, browser).items():
            print(f"{name}: {shot.title!r}, {shot.nav_links} navigation links, {shot.tables} tables -> {shot.path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
