"""The default thread count: idle cores, capped by what the bench measured on this CPU."""
import json

import pytest

from mrbench import threads
from mrbench.cpu import BF16_PATHS, bf16_path, cpu_summary, model_name


def _record(tmp_path, one_ms, two_ms, cpu=None):
    p = tmp_path / "bench.json"
    p.write_text(json.dumps({"machine": {"cpu": cpu or model_name()}, "device": "cpu",
                             "variants": {"optimised_float32": {"ms_per_iteration": one_ms}},
                             "throughput_float32": {"one_process_two_threads_ms_per_iter": two_ms}}))
    return p


def test_a_busy_machine_gets_one_thread_an_idle_one_its_cores(tmp_path):
    none = tmp_path / "missing.json"
    assert threads.choose(cores=2, load=0.1, record=none, env={}).threads == 2
    assert threads.choose(cores=2, load=1.9, record=none, env={}).threads == 1
    assert threads.choose(cores=2, load=7.0, record=none, env={}).threads == 1  # never zero
    assert threads.choose(cores=16, load=4.0, record=none, env={}).threads == 12


def test_the_bench_caps_threads_when_a_second_one_did_not_help(tmp_path):
    useless = _record(tmp_path, one_ms=30.0, two_ms=29.0)
    c = threads.choose(cores=2, load=0.0, record=useless, env={})
    assert c.threads == 1 and "second thread gave 1.03x" in c.why
    useful = _record(tmp_path, one_ms=30.0, two_ms=18.0)
    assert threads.choose(cores=2, load=0.0, record=useful, env={}).threads == 2
    other = _record(tmp_path, one_ms=30.0, two_ms=29.0, cpu="Some Other CPU")
    c = threads.choose(cores=2, load=0.0, record=other, env={})
    assert c.threads == 2 and "another machine" in c.why


@pytest.mark.parametrize("cpu_flags, path", [({"avx512f", "avx512_bf16", "amx_bf16", "amx_tile"}, "amx"),
                                             ({"avx512f", "avx512_bf16"}, "avx512_bf16"),
                                             ({"avx2", "fma"}, "none"), (set(), "none")])
def test_cpu_path_is_read_from_the_flags(monkeypatch, cpu_flags, path):
    import mrbench.cpu as cpu

    monkeypatch.setattr(cpu, "_cpuinfo", lambda: ("Some CPU", frozenset(cpu_flags)))
    assert bf16_path() == path and path in BF16_PATHS
    assert cpu_summary() == f"Some CPU [{path}]"


def test_omp_num_threads_is_taken_as_given(tmp_path):
    c = threads.choose(cores=16, load=0.0, record=tmp_path / "none.json", env={"OMP_NUM_THREADS": "3"})
    assert c.threads == 3 and "OMP_NUM_THREADS" in c.why


def test_stacked_folds_on_cpu_only_where_the_bench_measured_a_gain(tmp_path):
    from mrbench import bench_record

    p = tmp_path / "bench.json"
    rec = {"machine": {"cpu": model_name()}, "device": "cpu",
           "fold_batching": {"bfloat16": {"single_ms_per_iter": 30.0, "stacked_ms_per_model_iter": 25.0},
                             "float32": {"single_ms_per_iter": 30.0, "stacked_ms_per_model_iter": 29.5}}}
    p.write_text(json.dumps(rec))
    assert bench_record.stacking_pays("bfloat16", p)[0]
    assert not bench_record.stacking_pays("float32", p)[0]
    assert not bench_record.stacking_pays("float32", tmp_path / "none.json")[0]
