"""The one-pass bf16 update that `benchmarks/fused_update.py` times does today's arithmetic."""
import torch

from benchmarks import fused_update


def test_one_compiled_pass_updates_as_the_three_passes_do(tmp_path):
    torch.manual_seed(0)
    weights = [torch.randn(1, 37, 5), torch.randn(1, 1, 5), torch.randn(300)]
    grads = [(torch.randn_like(w) * 1e-2).to(torch.bfloat16) for w in weights]
    three, one = fused_update.ThreePasses(weights, grads), fused_update.OnePass(weights, grads)
    for _ in range(3):  # bias corrections differ per step
        three(), one()
    assert fused_update.largest_difference(three.weights(), one.weights()) < 1e-6
    for route in (three, one):  # each bf16 copy is its own route's new weight, rounded
        assert all(torch.equal(low, w.to(torch.bfloat16)) for low, w in zip(route.low, route.weights()))
    moved = fused_update.largest_difference(weights, one.weights())
    assert 5e-4 < moved < 2e-3  # three Adam steps of about lr each: the update ran
    assert "no bench record" in fused_update.projection(0.5, tmp_path / "none.json")
