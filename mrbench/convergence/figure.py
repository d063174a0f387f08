"""Accuracy against epoch, one line per cell, the epoch-100 level dotted, the budget marked."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from mrbench.convergence.analysis import curves, reference  # noqa: E402


def draw(df, budgets: dict[str, int | None], path: Path, title: str) -> Path:
    c = curves(df)
    models = [m for m in ("gan", "mlp") if m in set(c["model"])]
    fig, axes = plt.subplots(1, len(models), figsize=(7 * len(models), 5), squeeze=False)
    for ax, model in zip(axes[0], models):
        for i, (cell, g) in enumerate(c[c["model"] == model].groupby("cell", sort=False)):
            g = g.sort_values("epoch")
            colour = f"C{i % 10}"
            ax.plot(g["epoch"], g["mean"], color=colour, lw=1.4, label=f"{cell} ({int(g['units'].max())} units)")
            ax.axhline(reference(g["mean"].to_numpy()), color=colour, ls=":", lw=1)
        b = budgets.get(model)
        if b:
            ax.axvline(b, color="k", ls="--", lw=1)
            ax.text(b, ax.get_ylim()[1], f"quick: {b} epochs ", va="top", ha="right", fontsize=9)
        ax.set_xlabel("epoch")
        ax.set_ylabel("test accuracy (%), mean over seeds x folds")
        ax.set_title(f"{model.upper()}: dotted = each cell's epoch-100 level (mean of epochs 96-100)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
