"""The files a finished grid point leaves beside its metrics: config, folds, predictions,
confusion matrix (CSV and picture). Written to a folder; the store uploads them."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf
from sklearn.metrics import confusion_matrix

from mrbench.evaluation import FoldRecord


def write(folder: Path, cfg: DictConfig, title: str, records: list[FoldRecord], y: np.ndarray,
          groups: np.ndarray, picture: bool = True) -> list[Path]:
    """Write the artifacts of one grid point into `folder`; return their paths. The picture is
    for people browsing MLflow (the report reads the CSVs); drawing it is most of the cost, so a
    caller writing hundreds of synthetic runs may leave it out."""
    from mrbench.data.materials import MATERIALS

    folder = Path(folder)
    (folder / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    pd.DataFrame([r.summary() for r in records]).to_csv(folder / "folds.csv", index=False)
    paths = [folder / "config.yaml", folder / "folds.csv"]
    with_preds = [r for r in records if r.predictions is not None]
    if not with_preds:  # models that report only an accuracy (the original code)
        return paths
    preds = pd.DataFrame([{"fold": r.fold, "row": int(i), "object": str(groups[i]), "y_true": int(y[i]),
                           "y_pred": int(p)} for r in with_preds for i, p in zip(r.test_rows, r.predictions)])
    preds.to_csv(folder / "predictions.csv", index=False)
    n_classes = int(y.max()) + 1
    names = list(MATERIALS)[:n_classes]
    cm = confusion_matrix(preds.y_true, preds.y_pred, labels=list(range(n_classes)))
    pd.DataFrame(cm, index=names, columns=names).to_csv(folder / "confusion.csv")
    tables = [*paths, folder / "predictions.csv", folder / "confusion.csv"]
    if not picture:
        return tables
    import matplotlib.pyplot as plt

    from mrbench.plots import confusion_figure

    fig = confusion_figure(cm, names, title=title)
    fig.savefig(folder / "confusion.png", dpi=100, bbox_inches="tight")
    plt.close(fig)
    return [*tables, folder / "confusion.png"]
