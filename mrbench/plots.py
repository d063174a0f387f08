"""Small matplotlib figures shared by the runner and the report (Agg backend, no display)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def confusion_figure(cm: np.ndarray, names: list[str], title: str = ""):
    """Confusion matrix with counts, for a run's artifacts. Rows of materials never tested
    (leave-one-object-out with capped folds) are left out and said so: an all-zero row would
    read as 0 % accuracy."""
    cm = np.asarray(cm)
    tested = cm.sum(axis=1) > 0
    rows = cm[tested]
    fig, ax = plt.subplots(figsize=(5.2, 1.6 + 0.5 * max(len(rows), 1)))
    ax.imshow(rows, cmap="Blues", aspect="auto", vmin=0, vmax=max(int(rows.max()) if rows.size else 1, 1))
    for (i, j), v in np.ndenumerate(rows):
        ax.text(j, i, f"{int(v)}", ha="center", va="center", fontsize=8,
                color="white" if v > 0.6 * rows.max() else "black")
    ax.set_xticks(range(len(names)), names, rotation=35, ha="right", fontsize=8)
    ax.set_yticks(range(len(rows)), [n for n, t in zip(names, tested) if t], fontsize=8)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    if not tested.all():
        title = f"{title}\n{int(tested.sum())} of {len(names)} materials tested (others: no row)".strip()
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig
