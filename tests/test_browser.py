"""`make ui` seen by a researcher: real smoke runs in a store, MLflow's server, headless Chromium.

Drives Debian's chromium (installed by `make browser`, never a downloaded browser) with
Playwright's Python client to the runs view that `make ui` prints, shows the accuracy column
(metric columns start hidden in MLflow 3.x) and checks the printed filters select what they say.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from mrbench import tracking, ui

pytestmark = pytest.mark.browser

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
# (model, labeled_pct, table): two points of table 1 and one outside any table.
POINTS = [("svm", 4, 1), ("random_forest", 4, 1), ("svm", 100, None)]


@pytest.fixture
def ui_runs(ui_home, make_cfg):
    """The project's default store holding a few real smoke grid points (fast models);
    {run name: accuracy_mean}."""
    from mrbench import runner

    accs = {}
    for model, pct, table in POINTS:
        overrides = [f"model={model}", f"labeled_pct={pct}"] + ([f"table={table}"] if table else [])
        result = runner.run(make_cfg(*overrides), model_name=model)
        accs[result.name] = result.mean
    return accs


@pytest.fixture
def ui_server(ui_runs, tmp_path):
    """`make ui` (default store) on a free loopback port; stopped (process group) whatever happens."""
    server = ui.start("ui", port=0, log_path=tmp_path / "mlflow-ui.log", timeout=180)
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture
def ui_page(tmp_path):
    """A headless Chromium page (Debian's browser, driven by Playwright)."""
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: `make browser` installs Debian's chromium "
                    "(apt-get install chromium); the test never downloads a browser")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1600, "height": 900})
            page.set_default_timeout(60_000)
            yield page
        finally:
            browser.close()


def _grid_rows(page) -> list[str]:
    """The run names in the runs table, as rendered."""
    links = page.locator('[role="gridcell"][col-id="run_name"] a')
    return [t.strip() for t in links.all_inner_texts()]


def _show_columns(page, *names: str) -> None:
    """Tick columns in MLflow's 'Columns' selector (metrics and params start hidden); the
    attribute columns we do not need are unticked so the metric is on screen."""
    page.get_by_role("button", name="Columns").click()
    for name in names:
        page.locator(f'.du-bois-light-tree-node-content-wrapper[title="{name}"]').first.click()
    page.keyboard.press("Escape")


def test_runs_view_shows_runs_and_accuracy(ui_server, ui_runs, ui_page, tmp_path):
    from playwright.sync_api import expect

    page = ui_page
    url = ui_server.runs_url()
    assert url.endswith(f"/#/experiments/{ui_server.experiment_id}/runs?workflowType=machine_learning")
    assert url in ui.hint(ui_server, "ui")
    page.goto(url)
    for name in ui_runs:
        expect(page.get_by_role("link", name=name, exact=True)).to_be_visible()

    _show_columns(page, "Dataset", "Source", "Models", "accuracy_mean", "labeled_pct", "model")
    cells = page.locator('[role="gridcell"][col-id="metrics.`accuracy_mean`"]')
    expect(cells.first).to_be_visible()
    expect(cells).to_have_count(len(ui_runs))
    shown = sorted(float(t) for t in cells.all_inner_texts())
    assert shown == pytest.approx(sorted(ui_runs.values()), abs=1e-3)
    best = page.get_by_role("gridcell", name=re.compile(r"^0\.\d+$")).first
    box = best.bounding_box()
    assert box and 0 <= box["x"] and box["x"] + box["width"] <= 1600, "accuracy column is off screen"

    shot = tmp_path / "mlflow-runs-view.png"
    page.screenshot(path=str(shot), full_page=True)
    print(f"screenshot: {shot}")

    # The filters the hint prints, through MLflow's own URL state.
    page.goto(ui_server.runs_url(search="tags.table = '1'"))
    table1 = sorted(n for n in ui_runs if n.startswith("table1 "))
    expect(page.locator('[role="gridcell"][col-id="run_name"] a')).to_have_count(len(table1))
    assert sorted(_grid_rows(page)) == table1


def test_printed_filters_select_what_they_say(ui_runs):
    """The hint's example filters, against what the runner really logs (search_runs is what
    the UI's search box calls)."""
    c = tracking.client()
    exp = c.get_experiment_by_name("mrbench").experiment_id

    def names(filter_string: str) -> list[str]:
        return sorted(r.info.run_name for r in c.search_runs([exp], filter_string=filter_string))

    parents = list(ui_runs)
    assert names("tags.table = '1'") == sorted(n for n in parents if n.startswith("table1 "))
    assert names("params.model = 'svm' and params.labeled_pct = '4'") == ["table1 svm force+temperature kfold6 4%"], (
        "params.labeled_pct must read '4' for 4 % (as the UI hint and README say), not '4.0'")
    assert names("tags.`mrbench.run_kind` = 'grid_point' and params.modality = 'force_temperature'") == sorted(parents)
    for example in ui.FILTER_EXAMPLES:  # every printed example is valid MLflow search syntax
        c.search_runs([exp], filter_string=example)

