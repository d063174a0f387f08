"""`make ui` seen by a researcher: real smoke runs in a store, MLflow's server, headless Chromium.

Drives Debian's chromium (installed by `make browser`, never a downloaded browser) with
Playwright's Python client to the runs view that `make ui` prints: that link alone must show the
accuracy_mean column with the runs' values (MLflow 3 starts metric columns hidden; the link names
a shared view state `make ui` stores, `mrbench.ui.default_view_state`), the experiment must be a
model-training one (never GenAI's "Evaluations" sidebar), and the printed filters select what
they say.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from mrbench import tracking, ui

pytestmark = pytest.mark.browser

CONF = Path(__file__).resolve().parent.parent / "conf"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1600, "height": 900}
# (model, labeled_pct, table): two points of table 1 and one outside any table; fast models.
POINTS = [("svm", 4, 1), ("random_forest", 4, 1), ("svm", 100, None)]


@dataclass
class UIProject:
    home: Path
    runs: dict[str, float]  # parent run name -> accuracy_mean


@pytest.fixture(scope="module")
def ui_project(tmp_path_factory):
    """A project whose default store (mlruns/mlflow.db, which `make ui` opens) holds a few
    real smoke grid points, logged by the runner. Built once for this module."""
    from hydra import compose, initialize_config_dir

    from mrbench import runner
    from mrbench.config import register

    home = tmp_path_factory.mktemp("ui_project")
    register()
    runs = {}
    with pytest.MonkeyPatch.context() as mp:
        _use_default_store(mp, home)
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            for model, pct, table in POINTS:
                overrides = ["profile=smoke", f"cache_dir={home}/cache", f"model={model}", f"labeled_pct={pct}"]
                cfg = compose("config", overrides=overrides + ([f"table={table}"] if table else []))
                result = runner.run(cfg, model_name=model)
                runs[result.name] = result.mean
    return UIProject(home, runs)


def _use_default_store(mp: pytest.MonkeyPatch, home: Path) -> None:
    """As in a fresh shell in the project folder: no MLFLOW_TRACKING_URI, the default store."""
    mp.setenv("MRBENCH_HOME", str(home))
    mp.delenv("MLFLOW_TRACKING_URI", raising=False)
    mp.delenv(tracking.EXPERIMENT_ENV, raising=False)


@pytest.fixture
def ui_store(ui_project, monkeypatch):
    """(client, experiment id) on that project's default store."""
    _use_default_store(monkeypatch, ui_project.home)
    c = tracking.client()
    return c, c.get_experiment_by_name("mrbench").experiment_id


@pytest.fixture
def ui_server(ui_store, tmp_path):
    """`make ui` (default store) on a free loopback port; stopped (process group) whatever happens."""
    with ui.start("ui", port=0, log_path=tmp_path / "mlflow-ui.log", timeout=180) as server:
        yield server


@pytest.fixture
def ui_page():
    """A headless Chromium page (Debian's browser, driven by Playwright)."""
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: `make browser` installs Debian's chromium "
                    "(apt-get install chromium); the test never downloads a browser")
    from playwright.sync_api import expect, sync_playwright

    # `expect` waits 5 s by default, not the page's timeout: on a loaded 2-core machine MLflow's UI
    # took longer than that to draw its runs table (the runs were there; the assertion gave up).
    expect.set_options(timeout=60_000)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        try:
            page = browser.new_page(viewport=VIEWPORT)
            page.set_default_timeout(60_000)
            yield page
        finally:
            browser.close()


def test_runs_view_shows_runs_and_accuracy(ui_server, ui_project, ui_page, tmp_path):
    try:
        _check_runs_view(ui_page, ui_server, ui_project.runs, tmp_path)
    except Exception:
        ui_page.screenshot(path=str(tmp_path / "failure.png"), full_page=True)
        print(f"screenshot at failure: {tmp_path / 'failure.png'}; server log: {ui_server.log_path}")
        raise


def _check_runs_view(page, server: ui.Server, runs: dict[str, float], tmp_path: Path) -> None:
    from playwright.sync_api import expect

    url = server.runs_url()
    assert url.endswith(f"/#/experiments/{server.experiment_id}/runs?workflowType=machine_learning"
                        f"&viewStateShareKey={ui.VIEW_KEY}")
    assert url in ui.hint(server, "ui")
    page.goto(url)
    for name in runs:
        expect(page.get_by_role("link", name=name, exact=True)).to_be_visible()

    # No clicks: the printed link itself shows the accuracy and the grid's parameters.
    cells = page.locator('[role="gridcell"][col-id="metrics.`accuracy_mean`"]')
    expect(cells).to_have_count(len(runs))
    expect(cells.first).to_be_visible()
    shown = sorted(float(t) for t in cells.all_inner_texts())
    assert shown == pytest.approx(sorted(runs.values()), abs=1e-3)
    box = cells.first.bounding_box()
    assert box and 0 <= box["x"] and box["x"] + box["width"] <= VIEWPORT["width"], "accuracy column off screen"
    for param in ("model", "modality", "labeled_pct", "protocol"):
        expect(page.locator(f'[role="gridcell"][col-id="params.`{param}`"]').first).to_be_visible()
    models = page.locator('[role="gridcell"][col-id="params.`model`"]').all_inner_texts()
    assert sorted(models) == sorted(n.split()[1] if n.startswith("T") else n.split()[0] for n in runs)
    for name in runs:  # run names fit their column (no ellipsis)
        link = page.get_by_role("link", name=name, exact=True)
        assert link.evaluate("a => a.scrollWidth <= a.clientWidth + 1"), f"{name!r} is cut"

    shot = tmp_path / "mlflow-runs-view.png"
    page.screenshot(path=str(shot), full_page=True)
    print(f"\nscreenshot: {shot}")

    # A parent run opens as a model-training run (no GenAI "Evaluations" sidebar).
    page.get_by_role("link", name=sorted(runs)[0], exact=True).click()
    expect(page.get_by_text("Overview").first).to_be_visible()
    expect(page.get_by_text("Evaluations", exact=True)).to_have_count(0)

    # A filter the hint prints, through MLflow's own URL state (`searchFilter`).
    page.goto(server.runs_url(search="tags.table = '1'"))
    table1 = [n for n in runs if n.startswith("T1 ")]
    expect(page.get_by_text(f"{len(table1)} matching runs")).to_be_visible()
    for name in runs:
        expect(page.get_by_role("link", name=name, exact=True)).to_have_count(int(name in table1))


def test_experiment_is_model_training_with_the_default_view(ui_store, ui_server):
    """`mlflow.experimentKind` = custom_model_development: MLflow 3's "model training" kind."""
    import json

    c, exp = ui_store
    tags = c.get_experiment(exp).tags
    assert tags[tracking.EXPERIMENT_KIND_TAG] == "custom_model_development"
    view = json.loads(tags[ui.VIEW_TAG_PREFIX + ui.VIEW_KEY])
    assert "metrics.`accuracy_mean`" in view["selectedColumns"]
    assert view["searchFilter"] == ui.GRID_POINTS_ONLY  # fold runs would push table 1 behind "Load more"


def _names(c, exp: str, filter_string: str) -> list[str]:
    return sorted(r.info.run_name for r in c.search_runs([exp], filter_string=filter_string))


def test_printed_filters_select_what_they_say(ui_store, ui_project):
    """The hint's example filters against what the runner really logs (the UI's search box
    runs the same `search_runs`)."""
    c, exp = ui_store
    parents = sorted(ui_project.runs)
    assert _names(c, exp, "tags.table = '1'") == [n for n in parents if n.startswith("T1 ")]
    assert _names(c, exp, ui.FILTER_EXAMPLES[2]) == parents
    assert _names(c, exp, "params.model = 'svm'") == [n for n in parents if " svm " in f" {n} "]
    for example in ui.FILTER_EXAMPLES:  # every printed example is valid MLflow search syntax
        c.search_runs([exp], filter_string=example)


def test_labeled_pct_param_reads_as_in_the_paper(ui_store):
    """`params.labeled_pct = '4'` (the hint's and README's example) finds the 4 % points:
    params are strings, so the runner must log 4, not 4.0."""
    c, exp = ui_store
    logged = sorted({r.data.params["labeled_pct"] for r in c.search_runs([exp]) if "labeled_pct" in r.data.params})
    assert _names(c, exp, "params.model = 'svm' and params.labeled_pct = '4'") == [
        "T1 svm F+T 4%"], (
        f"labeled_pct is logged as {logged}; log it as f'{{cfg.labeled_pct:g}}' in mrbench/runner.py")
