"""benchmarks/: the work count, the grid it projects, and that speed never changes the method."""

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/ is not installed

from benchmarks import bench, flops, original_timing, projection, workers  # noqa: E402
from benchmarks.reference_loop import reference_fit  # noqa: E402
from mrbench.convergence.__main__ import quick_epochs  # noqa: E402
from mrbench.cpu import BF16_PATHS  # noqa: E402
from mrbench.gan import GANClassifier  # noqa: E402

SMALL = dict(disc_hidden=(64, 32), gen_hidden=(32, 32), noise_dim=16)


def _data(seed, k=6, d=12, n_train=360, n_test=240, labeled_per_class=3):
    rs = np.random.RandomState(seed)
    centers = rs.randn(k, d) * 1.1
    y = rs.randint(k, size=n_train + n_test)
    X = (centers[y] + rs.randn(len(y), d)).astype(np.float32)
    X = (X - X.mean(0)) / X.std(0)
    y_semi = np.full(n_train, -1)
    for c in range(k):
        y_semi[np.flatnonzero(y[:n_train] == c)[:labeled_per_class]] = c
    return X[:n_train], y_semi, X[n_train:], y[n_train:]


def test_flops_are_counted_from_the_layer_shapes():
    # One hidden layer each, by hand: D 4->3->2 on 3B rows, G 1->2->4 on B rows, B = 1.
    shape = dict(n_features=4, n_classes=2, disc_hidden=(3,), gen_hidden=(2,), noise_dim=1, batch=1)
    g_fwd = 2 * (1 * 2 + 2 * 4)
    d_step = g_fwd + 3 * 2 * (4 * 3 + 3 * 2) * 2 + 3 * 2 * (3 * 2)  # fwd + wgrad + dgrad(not 1st)
    g_step = g_fwd + 2 * 2 * (4 * 3 + 3 * 2) + 2 * (4 * 3) + g_fwd + 2 * (2 * 4)
    assert flops.flops_per_iteration(**shape) == d_step + g_step
    assert flops.flops_per_iteration(**flops.PAPER) == pytest.approx(2.33665e9)


def test_projection_counts_the_papers_grid_from_the_configs():
    counts, jobs_of = {}, {}
    for profile in ("paper", "quick"):
        jobs = jobs_of[profile] = projection.grid_trainings(profile)
        counts[profile] = {m: sum(j["folds"] for j in jobs if j["model"] == m)
                           for m in ("gan", "mlp", "svm")}
        epochs = {m: {j["epochs"] for j in jobs if j["model"] == m} for m in ("gan", "mlp")}
        want = {m: {e} for m, e in quick_epochs().items()} if profile == "quick" else {"gan": {100}, "mlp": {100}}
        assert epochs == want
    assert counts["paper"] == {"gan": 1266, "mlp": 804, "svm": 804}
    # quick: 3 of 6 folds (tables 1, 2, 5, 6) and 6 of 72 (tables 3, 4)
    assert counts["quick"] == {"gan": (49 + 28 + 14) * 3 + 10 * 6, "mlp": 14 * 3 + 10 * 6, "svm": 14 * 3 + 10 * 6}
    widths = {j["n_features"] for j in jobs_of["paper"]}
    assert {400, 800, 1200, 2432, 3632, 128 * 94} <= widths  # 1 s of microphone: 12,032


def test_projection_packs_grid_points_as_make_tables_launches_them():
    """In grid order, each point to the first free worker, tables one after the other: a table
    ending on a long point is not projected as if its work split evenly."""
    assert projection.makespan([10, 1, 1, 1], 2) == 10
    assert projection.makespan([1, 1, 1, 10], 2) == 11  # the long point starts last
    assert projection.makespan([3, 3, 3, 3], 2) == 6
    assert projection.makespan([3, 3, 3, 3], 1) == 12
    # SVM points with svm_coef 1, one labeled row, no test rows: a point's seconds = its width
    jobs = [dict(table=t, model="svm", folds=1, n_features=w, n_labeled=1, n_test=0)
            for t, widths in ((1, (10, 1, 1, 1)), (2, (4, 4))) for w in widths]
    p = projection.project("quick", 0.0, 0.0, 1.0, workers=2, jobs=jobs)
    assert p["wall_seconds_by_table"] == {1: 10, 2: 4} and p["wall_seconds"] == 14
    assert p["total_seconds"] == pytest.approx((13 + 8) / 2) and p["trainings"]["svm"] == 6


def test_a_table_built_in_two_runs_hours_apart_spans_its_busy_time_only():
    assert projection.busy_seconds([(0, 10), (5, 20), (20, 25)]) == 25  # one sweep, two workers
    assert projection.busy_seconds([(100, 160), (0, 50), (10, 30)]) == 110  # two runs, a gap of 50
    assert projection.busy_seconds([]) == 0


def test_projection_command_reads_the_bench_record(tmp_path, capsys, monkeypatch):
    """Rates and the SVM coefficient from reports/bench.json (no SVM timed again), both profiles
    packed as launched; no record: the error names `make bench`."""
    record = {"machine": {"cpu": "test CPU", "date": "2026-12-18"}, "variants": {"optimised_float32": {"ms_per_iteration": 40.0}},
              "throughput_float32": {"two_processes_one_thread_ms_per_model_iter": 21.0},
              "mlp_ms_per_iteration_1200": 8.0, "svm_seconds_coefficient": 1e-11}
    (tmp_path / "bench.json").write_text(json.dumps(record))
    monkeypatch.setattr(workers, "run_one", lambda *a, **k: pytest.fail("the SVM was timed again"))
    assert projection.main(["--bench", str(tmp_path / "bench.json")]) == 0
    out = capsys.readouterr().out
    assert "test CPU" in out
    for profile in ("quick", "paper"):
        assert re.search(rf"^{profile}: [0-9.]+ h packed as launched \(table 1 [0-9.]+ h, .*\); [0-9.]+ h spread evenly",
                         out, re.M)
    with pytest.raises(SystemExit, match="make bench"):
        projection.main(["--bench", str(tmp_path / "missing.json")])


def test_optimised_path_has_the_reference_loops_accuracy():
    """Same data and seeds: GANClassifier (float32 and the bfloat16 option) vs the literal loop."""
    acc = {"reference": [], "float32": [], "bfloat16": []}
    for seed in range(6):
        X, y_semi, X_test, y_test = _data(seed)
        predict = reference_fit(X, y_semi, epochs=8, batch=20, seed=seed, **SMALL)
        acc["reference"].append(np.mean(predict(X_test) == y_test))
        for precision in ("float32", "bfloat16"):
            gan = GANClassifier(epochs=8, batch_size=20, random_state=seed, device="cpu",
                                precision=precision, **SMALL).fit(X, y_semi)
            acc[precision].append(gan.score(X_test, y_test))
    means = {k: float(np.mean(v)) for k, v in acc.items()}
    assert means["reference"] > 0.75, acc
    assert abs(means["float32"] - means["reference"]) < 0.05, acc
    assert abs(means["bfloat16"] - means["float32"]) < 0.03, acc


def test_bench_smoke_run_writes_every_number(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert bench.main(["--tiny", "--iterations", "3", "--repeats", "1", "--in-process",
                       "--bf16", "yes", "--output", str(out)]) == 0
    res = json.loads(out.read_text())
    assert set(res["variants"]) == {"reference", "reference_1thread", "optimised_float32",
                                    "optimised_bfloat16"}
    for v in res["variants"].values():
        assert v["ms_per_iteration"] > 0 and v["s_per_epoch"] > 0
    assert res["variants"]["optimised_float32"]["matmul_peak_gflops"] > 0
    assert "original" not in res  # the original's timing is for paper-sized networks
    assert {"cpu", "cores", "torch", "date"} <= set(res["machine"])
    text = capsys.readouterr().out
    from mrbench.provenance import cpu_description
    # the header names the CPU with its family/model numbers, as the runs' machine.cpu tags do
    assert res["machine"]["cpu_description"] == cpu_description() and any(
        line.startswith("mrbench bench") and cpu_description() in line for line in text.splitlines())
    assert "speed-up" in text
    assert res["bandwidth"]["gb_per_s"] > 0 and res["bf16_path"] in BF16_PATHS
    for dt in ("float32", "bfloat16"):
        r = res["roofline"][dt]
        assert r["floor_ms"] == pytest.approx(r["matmul_ms"] + r["memory_ms"]) and r["times_floor"] > 0
        assert r["times_floor"] == pytest.approx(r["ms_per_iteration"] / r["floor_ms"])
    assert re.search(r"roofline: float32 [0-9.]+x, bfloat16 [0-9.]+x", text)
    for dt in ("float32", "bfloat16"):
        fb = res["fold_batching"][dt]
        assert fb["folds"] == 2 and fb["stacked_ms_per_model_iter"] > 0
    assert "stacked folds: 2 folds as one model" in text


@pytest.mark.parametrize("path, flag, trained", [("none", "auto", False), ("amx", "auto", True),
                                                 ("avx512_bf16", "auto", True), ("amx", "no", False),
                                                 ("none", "yes", True)])
def test_bench_trains_bf16_only_where_the_cpu_has_bf16_matmuls(tmp_path, capsys, monkeypatch, path, flag, trained):
    monkeypatch.setattr(bench, "bf16_path", lambda: path)
    out = tmp_path / "bench.json"
    assert bench.main(["--tiny", "--iterations", "2", "--repeats", "1", "--in-process",
                       "--bf16", flag, "--output", str(out)]) == 0
    res = json.loads(out.read_text())
    text = capsys.readouterr().out
    assert ("optimised_bfloat16" in res["variants"]) is trained
    assert ("bfloat16" in res["roofline"]) is trained and ("bfloat16" in res.get("fold_batching", {})) is trained
    assert re.search(r"roofline: float32 [0-9.]+x, bfloat16 " + ("[0-9.]+x" if trained else "not measured"), text)
    assert ("bfloat16: not trained" in text) is not trained


def test_roofline_bytes_are_counted_from_the_shapes():
    from benchmarks import roofline

    # D 4->3->2, G 1->2->4 with one BN layer (2 parameters per unit), B = 1.
    shape = dict(n_features=4, n_classes=2, disc_hidden=(3,), gen_hidden=(2,), noise_dim=1, batch=1)
    params = roofline.parameter_counts(**shape)
    assert params == {"discriminator": 4 * 3 + 3 + 3 * 2 + 2, "generator": 1 * 2 + 2 + 2 * 4 + 4 + 2 * 2}
    acts = 3 * (3 + 2) + 2 * (3 + 2) + 2 * (2 + 4)
    assert roofline.activation_elements(**shape) == acts
    n = sum(params.values())
    assert roofline.step_bytes("float32", **shape) == n * 32 + 3 * 4 * acts
    assert roofline.step_bytes("bfloat16", **shape) == n * 34 + 3 * 2 * acts
    assert roofline.floor_seconds(2e9, 100.0, 1e9, 10.0) == pytest.approx(0.02 + 0.1)


def test_a_worker_process_reports_its_seconds():
    spec = {"task": "train", "variant": "reference", "shape": flops.TINY, "iterations": 2,
            "device": "cpu", "threads": 1}
    r = workers.run_one(spec)
    assert r["seconds"] > 0 and r["torch_threads"] == 1


def _standin_clone(tmp_path, seconds_per_epoch):
    """A stand-in mr_gan whose epochs take a known time, plus a fixed 'graph build' on every
    call and, on the first, a long 'compile into a cold Theano cache'."""
    clone = tmp_path / "mr-gan"
    clone.mkdir()
    (clone / "mr_gan.py").write_text(
        "import time\n"
        "CALLS = []\n"
        "def mr_gan(X, y, percentlabeled=50, percentunlabeled=None, epochs=100, "
        "trainTestSets=None, verbose=False):\n"
        f"    time.sleep(0.2 + (1.5 if not CALLS else 0) + {seconds_per_epoch} * epochs)\n"
        "    CALLS.append(epochs)\n"
        "    return 0.5\n")
    return clone


def test_the_original_is_timed_per_epoch_in_the_same_run_and_compared_per_model(tmp_path):
    clone = _standin_clone(tmp_path, 0.3)
    timed = original_timing.time_original_epoch(str(clone), sys.executable, extra_epochs=2,
                                                n_features=20)
    assert timed["s_per_epoch"] == pytest.approx(0.3, abs=0.1)  # the build cancels out, the cold cache is not counted
    assert timed["ms_per_iteration"] == pytest.approx(1e3 * timed["s_per_epoch"] / 120)
    assert [c["epochs"] for c in timed["calls"]] == [1, 1, 3]
    timed["ms_per_iteration"] = 72.0
    cmp = original_timing.compare_with_original(
        {"float32_1_process": 0.036, "bfloat16_2_processes": 0.012}, timed)
    assert cmp["original"]["source"] == "measured in this run"
    assert cmp["speedup_vs_original"] == pytest.approx(
        {"float32_1_process": 2.0, "bfloat16_2_processes": 6.0})


def test_without_the_original_no_ratio_is_printed():
    cmp = original_timing.compare_with_original({"float32_1_process": 0.04}, None)
    assert "speedup_vs_original" not in cmp
    assert "not in this run" in cmp["original"]["source"]


def test_bench_refuses_a_wrong_original_before_measuring(tmp_path, capsys):
    with pytest.raises(SystemExit):
        bench.main(["--original", str(tmp_path / "nowhere"), "--iterations", "1"])
    assert "no such folder" in capsys.readouterr().err


def test_parity_sizes_of_the_known_differences():
    from benchmarks import parity

    assert parity.adam_step_ratio(1) == pytest.approx((1.0, 0.9428), abs=1e-3)
    assert parity.adam_step_ratio(120)[0] == pytest.approx(1.371, abs=1e-3)
    assert parity.adam_step_ratio(12000) == pytest.approx((1.0, 1.0), abs=1e-3)
    assert [parity.labeled_tail(p) for p in (1, 4, 8, 16, 100)] == [0, 0, 240, 240, 0]
    assert parity.labeled_tail(100, 7100) == 1100
    lo, hi = parity.interval([0.01, -0.01, 0.02, 0.0])
    assert lo < 0.005 < hi
    assert parity.interval([0.01, -0.01, 0.02, 0.0], ratio=0.2)[0] < lo
