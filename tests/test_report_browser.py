"""reports/index.html opened as a reader would: over file:// in headless Chromium, offline.

The page is rendered by the report's own writer (`mrbench.report.html.write`) from the
paper's layout with every cell measured and a real report figure; Chromium (Debian's, driven
by Playwright, as tests/test_browser.py does) must show all six tables and the figure
decoded. The screenshot is kept under the test's tmp dir (printed), never committed.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mrbench.report import figures
from mrbench.report.cells import build_cells
from mrbench.report.html import write
from mrbench.report.notes import table_notes
from mrbench.report.paper import layouts, load_paper
from mrbench.report.tables import Meta

pytestmark = pytest.mark.browser
CHROMIUM = "/usr/bin/chromium"
# no network at all: the page must need none
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--proxy-server=127.0.0.1:9",
                 "--proxy-bypass-list=<-loopback>"]


def _cells() -> pd.DataFrame:
    paper = load_paper()
    runs = pd.DataFrame(columns=["run_id", "tables", "modality", "axis", "model", "protocol", "start_time"])
    cells = build_cells(runs, layouts(paper), paper, lambda r: pd.Series(dtype=float))
    rng = np.random.default_rng(1)
    cells["n"] = 6
    cells["mean"] = cells["paper"] + rng.normal(0, 3, len(cells))
    cells["std"] = rng.uniform(0.5, 3, len(cells))
    cells["difference"] = cells["mean"] - cells["paper"]
    cells["run_id"] = [f"run{i:04d}" for i in range(len(cells))]
    cells["mark"] = np.where(cells["model"] == "svm", "*", "")
    cells["test"] = np.where(cells["model"] == "svm", "Nadeau-Bengio corrected t", "")
    cells["p_vs_reference"] = np.where(cells["model"] == "svm", 0.01, np.nan)
    cells["q_vs_reference"] = cells["p_vs_reference"]
    return cells


@pytest.fixture
def index_page(tmp_path) -> Path:
    cells = _cells()
    lays = layouts(load_paper())
    fig = figures.labeled_fraction(cells, "kfold6", "simulated", "smoke")
    pngs = [p for p in figures.save(fig, tmp_path / "figures", "accuracy_vs_labeled_kfold6") if p.suffix == ".png"]
    meta = Meta(source="simulated", profile="smoke", commits=["0123456789abcdef"], uri="sqlite:///x.db",
                experiment="mrbench", generated="2026-12-15 20:00 UTC")
    runs = pd.DataFrame({"run_id": cells["run_id"], "objects_per_material": 2.0, "touches_per_object": 6.0,
                         "labeled_pct": 4.0, "unlabeled_per_class": 40.0, "cap_unlabeled_pool": True})
    verdicts = pd.DataFrame([{"claim": "96.2 % fully labeled", "status": "holds", "evidence": "measured 95.0 %",
                              "paper": "96.2 %"}])
    return write(tmp_path / "index.html", cells=cells, verdicts=verdicts, layouts=lays, meta=meta,
                 notes=table_notes(cells, runs, sorted(lays)), figures=pngs, experiment_id="1",
                 base_url="http://127.0.0.1:5000", comparisons=pd.DataFrame())


def test_index_html_renders_tables_and_figures_offline(index_page, tmp_path):
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: `make browser` installs Debian's chromium")
    from playwright.sync_api import expect, sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            requests = []
            page.on("request", lambda r: requests.append(r.url))
            page.goto(index_page.as_uri())
            for t in range(1, 7):
                section = page.locator(f"#table-{t}")
                expect(section.locator("h2")).to_contain_text(f"Table {t}:")
                expect(section.locator("table.paper").first).to_be_visible()
            expect(page.locator("#meta-profile")).to_have_text("smoke")
            # a measured cell: number, spread, the paper's value and the difference, linked to its run
            cell = page.locator("#table-1 td.num").first
            expect(cell).to_contain_text("±")
            expect(cell).to_contain_text("paper")
            expect(cell.locator("a")).to_have_attribute("href", "http://127.0.0.1:5000/#/experiments/1/runs/run0000")
            expect(page.locator("#table-2 td.gan-better").first).to_be_visible()  # the paired test's colour
            img = page.locator("#figures img").first
            expect(img).to_be_visible()
            assert img.evaluate("i => i.complete && i.naturalWidth > 100 && i.naturalHeight > 100")
            shot = tmp_path / "index-html.png"
            page.screenshot(path=str(shot), full_page=True)
            print(f"\nscreenshot: {shot}")
        finally:
            browser.close()
    assert [u for u in requests if not u.startswith(("file:", "data:"))] == []
