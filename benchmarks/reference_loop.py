"""The reference loop: the paper's GAN step transcribed literally in PyTorch (a test oracle).

One model, float32, eager, ``nn.Linear``, plain per-tensor Adam, three discriminator passes;
the loss functions are ``mrbench.gan``'s, so against ``GANClassifier`` only the engineering
differs. The bench times it; ``tests/test_bench.py`` checks that the optimised path matches its
accuracy on the same data and seeds.
"""
from __future__ import annotations

import math
import time

import numpy as np

from benchmarks.flops import PAPER


def _reference_nets(n_features, n_classes, disc_hidden, gen_hidden, noise_dim):
    """nn.Linear networks as the paper gives them (Keras defaults: Glorot-uniform, zero bias)."""
    import torch
    from torch import nn

    class Noise(nn.Module):
        def __init__(self, std):
            super().__init__()
            self.std = std

        def forward(self, x):
            return x + self.std * torch.randn_like(x) if self.training else x

    body, width = [Noise(0.3)], n_features
    for i, h in enumerate(disc_hidden):
        body += [nn.Linear(width, h), nn.ReLU()]
        if i < len(disc_hidden) - 1:
            body.append(Noise(0.5))
        width = h
    d_body, d_head = nn.Sequential(*body), nn.Linear(width, n_classes)
    layers, width = [], noise_dim
    for i, h in enumerate(gen_hidden):
        layers += [nn.Linear(width, h), nn.Softplus()]
        if i == 0:
            layers.append(nn.BatchNorm1d(h, eps=2e-5, momentum=0.1))
        width = h
    gen = nn.Sequential(*layers, nn.Linear(width, n_features))
    for m in [*d_body, d_head, *gen]:
        if isinstance(m, nn.Linear):
            nn.init.xavier_uniform_(m.weight)
            nn.init.zeros_(m.bias)
    return d_body, d_head, gen


def reference_fit(X, y_semi, *, epochs=1, iterations=None, seed=0, batch=50, noise_dim=100,
                  gen_hidden=PAPER["gen_hidden"], disc_hidden=PAPER["disc_hidden"],
                  device="cpu", timings=None):
    """The paper's training, transcribed literally: returns ``predict(X_new) -> class codes``.

    Labels in ``y_semi`` are 0..K-1 or -1 (unlabeled; every row is unlabeled data). Each
    iteration: a labeled batch (the labeled set re-permuted and repeated to fill the epoch),
    an unlabeled batch for D, another for G; D sees the three batches in three forward passes;
    the G step is a plain ``backward()``. ``timings`` (a list) receives seconds per epoch.
    """
    import torch

    from mrbench.gan import discriminator_loss, feature_matching_loss

    torch.manual_seed(seed)
    rs = np.random.RandomState(seed)
    dev = torch.device(device)
    X_t = torch.as_tensor(np.asarray(X, np.float32), device=dev)
    y_semi = np.asarray(y_semi)
    lab = np.flatnonzero(y_semi >= 0)
    y_t = torch.as_tensor(y_semi, device=dev)
    n_classes = int(y_semi.max()) + 1
    d_body, d_head, gen = (m.to(dev) for m in _reference_nets(
        X_t.shape[1], n_classes, disc_hidden, gen_hidden, noise_dim))
    d_params = [*d_body.parameters(), *d_head.parameters()]
    d_opt = torch.optim.Adam(d_params, lr=6e-4, betas=(0.5, 0.999), foreach=False, fused=False)
    g_opt = torch.optim.Adam(gen.parameters(), lr=6e-4, betas=(0.5, 0.999),
                             foreach=False, fused=False)
    n = len(X_t)
    iters = int(iterations or max(1, n // batch))

    def disc(x):
        h = d_body(x)
        return d_head(h), h

    for _ in range(int(epochs)):
        t0 = time.perf_counter()
        reps = math.ceil(iters * batch / len(lab))
        lab_order = np.concatenate([rs.permutation(lab) for _ in range(reps)])
        reps_u = math.ceil(iters * batch / n)
        unl_d = np.concatenate([rs.permutation(n) for _ in range(reps_u)])
        unl_g = np.concatenate([rs.permutation(n) for _ in range(reps_u)])
        for t in range(iters):
            s = slice(t * batch, (t + 1) * batch)
            i_lab = torch.as_tensor(lab_order[s], device=dev)
            x_lab, y_lab = X_t[i_lab], y_t[i_lab]
            x_unl = X_t[torch.as_tensor(unl_d[s], device=dev)]
            fake = gen(torch.randn(batch, noise_dim, device=dev)).detach()
            l_lab, _ = disc(x_lab)
            l_unl, _ = disc(x_unl)
            l_fake, _ = disc(fake)
            d_loss, _, _ = discriminator_loss(l_lab[None], y_lab[None], l_unl[None], l_fake[None])
            d_opt.zero_grad()
            d_loss.sum().backward()
            d_opt.step()
            x_g = X_t[torch.as_tensor(unl_g[s], device=dev)]
            _, f_fake = disc(gen(torch.randn(batch, noise_dim, device=dev)))
            _, f_real = disc(x_g)
            g_loss = feature_matching_loss(f_fake[None], f_real.detach()[None])
            g_opt.zero_grad()
            g_loss.sum().backward()
            g_opt.step()
        if dev.type == "cuda":
            torch.cuda.synchronize()
        if timings is not None:
            timings.append(time.perf_counter() - t0)

    d_body.eval()
    d_head.eval()

    def predict(X_new):
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(X_new, np.float32), device=dev)
            return disc(x)[0].argmax(-1).cpu().numpy()

    return predict
