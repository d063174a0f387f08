"""The C noise kernel: N(0, std^2) exactly as torch.randn's (in distribution), reproducible,
bf16-exact, gradient-transparent, and a clean fallback when it cannot be built."""

import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch
from scipy import stats

from mrbench import fast_noise
from mrbench.nets import GaussianNoise

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler here")


def _draw(n, std=1.0, seed=0, dtype=torch.float32):
    g = torch.Generator().manual_seed(seed)
    return fast_noise.add_gaussian_noise(torch.zeros(n, dtype=dtype), std, g)


@needs_cc
def test_kernel_builds_on_this_machine():
    status = fast_noise.kernel_status()
    assert status["available"], status
    assert status["library"].endswith(".so")


@needs_cc
def test_loading_the_kernel_leaves_denormals_alone():
    """A library linked with -ffast-math would switch on flush-to-zero for the whole process."""
    code = ("import torch; from mrbench import fast_noise as f; assert f.kernel_available(); "
            "print((torch.tensor([1e-40]) * 1.0).item())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout) > 0


@needs_cc
def test_values_are_standard_normal():
    z = _draw(2_000_000).double().numpy()
    se = 1 / np.sqrt(len(z))
    assert abs(z.mean()) < 5 * se
    assert abs(z.std() - 1) < 0.003
    assert abs(stats.skew(z)) < 0.01 and abs(stats.kurtosis(z)) < 0.02
    assert stats.kstest(z, "norm").pvalue > 1e-3
    # tails: P(|z| > 3) = 0.0027
    assert abs((np.abs(z) > 3).mean() - 0.0026998) < 0.0003
    for lag in (1, 16, 32, 64):  # neighbours within and across the kernel's blocks
        assert abs(np.corrcoef(z[:-lag], z[lag:])[0, 1]) < 0.005


@needs_cc
def test_std_scales_and_streams_differ_between_calls():
    g = torch.Generator().manual_seed(3)
    a = fast_noise.add_gaussian_noise(torch.zeros(200_000), 0.3, g)
    b = fast_noise.add_gaussian_noise(torch.zeros(200_000), 0.3, g)
    assert float(a.std()) == pytest.approx(0.3, rel=0.01)
    assert abs(np.corrcoef(a.numpy(), b.numpy())[0, 1]) < 0.01


@needs_cc
def test_same_seed_same_noise_other_seed_other_noise():
    assert torch.equal(_draw(10_001, seed=5), _draw(10_001, seed=5))
    assert not torch.equal(_draw(10_001, seed=5), _draw(10_001, seed=6))


@needs_cc
def test_bfloat16_is_the_float32_result_rounded():
    x = torch.randn(3, 50, 333).bfloat16()
    out16 = fast_noise.add_gaussian_noise(x, 0.5, torch.Generator().manual_seed(1))
    out32 = fast_noise.add_gaussian_noise(x.float(), 0.5, torch.Generator().manual_seed(1))
    assert out16.dtype == torch.bfloat16
    assert torch.equal(out16, out32.to(torch.bfloat16))


@needs_cc
def test_gradient_passes_through_and_strided_input_works():
    x = torch.randn(40, 30, requires_grad=True)
    out = fast_noise.add_gaussian_noise(x.t(), 0.5, torch.Generator().manual_seed(0))
    assert out.shape == (30, 40)
    (out * 2).sum().backward()
    assert torch.equal(x.grad, torch.full_like(x, 2.0))


def test_noise_layer_is_identity_at_inference_and_noisy_in_training():
    layer = GaussianNoise(0.5)
    x = torch.zeros(1, 100, 64)
    assert layer.eval()(x) is x
    assert float(layer.train()(x, torch.Generator().manual_seed(0)).std()) == pytest.approx(0.5, rel=0.05)


def test_disabled_kernel_falls_back_to_torch_randn():
    code = ("import torch; from mrbench import fast_noise as f; "
            "z = f.add_gaussian_noise(torch.zeros(100000), 2.0, torch.Generator().manual_seed(0)); "
            "s = f.kernel_status(); assert not s['available'] and 'MRBENCH_FAST_NOISE' in "
            "s['reason'], s; assert abs(float(z.std()) - 2) < 0.05; print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**__import__("os").environ, "MRBENCH_FAST_NOISE": "0"})
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_a_failing_compiler_warns_once_and_falls_back(monkeypatch, tmp_path):
    monkeypatch.setenv("CC", "false")
    monkeypatch.setenv("MRBENCH_KERNEL_DIR", str(tmp_path))
    fast_noise._library.cache_clear()
    try:
        with pytest.warns(RuntimeWarning, match="gcc") as caught:
            assert not fast_noise.kernel_available()
            assert not fast_noise.kernel_available()  # decided once per process
        assert len(caught) == 1 and "MRBENCH_KERNEL_DIR" in str(caught[0].message)
        z = fast_noise.add_gaussian_noise(torch.zeros(50_000), 1.0, torch.Generator().manual_seed(0))
        assert float(z.std()) == pytest.approx(1.0, rel=0.03)
        assert "could not build" in fast_noise.kernel_status()["reason"]
        assert not list(tmp_path.glob("*.tmp*"))  # no half-written library or object left
    finally:
        monkeypatch.undo()
        fast_noise._status.update(available=False, reason="not loaded yet", library=None)
        fast_noise._library.cache_clear()
        fast_noise._library()


def test_fallback_rounds_bf16_once_like_the_kernel(monkeypatch):
    monkeypatch.setattr(fast_noise, "_library", lambda: None)
    x = torch.randn(4, 300).bfloat16()
    out = fast_noise.add_gaussian_noise(x, 0.5, torch.Generator().manual_seed(2))
    noise = torch.randn(x.shape, generator=torch.Generator().manual_seed(2))
    assert out.dtype == torch.bfloat16
    assert torch.equal(out, torch.add(x.float(), noise, alpha=0.5).to(torch.bfloat16))


@needs_cc
def test_a_damaged_cached_kernel_is_rebuilt(monkeypatch, tmp_path):
    monkeypatch.setenv("MRBENCH_KERNEL_DIR", str(tmp_path))
    fast_noise._library.cache_clear()
    try:
        target = fast_noise._target(fast_noise._compiler())
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(b"not a shared library")  # e.g. a disk that filled up
        assert fast_noise.kernel_available()
        assert target.read_bytes()[:4] == b"\x7fELF"
    finally:
        monkeypatch.undo()
        fast_noise._library.cache_clear()
        fast_noise._library()
