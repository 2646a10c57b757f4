"""The documentation's mathematics renders with no network: the site ships its own MathJax.

Engineers read the theory page behind firewalls that block content delivery
networks. The test builds the theory page with the site's own ``mkdocs.yml``
(its markdown extensions and scripts; only the page list and the API-reference
plugin are left out, to keep the build short), opens it in headless Chromium
with every network request sent to a closed local port, and counts the
typeset formulas. Chromium is Debian's package; `.ci/run` installs it, and in
CI a missing browser is a failure, not a skip.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

yaml = pytest.importorskip("yaml")
mkdocs_config = pytest.importorskip("mkdocs.config")
mkdocs_build = pytest.importorskip("mkdocs.commands.build")

ROOT = Path(__file__).resolve().parents[1]
BROWSERS = ("chromium", "chromium-browser", "google-chrome")
#: a local port nothing listens on: every request that would leave the machine goes there and fails
CLOSED_PROXY = "http://127.0.0.1:9"
#: virtual time the page may take to load its scripts and typeset (ms); no real network wait is involved
TYPESET_BUDGET_MS = 20000
#: the browser's own time limit (s)
BROWSER_TIMEOUT_S = 120
#: formulas on the theory page below which it has not been typeset (it holds several hundred)
MIN_FORMULAS = 100


def _browser() -> str:
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    if os.environ.get("CI"):
        pytest.fail("no Chromium on this CI machine: .ci/run installs Debian's chromium package")
    pytest.skip("no Chromium here (apt-get install chromium)")


def _site_config(site: Path) -> Path:
    """A copy of ``mkdocs.yml`` that builds the theory page alone, into ``site``."""
    raw = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    settings = yaml.safe_load(raw)
    docs = site.parent / "docs"
    docs.mkdir()
    shutil.copy(ROOT / "docs" / "theory.md", docs / "theory.md")
    shutil.copytree(ROOT / "docs" / "javascripts", docs / "javascripts")
    settings.update(
        docs_dir=str(docs),
        site_dir=str(site),
        nav=[{"Theory": "theory.md"}],
        plugins=["search"],
        hooks=[],
        strict=False,
    )
    settings.pop("exclude_docs", None)
    path = site.parent / "mkdocs.yml"
    path.write_text(yaml.safe_dump(settings), encoding="utf-8")
    return path


def test_mkdocs_loads_no_script_from_the_network():
    settings = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    remote = [s for s in settings.get("extra_javascript", []) if re.match(r"(https?:)?//", str(s))]
    assert remote == []
    for script in settings["extra_javascript"]:
        assert (ROOT / "docs" / script).is_file(), script


def test_theory_page_typesets_with_the_network_off(tmp_path):
    browser = _browser()
    site = tmp_path / "site"
    cfg = mkdocs_config.load_config(str(_site_config(site)))
    mkdocs_build.build(cfg)
    page = site / "theory" / "index.html"
    assert page.is_file()
    html = page.read_text(encoding="utf-8")
    raw = len(re.findall(r'class="arithmatex"', html))
    assert raw > MIN_FORMULAS

    result = subprocess.run(
        [
            browser,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            f"--proxy-server={CLOSED_PROXY}",
            "--proxy-bypass-list=<-loopback>",
            f"--virtual-time-budget={TYPESET_BUDGET_MS}",
            "--dump-dom",
            page.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=BROWSER_TIMEOUT_S,
    )
    dom = result.stdout
    assert "</html>" in dom, result.stderr[-2000:]
    typeset = dom.count("<mjx-container")
    assert typeset >= raw, f"{typeset} of {raw} formulas typeset"
    # what MathJax leaves as TeX source when it cannot parse a formula
    assert "mjx-merror" not in dom
