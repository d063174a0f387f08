"""The report compiled from a store written the way the runner writes it.

`log_grid_point` writes one grid point through the runner's own writers (`MlflowStore`'s
claim, per-fold records and finish; `run_artifacts.write` for the files, all but the confusion
picture), without the data layer or a model. The module's store holds
every cell of the paper's six tables on small data, except a few left out on purpose, plus
a superseded rerun, a FAILED and a RUNNING run, an extra baseline and another profile.
"""
from __future__ import annotations

import re
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mlflow.entities import ViewType
from mlflow.tracking import MlflowClient

from omegaconf import OmegaConf

import mrbench
from mrbench import run_artifacts, tracking
from mrbench.evaluation import FoldRecord
from mrbench.mlflow_store import MlflowStore
from mrbench.report import compile_report
from mrbench.report.__main__ import main as report_main
from mrbench.report.cells import RESULT_COLUMNS
from mrbench.report.collect import ReportError
from mrbench.report.paper import layouts, load_paper, modality_label, value_key

MATERIALS = ["plastic", "glass", "fabric", "metal", "wood", "ceramic"]
N_TEST = {"kfold6": 200, "loo": 100}
OBJECTS = [f"{m}_object{i}" for m in MATERIALS for i in range(2)]  # 2 objects per material: 12 LOO folds
T5_FT, T5_MIC = ("4", "3", "2", "1", "0.5", "0.2", "0.1"), ("1", "0.7", "0.5", "0.3", "0.2", "0.1", "0.05")


def log_grid_point(exp_id, *, model, modality, protocol, table, tables=None, labeled_pct=100.0,
                   unlabeled_per_class=None, ft_seconds=4.0, mic_seconds=0.2, seed=0, profile="smoke",
                   source="simulated", fingerprint="fp-sim-0", correct=(), status="FINISHED", precision="float32"):
    """One parent run as the runner logs it; `correct[k]` = right answers in fold k's test set."""
    if table == 5:
        axis, value = (("contact_mic_seconds", f"{mic_seconds:g}") if modality == "contact_mic"
                       else ("force_temperature_seconds", f"{ft_seconds:g}"))
    elif unlabeled_per_class is not None:
        axis, value = "unlabeled_per_class", str(unlabeled_per_class)
    else:
        axis, value = "labeled_pct", f"{labeled_pct:g}"
    cfg = {"data": {"source": source, "root": None, "objects_per_material": 2, "touches_per_object": 100,
                    "seed": 0},
           "modality": {"name": modality}, "model": {"_target_": f"example.{model}", **({"epochs": 1, "precision": precision} if model in ("gan", "mlp") else {})},
           "protocol": {"name": protocol, "max_folds": None},
           "profile": {"name": profile, "max_folds": {"kfold6": None, "loo": None}, "model_params": {}},
           "seed": seed, "labeled_pct": float(labeled_pct), "unlabeled_per_class": unlabeled_per_class,
           "ft_seconds": float(ft_seconds), "mic_seconds": float(mic_seconds), "window_step": None, "table": table,
           "force": False, "device": "cpu", "experiment_name": "mrbench", "cache_dir": ".cache/mrbench"}
    tags = {tracking.RUN_KIND_TAG: "grid_point", tracking.KEY_TAG: f"k{time.perf_counter_ns()}",
            "model": model, "modality": modality, "protocol": protocol, "profile": profile,
            "table": str(table), "tables": tables or str(table), "axis": axis, "axis_value": value,
            "data.source": source, "data.fingerprint": fingerprint, "code.version": "c0de", "git.commit": "abc1234def",
            "device": "cpu:x86_64 x2 threads", "versions.python": "3.11"}
    name = f"table{table} {model} {modality.replace('_', '+')} {protocol} {value}"
    params = tracking.flatten(cfg)
    params.update({"model": model, "modality": modality, "protocol": protocol, "n_folds": str(len(correct))})
    # Written through the runner's own store and artifact writer, as a real grid point is.
    store = MlflowStore()
    claim = store.claim(tags[tracking.KEY_TAG], name, tags, params)
    if status == "RUNNING":
        return claim.run_id
    if status != "FINISHED":
        store.fail(claim, "RuntimeError: boom")
        return claim.run_id
    n_test = N_TEST[protocol]
    records, ys, groups = [], [], []
    for k, right in enumerate(correct):
        group = OBJECTS[k] if protocol == "loo" else ""
        y_true = np.full(n_test, k % 6) if protocol == "loo" else np.arange(n_test) % 6
        y_pred = np.where(np.arange(n_test) < right, y_true, (y_true + 1) % 6)
        offset = sum(map(len, ys))
        rows = np.arange(offset, offset + n_test)
        ys.append(y_true)
        groups.append(np.full(n_test, group or "obj"))
        records.append(FoldRecord(k, k + 1, group, right / n_test, 0.1, 0.01, 1000, 100, n_test, rows, y_pred))
    for rec in records:
        store.record_fold(claim, {**rec.summary(), "model": model}, [])
    accs = [r.accuracy for r in records]
    with tempfile.TemporaryDirectory() as tmp:
        files = run_artifacts.write(Path(tmp), OmegaConf.create(cfg), name, records, np.concatenate(ys),
                                    np.concatenate(groups), picture=False)  # the report reads the CSVs
        store.finish(claim, {"accuracy_mean": np.mean(accs), "accuracy_std": np.std(accs), "n_folds": len(accs),
                             "fit_time_mean": 0.1, "predict_time_mean": 0.01, "wall_time": 0.5 * len(accs)}, files)
    return claim.run_id


def _correct(mean_pct, protocol, rng, n=None, sd=None):
    """Fold-level right-answer counts around `mean_pct`."""
    n = n or (6 if protocol == "kfold6" else len(OBJECTS))
    sd = sd if sd is not None else (1.0 if protocol == "kfold6" else 4.0)
    acc = np.clip(mean_pct + rng.normal(0, sd, n), 0, 100)
    return [int(round(a / 100 * N_TEST[protocol])) for a in acc]


# Cells deliberately without a finished run (the second one has a FAILED run only).
MISSING = [(1, "gan", "temperature", "2"), (4, "mlp", "force_temperature_contact_mic", "50"),
           (5, "gan", "contact_mic", "0.05")]
SUPERSEDED = (3, "gan", "force_temperature", "1")
IDENTICAL = ("force_temperature", 100.0)    # MLP logged with exactly the GAN's folds here
BF16 = (1, "gan", "force_temperature", "8")  # the one GAN cell trained in bfloat16
SHARED = {"force", "temperature", "force_temperature"}  # table 1's 100 % runs also fill table 5's 4 s


def _fill(exp_id):
    """Write the module's store: returns facts the tests check against."""
    rng = np.random.default_rng(0)
    paper = load_paper()
    facts = {"gan_correct": {}, "runs": {}}
    for _, p in paper.iterrows():
        t, model, protocol, modality, axis, value = p["table"], p["model"], p["protocol"], p["modality"], p["axis"], \
            p["value"]
        if (t, model, modality, value) in MISSING[1:2]:
            log_grid_point(exp_id, model=model, modality=modality, protocol=protocol, table=t,
                           labeled_pct=float(value), status="FAILED")
            continue
        if (t, model, modality, value) in MISSING:
            continue
        if t == 5 and modality in SHARED and value == "4":
            continue  # already logged by table 1, tagged "1,5"
        kw = dict(model=model, modality=modality, protocol=protocol, table=t)
        if axis == "labeled_pct":
            kw["labeled_pct"] = float(value)
            if t == 1 and value == "100" and modality in SHARED | {"contact_mic"}:
                kw["tables"] = "1,5"
        elif axis == "unlabeled_per_class":
            kw.update(labeled_pct=4.0, unlabeled_per_class=int(value))
        elif axis == "force_temperature_seconds":
            kw.update(ft_seconds=float(value))
        else:
            if value == "0.2":
                continue  # 4 s force/temperature + 0.2 s microphone fully labeled = table 1's contact_mic 100 %
            kw.update(mic_seconds=float(value))
        if model == "mlp" and protocol == "kfold6" and (modality, float(value)) == IDENTICAL:
            correct = facts["gan_correct"][(modality, 100.0)]
        else:
            correct = _correct(p["accuracy"], protocol, rng)
        if (t, model, modality, value) == SUPERSEDED:
            facts["runs"]["superseded_old"] = log_grid_point(exp_id, correct=_correct(20, protocol, rng), **kw)
            time.sleep(0.01)  # the rerun starts later
        if (t, model, modality, value) == BF16:
            kw["precision"] = "bfloat16"
        run = log_grid_point(exp_id, correct=correct, **kw)
        facts["runs"][(t, model, modality, value)] = run
        if t == 1:
            facts["gan_correct"][(modality, float(value))] = correct
    for value in ("1", "2", "4", "8", "16", "50", "100"):  # an extra baseline in table 2
        log_grid_point(exp_id, model="label_spreading", modality="force_temperature", protocol="kfold6", table=2,
                       labeled_pct=float(value), correct=_correct(50, "kfold6", rng))
    facts["runs"]["other_profile"] = log_grid_point(exp_id, model="gan", modality="force", protocol="kfold6", table=1,
                                                    labeled_pct=1.0, profile="quick", correct=[150, 160])
    log_grid_point(exp_id, model="gan", modality="force", protocol="kfold6", table=1, labeled_pct=2.0,
                   status="RUNNING")
    return facts


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    # ~150 grid points and ~1,100 fold runs through the real writer (on tmpfs where there is one:
    # conftest.py points the tests' temporary files there).
    tmp = tmp_path_factory.mktemp("report_store")
    with pytest.MonkeyPatch.context() as mp:
        uri = f"sqlite:///{tmp}/mlruns/mlflow.db"
        mp.setenv("MLFLOW_TRACKING_URI", uri)
        mp.setenv("MRBENCH_HOME", str(tmp))
        mp.delenv("MRBENCH_EXPERIMENT_ID", raising=False)
        mp.chdir(tmp)  # MLflow's default artifact root is relative to the working directory
        exp_id = tracking.init_store("mrbench")
        t0 = time.perf_counter()
        facts = _fill(exp_id)
        fill_s = time.perf_counter() - t0
        t0, c0 = time.perf_counter(), time.process_time()
        paths = compile_report(out=tmp / "reports")
        facts.update(uri=uri, exp_id=exp_id, tmp=tmp, fill_s=fill_s, compile_s=time.perf_counter() - t0,
                     compile_cpu_s=time.process_time() - c0)
        yield paths, facts, pd.read_csv(paths.results, dtype={"value": str}, keep_default_na=True)


def _md_table(md: str, table: int) -> list[list[list[str]]]:
    """The rows (cells split on '|') of each Markdown grid under '## Table N:'."""
    section = md.split(f"## Table {table}:")[1].split("\n## ")[0]
    grids, cur = [], None
    for line in section.splitlines():
        if line.startswith("| model"):
            cur = []
            grids.append(cur)
        elif line.startswith("|---"):
            continue
        elif line.startswith("| ") and cur is not None:
            cur.append([c.strip() for c in line.strip().strip("|").split("|")])
        else:
            cur = None if not line.startswith("|") else cur
    return grids


SHAPES = {  # table -> [(rows, columns) per block], the paper's shapes; table 2 has one extra row
    1: [(7, 7)], 2: [(4 + 1, 7)], 3: [(2, 5)], 4: [(4, 5)], 5: [(3, 7), (1, 7)], 6: [(2, 7)],
}


@pytest.mark.parametrize("table", sorted(SHAPES))
def test_layout_matches_the_papers_table_cell_by_cell(report, table):
    paths, facts, res = report
    md = paths.markdown.read_text()
    grids = _md_table(md, table)
    assert [(len(g), len(g[0]) - 2) for g in grids] == SHAPES[table]
    lay = layouts()[table]
    paper = load_paper()
    t = res[res["table"] == table]
    for block, grid in zip(lay.blocks, grids):
        assert [r[1] for r in grid[:len(block.rows)]] == [modality_label(r[2]) for r in block.rows]
        for r_i, (model, protocol, modality) in enumerate(block.rows):
            for c_i, value in enumerate(block.columns):
                cell = t[(t["model"] == model) & (t["modality"] == modality) & (t["value"] == value)]
                assert len(cell) == 1, (model, modality, value)
                cell = cell.iloc[0]
                ref = paper[(paper["table"] == table) & (paper["model"] == model) & (paper["modality"] == modality)
                            & (paper["value"] == value)]["accuracy"].item()
                assert cell["paper"] == ref
                text = grid[r_i][2 + c_i]
                assert f"paper {ref:.1f}" in text
                if (table, model, modality, value) in MISSING:
                    assert text.startswith("—") and cell["n"] == 0 and np.isnan(cell["mean"])
                    assert pd.isna(cell["difference"]) and pd.isna(cell["run_id"])
                else:
                    n = 6 if protocol == "kfold6" else 12
                    assert cell["n"] == n and f"(n={n})" in text and text.startswith(f"{cell['mean']:.1f} ±")
                    assert cell["difference"] == pytest.approx(cell["mean"] - ref)
                    assert f"Δ {round(cell['difference'], 1) + 0.0:+.1f}" in text
                    lo, hi = cell["ci95_low"], cell["ci95_high"]
                    assert lo < cell["mean"] < hi


def test_every_number_is_the_stores(report):
    paths, facts, res = report
    c = MlflowClient(facts["uri"])
    measured = res[res["n"] > 0]
    for _, cell in measured.sample(25, random_state=0).iterrows():
        run = c.get_run(cell["run_id"])
        assert run.info.status == "FINISHED" and run.data.tags["profile"] == "smoke"
        accs = [m.value for m in sorted(c.get_metric_history(cell["run_id"], "fold_accuracy"), key=lambda m: m.step)]
        assert cell["mean"] == pytest.approx(100 * np.mean(accs))
        assert cell["std"] == pytest.approx(100 * np.std(accs))
        assert cell["mean"] == pytest.approx(100 * run.data.metrics["accuracy_mean"])


def test_results_csv_schema(report):
    paths, facts, res = report
    assert list(res.columns[:len(RESULT_COLUMNS)]) == RESULT_COLUMNS
    assert len(res) == 149 + 7  # every paper cell, plus the extra baseline's row in table 2
    assert res.groupby("table").size().to_dict() == {1: 49, 2: 35, 3: 10, 4: 20, 5: 28, 6: 14}
    assert set(res["data_source"]) == {"simulated"} and set(res["profile"]) == {"smoke"}
    assert res["paper"].notna().sum() == 149
    assert res["axis"].isin(["labeled_pct", "force_temperature_seconds", "contact_mic_seconds",
                             "unlabeled_per_class"]).all()
    assert not res.duplicated(["table", "model", "protocol", "modality", "axis", "value"]).any()
    assert (res["n"] == 0).sum() == len(MISSING)
    m = res[res["n"] > 0]
    assert (m["ci95_low"] <= m["mean"]).all() and (m["mean"] <= m["ci95_high"]).all()


def test_each_cells_precision_is_in_results_and_the_mix_in_the_notes(report):
    paths, facts, res = report
    gan = res[(res["model"] == "gan") & (res["n"] > 0)]
    bf16 = gan[gan["run_id"] == facts["runs"][BF16]]
    assert len(bf16) == 1 and bf16["precision"].iloc[0] == "bfloat16"
    assert set(gan.drop(bf16.index)["precision"]) == {"float32"}
    assert set(res[res["model"] == "svm"]["precision"].fillna("")) == {""}
    md = paths.markdown.read_text()
    n_gan = gan["run_id"].nunique()
    assert f"gan bfloat16 (1), float32 ({n_gan - 1})" in md and "a table can mix them" in md


def test_runs_shared_between_tables_fill_both(report):
    paths, facts, res = report
    for modality in SHARED:
        t1 = res[(res["table"] == 1) & (res["modality"] == modality) & (res["value"] == "100")].iloc[0]
        t5 = res[(res["table"] == 5) & (res["modality"] == modality) & (res["value"] == "4")].iloc[0]
        assert t1["run_id"] == t5["run_id"] and t5["axis"] == "force_temperature_seconds"
    mic = res[(res["table"] == 5) & (res["modality"] == "contact_mic") & (res["value"] == "0.2")].iloc[0]
    assert mic["run_id"] == facts["runs"][(1, "gan", "contact_mic", "100")] and mic["axis"] == "contact_mic_seconds"


def test_newest_finished_run_wins_and_is_reported(report):
    paths, facts, res = report
    t, model, modality, value = SUPERSEDED
    cell = res[(res["table"] == t) & (res["model"] == model) & (res["modality"] == modality)
               & (res["value"] == value)].iloc[0]
    assert cell["run_id"] == facts["runs"][SUPERSEDED] != facts["runs"]["superseded_old"]
    assert cell["runs_found"] == 2 and cell["mean"] > 40
    md = paths.markdown.read_text()
    assert "several finished runs" in md and "newest" in md
    assert "1 FAILED" in md and "1 RUNNING" in md
    assert facts["runs"]["other_profile"] not in set(res["run_id"].dropna())
    assert "profile=quick" in md


def test_extra_baseline_is_an_extra_row(report):
    paths, facts, res = report
    extra = res[res["model"] == "label_spreading"]
    assert len(extra) == 7 and set(extra["table"]) == {2} and not extra["paper_row"].any()
    assert extra["paper"].isna().all() and (extra["n"] == 6).all()
    grid = _md_table(paths.markdown.read_text(), 2)[0]
    assert grid[-1][0] == "label spreading (extra)" and all("not in paper" in c for c in grid[-1][2:])


def test_paired_tests_are_marked(report):
    paths, facts, res = report
    comp = pd.read_csv(paths.comparisons)
    svm = comp[(comp["protocol"] == "kfold6") & (comp["baseline"] == "svm") & (comp["modality"] == "force_temperature")
               & (comp["labeled_pct"] == 1)].iloc[0]
    assert svm["test"] == "Nadeau-Bengio corrected t" and svm["n"] == 6 and svm["p"] < 0.01 and svm["mark"] == "*"
    same = comp[(comp["protocol"] == "kfold6") & (comp["baseline"] == "mlp") & (comp["modality"] == IDENTICAL[0])
                & (comp["labeled_pct"] == IDENTICAL[1])].iloc[0]
    assert same["difference"] == 0 and same["p"] == 1 and pd.isna(same["mark"])
    loo = comp[(comp["protocol"] == "loo") & (comp["baseline"] == "svm") & (comp["modality"] == "force_temperature")
               & (comp["labeled_pct"] == 1)].iloc[0]
    assert loo["test"] == "sign-flip permutation" and loo["n"] == 12 and loo["p"] < 0.01 and loo["mark"] == "*"
    # table 6's pools and table 5's windows have no baseline: no comparisons there
    assert comp["unlabeled_per_class"].isna().all()
    cell = res[(res["table"] == 2) & (res["model"] == "svm") & (res["modality"] == "force_temperature")
               & (res["value"] == "1")].iloc[0]
    assert cell["mark"] == "*"
    row = [r for r in _md_table(paths.markdown.read_text(), 2)[0] if r[0] == "SVM" and r[1] == "force + temperature"]
    assert re.match(r"^[\d.]+ ± [\d.]+ \(n=6\)\\\*<br>", row[0][2])  # Markdown-escaped *
    assert "Nadeau-Bengio" in paths.markdown.read_text() and "sign-flip" in paths.markdown.read_text()


def test_each_margin_stands_beside_the_papers(report):
    paths, facts, res = report
    comp = pd.read_csv(paths.comparisons)
    paper = pd.read_csv(Path(mrbench.__file__).parent / "paper" / "tables.csv", dtype={"value": str})

    def published(table, model, protocol, value):
        row = paper[(paper["table"] == table) & (paper["model"] == model) & (paper["protocol"] == protocol)
                    & (paper["modality"] == "force_temperature") & (paper["value"] == value)]
        return float(row["accuracy"].iloc[0])

    for protocol, gan_table, base_table in (("kfold6", 1, 2), ("loo", 3, 4)):
        for baseline in ("svm", "mlp"):
            r = comp[(comp["protocol"] == protocol) & (comp["baseline"] == baseline)
                     & (comp["modality"] == "force_temperature") & (comp["labeled_pct"] == 1)].iloc[0]
            expected = published(gan_table, "gan", protocol, "1") - published(base_table, baseline, protocol, "1")
            assert r["paper_difference"] == pytest.approx(expected)
    extra = comp[comp["baseline"] == "label_spreading"]
    assert len(extra) and extra["paper_difference"].isna().all()  # the paper has no such row
    md = paths.markdown.read_text()
    assert re.search(r"p=[\d.e-]+, q=[\d.e-]+; paper [+-][\d.]+", md)
    cell = res[(res["table"] == 2) & (res["model"] == "svm") & (res["modality"] == "force_temperature")
               & (res["value"] == "1")].iloc[0]
    assert cell["paper_reference_margin"] == pytest.approx(
        published(1, "gan", "kfold6", "1") - published(2, "svm", "kfold6", "1"))
    page = paths.index.read_text()
    assert f"GAN minus this {cell['reference_margin']:+.1f} (paper {cell['paper_reference_margin']:+.1f})" in page


def test_latex_one_booktabs_table_per_paper_table(report):
    paths, facts, res = report
    tex = paths.latex.read_text()
    assert tex.count("\\begin{table}") == 6 and tex.count("\\toprule") == 6 and tex.count("\\bottomrule") == 6
    captions = re.findall(r"\\caption\{(.*)\}", tex)
    assert len(captions) == 6
    for cap in captions:  # short: LaTeX adds "Table N:" itself, the method notes are not repeated
        assert not cap.startswith("Table") and len(cap) < 200, cap
        assert "simulated data" in cap and "profile smoke" in cap and "abc1234def" in cap
        assert "Nadeau" not in cap
    assert tex.count("Nadeau-Bengio") == 1  # the tests are explained once, under table 1
    assert tex.count("\\mrbenchfit{") == 6  # every tabular scaled to the text width if wider
    t1 = tex.split("\\label{tab:mrbench-1}")[1].split("\\end{table}")[0]
    assert t1.count("\\emph{paper}") == 7 and "---" in t1
    body = [ln for ln in t1.splitlines() if ln.endswith("\\\\") and not ln.startswith(" &")]
    assert len(body) == 1 + 7  # the header row, then one measured row per modality set
    assert all(ln.count("&") == 8 for ln in body)


def test_index_html_has_every_table_the_paper_values_and_figures(report):
    paths, facts, res = report
    page = paths.index.read_text()
    assert paths.index in paths.files() and paths.index.name == "index.html"
    for t in range(1, 7):
        assert f'id="table-{t}"' in page and f"<h2>Table {t}:" in page
    assert "Table 1: Table 1" not in page and "<h2>Table 1: GAN" in page
    assert 'id="meta-profile">smoke<' in page and 'id="meta-commit">abc1234def' in page
    cell = res[(res.table == 1) & res["mean"].notna() & res["paper"].notna()].iloc[0]  # a measured cell
    assert f'<span class="ref">paper {cell["paper"]:.1f}, &Delta;' in page
    assert page.count("data:image/png;base64,") == 6  # figures inline: the page opens anywhere
    assert "http://" not in page.replace("http://www.w3.org", "") and "https://" not in page
    assert 'class="num gan-better"' in page  # the paired test's colour
    assert "Verdicts" in page and "not comparable" in page


def test_index_html_links_cells_to_mlflow_runs(report, monkeypatch):
    paths, facts, res = report
    monkeypatch.setenv("MRBENCH_UI_URL", "http://127.0.0.1:5000/")
    out = compile_report(out=facts["tmp"] / "linked", log_to_mlflow=False, make_figures=False)
    page = out.index.read_text()
    run_id = res[(res["table"] == 2) & (res["n"] > 0)]["run_id"].iloc[0]
    assert f'href="http://127.0.0.1:5000/#/experiments/{facts["exp_id"]}/runs/{run_id}"' in page
    assert "href=" not in paths.index.read_text().split("<section")[1]  # no address known: no links


def test_report_notes_say_where_cells_differ_from_the_paper(report):
    paths, facts, res = report
    md = paths.markdown.read_text()
    t1 = md.split("## Table 1:")[1].split("\n## ")[0]
    # 2 objects x 100 touches per material: 4 % is 6 labeled touches here, not the paper's 40
    assert "> Note: This data has 200 touches per material" in t1 and "4 % = 6" in t1
    t6 = md.split("## Table 6:")[1].split("\n## ")[0]
    assert "Pools: 6 labeled per material (the paper: 40" in t6
    assert "of 14 paper cells" not in t6.split("> Note")[1]  # table 6 is complete: no missing note
    assert "paper cells have no finished run" in t1  # table 1 misses one on purpose, and says why


def test_compiling_again_updates_the_one_report_run(report):
    paths, facts, res = report
    again = compile_report(out=facts["tmp"] / "reports", make_figures=False)
    c = MlflowClient(facts["uri"])
    runs = c.search_runs([facts["exp_id"]], "tags.`mrbench.run_kind` = 'report' and tags.profile = 'smoke'",
                         run_view_type=ViewType.ALL)
    assert [r.info.run_id for r in runs] == [paths.run_id] == [again.run_id]
    assert runs[0].info.status == "FINISHED"


def test_figures_and_mlflow_report_run(report):
    paths, facts, res = report
    names = {p.name for p in paths.figures}
    for stem in ("accuracy_vs_labeled_kfold6", "accuracy_vs_labeled_loo", "accuracy_vs_duration",
                 "accuracy_vs_unlabeled", "loo_per_object", "confusion_matrices"):
        assert {f"{stem}.png", f"{stem}.pdf"} <= names
    assert all(p.stat().st_size > 1000 for p in paths.figures)
    c = MlflowClient(facts["uri"])
    runs = c.search_runs([facts["exp_id"]], "tags.`mrbench.run_kind` = 'report'", run_view_type=ViewType.ALL)
    assert len(runs) == 1 and runs[0].info.run_id == paths.run_id and runs[0].info.status == "FINISHED"
    assert runs[0].info.run_name == "report smoke simulated"
    arts = {a.path for a in c.list_artifacts(paths.run_id)}
    assert {"tables.md", "tables.tex", "results.csv", "comparisons.csv", "verdicts.csv", "figures"} <= arts
    assert {"figures/confusion_matrices.png"} <= {a.path for a in c.list_artifacts(paths.run_id, "figures")}


def test_verdicts_name_their_numbers(report):
    paths, facts, res = report
    v = pd.read_csv(paths.verdicts, keep_default_na=False)
    assert len(v) == 11
    science = v[~v["claim"].str.contains("several hours")]
    assert set(science["status"]) == {"inconclusive"}, science[["claim", "status", "reason"]]  # smoke says nothing
    assert science["reason"].str.contains("data too small").any()
    assert science["reason"].str.contains("budget below the convergence study's threshold: gan 1 epochs").any()
    assert (science["profile"] == "smoke").all() and (science["data_source"] == "simulated").all()
    assert v["status"].iloc[-1] == "not comparable"  # run time on the smoke profile says nothing
    m = res[res["n"] > 0]
    assert (m["ci95_low"] >= 0).all() and (m["ci95_high"] <= 100).all()
    md = paths.markdown.read_text()
    assert "## Verdicts" in md and "it says nothing about the paper's real recordings" in md
    assert "Why inconclusive" in md and "arcsine-square-root scale" in md
    assert md.count("Pipeline check, not a result") == 6  # under every table


def test_profile_choice_and_cli(report, capsys, monkeypatch):
    paths, facts, res = report
    monkeypatch.setenv("MLFLOW_TRACKING_URI", facts["uri"])
    out = facts["tmp"] / "quick"
    assert report_main(["--profile", "quick", "--out", str(out), "--no-mlflow", "--no-figures"]) == 0
    q = pd.read_csv(out / "results.csv", dtype={"value": str})
    assert (q["n"] > 0).sum() == 1 and set(q["profile"]) == {"quick"}
    assert "wrote" in capsys.readouterr().out
    assert report_main(["--profile", "paper", "--out", str(out), "--no-mlflow"]) == 2
    err = capsys.readouterr().err
    assert "profile=smoke source=simulated" in err and "make tables" in err


def test_empty_or_missing_experiment_says_where_and_how(report):
    paths, facts, res = report
    nowhere = f"sqlite:///{facts['tmp']}/none/mlflow.db"
    with pytest.raises(ReportError, match=r"no MLflow store at sqlite:///.*/none/mlflow.db.*make tables"):
        compile_report(out=facts["tmp"] / "x", tracking_uri=nowhere)
    assert not (facts["tmp"] / "none").exists()
    with pytest.raises(ReportError, match=r"no experiment 'nope' in the MLflow store sqlite:///.*make tables"):
        compile_report("nope", out=facts["tmp"] / "x", tracking_uri=facts["uri"], log_to_mlflow=False)
    MlflowClient(facts["uri"]).create_experiment("empty", artifact_location=(facts["tmp"] / "e").as_uri())
    with pytest.raises(ReportError, match=r"'empty' in sqlite:///.* holds no grid-point runs.*make tables"):
        compile_report("empty", out=facts["tmp"] / "x", tracking_uri=facts["uri"], log_to_mlflow=False)


def test_budget(report):
    """The report's own work: its CPU time, which other processes on a busy machine do not stretch
    as they do its wall time (beside two training processes on 2 cores: 43 s of wall, 26 s of CPU
    when this module ran alone; 83 s of wall when the whole suite ran too)."""
    paths, facts, res = report
    print(f"store filled in {facts['fill_s']:.1f} s, report compiled in {facts['compile_s']:.1f} s "
          f"({facts['compile_cpu_s']:.1f} s of CPU)")
    assert facts["compile_cpu_s"] < 40, facts
    assert value_key("4.0") == value_key("4") == "4" and value_key(0.05) == "0.05"
