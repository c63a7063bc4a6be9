"""The documentation site (mkdocs.yml): it builds strictly, and its home and env pages render with a title,
the navigation and their tables, as HTML and in a headless browser (scripts/site_screenshots.py)."""

import html.parser
import os
import pathlib
import subprocess
import sys

import imageio.v3
import pytest
from conftest import load_script

ROOT = pathlib.Path(__file__).resolve().parents[1]


class _Page(html.parser.HTMLParser):
    """The title, the navigation's links and the tables' header cells of an HTML page."""

    def __init__(self):
        super().__init__()
        self.title, self.nav_links, self.tables, self.headers = "", [], 0, []
        self._in_title = self._in_th = False
        self._nav_depth = 0

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self._in_title |= tag == "title"
        self._in_th |= tag == "th"
        if tag == "nav":
            self._nav_depth += 1
        if tag == "a" and self._nav_depth and attrs.get("href"):
            self.nav_links.append(attrs["href"])
        self.tables += tag == "table"

    def handle_endtag(self, tag):
        if tag == "title":
            self._in_title = False
        if tag == "th":
            self._in_th = False
        if tag == "nav":
            self._nav_depth -= 1

    def handle_data(self, data):
        if self._in_title:
            self.title += data
        if self._in_th:
            self.headers.append(data.strip())


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return out


def _page(site, path):
    page = _Page()
    page.feed((site / path).read_text())
    return page


def test_the_home_page_has_its_title_navigation_and_page_table(site):
    home = _page(site, "index.html")
    assert home.title.strip() == "armswing-mj"
    for target in ("getting-started/", "env/", "cli/", "limits/", "data/"):
        assert any(link.rstrip("/").endswith(target.rstrip("/")) for link in home.nav_links), target
    assert home.tables >= 1 and "page" in home.headers


def test_the_env_page_renders_the_env_s_own_tables(site):
    """The env page's tables come from the env's docstring and EnvOptions' (mkdocstrings), not a copy."""
    env = _page(site, "env/index.html")
    assert env.title.startswith("The gymnasium environment")
    assert env.tables >= 3
    assert {"mode", "entries", "argument"} <= {h.lower() for h in env.headers}


def test_the_cli_page_holds_every_command_s_help(site):
    from armswing_mj.cli.parser import build_parser

    text = (site / "cli" / "index.html").read_text()
    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    assert all(f"usage: armswing {name}" in text for name in sub.choices if name != "optimise")


def test_the_data_index_lists_every_committed_data_folder(site):
    text = (site / "data" / "index.html").read_text()
    folders = [p for p in (ROOT / "docs").iterdir() if p.is_dir() and (p / "report.md").is_file()]
    assert folders and all(f"docs/{p.name}/" in text for p in folders)


def test_a_headless_browser_renders_home_and_env_with_navigation_and_tables(site, tmp_path):
    """Chromium (playwright) shows each page with its title, its navigation and a table, in a picture that
    is not blank. Skipped where no browser is at hand (.ci/run provides one: ARMSWING_BROWSER)."""
    pytest.importorskip("playwright.sync_api")
    shots_module = load_script("scripts/site_screenshots.py")
    browser = shots_module.browser_path()
    if browser is None:
        pytest.skip("no headless Chromium (set ARMSWING_BROWSER, or run 'playwright install chromium')")
    shots = shots_module.screenshots(site, tmp_path, browser)
    assert shots["home"].title == "armswing-mj"
    assert shots["env"].title.startswith("The gymnasium environment")
    for name, shot in shots.items():
        assert shot.nav_links >= 13 and shot.tables >= 1, (name, shot)
        picture = imageio.v3.imread(shot.path)
        assert picture.shape[:2] == (900, 1280), (name, picture.shape)
        # a page drawn: the header's colour, the text's dark and the background's white all present
        grey = picture[..., :3].mean(axis=2)
        assert (grey < 80).mean() > 0.005 and (grey > 240).mean() > 0.3 and grey.std() > 20, name
