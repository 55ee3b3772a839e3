"""The HTML report: one self-contained page, in the reader's order, and opened in a real (headless) Chromium.

The browser test needs Debian's ``chromium`` and ``chromium-driver`` (``.ci/run`` installs them) and
selenium (the ``dev`` extra). Without them it is skipped on a developer's machine and fails under
``UUV_REQUIRE_EXTRAS=1`` (CI), where every advertised dependency must be present.
"""

from __future__ import annotations

import html
import os
import re
from pathlib import Path

import numpy as np
import pytest

from benchmarks.html_report import HEADLINE, render_html, split_sections
from benchmarks.report import build_report
from benchmarks.store import RecordStore
from tests.benchmarks.handmade import records


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    from benchmarks import report

    root = tmp_path_factory.mktemp("html")
    store = RecordStore(root)
    for rec in records():
        store.write(rec)
    saved = report.model_based_closing
    report.model_based_closing = lambda root, cap_s=300.0: (None, "not designed in this test.")
    try:
        build_report(root, html=True)
    finally:
        report.model_based_closing = saved
    return root


def test_page_is_self_contained_and_in_the_readers_order(report_dir):
    page = (report_dir / "summary.html").read_text()
    md = (report_dir / "summary.md").read_text()
    _, sections = split_sections(md)
    titles = [t for t, _ in sections]
    # no network at view time: no external script, style sheet or image, every figure embedded
    assert not re.search(r'<(script|link)\b', page)
    assert not re.search(r'src="(?!data:image/png;base64,)', page)
    figures = [f for f in os.listdir(report_dir) if f.endswith(".png")]
    assert figures and page.count('src="data:image/png;base64,') == len(figures)
    # the verdict, the headline tables and the figures come before the details, every section is there
    order = [html.unescape(m.group(1)) for m in re.finditer(r'<section id="[^"]*"[^>]*><h[23]>([^<]+)</h[23]>', page)]
    heads = [t for p in HEADLINE for t in titles if t.startswith(p)]
    assert order[: len(heads)] == heads and order[len(heads)] == "Figures"
    assert set(order) == set(titles) | {"Provenance of the records"}
    assert page.index('id="details"') > page.index('id="figures"')
    # the tables are the Markdown report's, number for number
    assert page.count("<table>") == md.count("\n|---")


def test_render_html_leaves_other_images_alone(tmp_path):
    page = render_html("# t\n\n## Figures\n\n![x](x.png)\n", tmp_path)
    assert '<img alt="x" src="x.png"' in page  # a missing file is not embedded (nor silently dropped)


def _browser():
    from benchmarks.browser import chromium_paths, open_browser

    if not all(chromium_paths()):
        message = "Debian's chromium and chromium-driver are not installed (make browser)"
        if os.environ.get("UUV_REQUIRE_EXTRAS", "").strip() not in ("", "0"):
            pytest.fail(message)
        pytest.skip(message)
    pytest.importorskip("selenium.webdriver")
    return open_browser()


@pytest.mark.slow
def test_page_loads_in_headless_chromium_without_errors(report_dir, tmp_path):
    driver = _browser()
    try:
        driver.get(Path(report_dir / "summary.html").as_uri())
        assert driver.execute_script("return document.readyState") == "complete"
        errors = [e for e in driver.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
        assert errors == []
        n_tables = driver.execute_script("return document.querySelectorAll('table').length")
        sizes = driver.execute_script(
            "return Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight])")
        assert n_tables >= 5 and sizes and all(ok and w > 100 and h > 100 for ok, w, h in sizes)
        verdict = driver.execute_script("return document.querySelector('section.verdict').innerText")
        assert "vita1" in verdict and "staged plan" in verdict
        shot = tmp_path / "report.png"
        assert driver.save_screenshot(str(shot))
    finally:
        driver.quit()
    from matplotlib.image import imread

    img = imread(shot)
    assert img.shape[0] >= 1000 and img.shape[1] >= 1000 and float(np.std(img[..., :3])) > 0.05  # not a blank page
