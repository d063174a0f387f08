"""Work per GAN iteration, counted from the layer shapes (the bench's FLOP/s and projections)."""
from __future__ import annotations

PAPER = dict(noise_dim=100, gen_hidden=(500, 500), disc_hidden=(1000, 500, 250, 250, 250),
             batch=50, n_classes=6, n_features=1200, n_rows=6000)
TINY = dict(noise_dim=8, gen_hidden=(16, 16), disc_hidden=(32, 16), batch=10, n_classes=6,
            n_features=40, n_rows=200)


def step_matmuls(n_features, n_classes=6, disc_hidden=PAPER["disc_hidden"],
                 gen_hidden=PAPER["gen_hidden"], noise_dim=100, batch=50, **_):
    """The matmuls one GAN iteration needs, as ``(kind, m, k, n)`` with FLOPs ``2 m k n``.

    kind: 'fwd' ``x[m,k] @ W[k,n]``, 'dgrad' (gradient to a layer's input), 'wgrad' (to its
    weight). D step: G forward on B rows (no grad), D forward on 3B rows (labeled, unlabeled,
    generated), D weight gradients and input gradients of every layer but the first (the data
    needs none). G step: G forward, D forward of B generated and B real rows, gradients back
    through D's hidden layers to the generated rows (no D weight gradients, no logits layer:
    the loss reads the last hidden layer), G weight gradients and input gradients but the first.
    """
    d_w = [int(n_features), *map(int, disc_hidden), int(n_classes)]
    g_w = [int(noise_dim), *map(int, gen_hidden), int(n_features)]
    d_layers = list(zip(d_w[:-1], d_w[1:]))
    g_layers = list(zip(g_w[:-1], g_w[1:]))
    B = int(batch)
    out = []
    # discriminator step
    out += [("fwd", B, a, b) for a, b in g_layers]
    out += [("fwd", 3 * B, a, b) for a, b in d_layers]
    out += [("wgrad", a, 3 * B, b) for a, b in d_layers]
    out += [("dgrad", 3 * B, b, a) for a, b in d_layers[1:]]
    # generator step
    out += [("fwd", B, a, b) for a, b in g_layers]
    out += [("fwd", B, a, b) for a, b in d_layers] * 2
    out += [("dgrad", B, b, a) for a, b in d_layers[:-1]]
    out += [("wgrad", a, B, b) for a, b in g_layers]
    out += [("dgrad", B, b, a) for a, b in g_layers[1:]]
    return out


def flops_per_iteration(**shape) -> float:
    return float(sum(2 * m * k * n for _, m, k, n in step_matmuls(**shape)))


def mlp_flops(n_features, shape=PAPER, batch=20) -> float:
    """One MLP batch: forward, weight gradients, input gradients but the first layer's."""
    w = [n_features, *shape["disc_hidden"], shape["n_classes"]]
    layers = list(zip(w[:-1], w[1:]))
    return float(sum(2 * batch * a * b for a, b in layers) * 2
                 + sum(2 * batch * a * b for a, b in layers[1:]))
