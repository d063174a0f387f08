"""The study's cells: a fixed, documented set covering every feature size, labeled fraction
range, protocol and table-6 pool extreme the paper's tables use.

A unit of work is one model trained on one fold of one cell with one seed; a cell has
`SEEDS x FOLDS` units per model. Folds are the first `len(FOLDS)` of the profile-style
evenly spaced subset (`protocols.choose_fold_subset`), so leave-one-object-out units hold out
objects of different materials.
"""
from __future__ import annotations

from dataclasses import dataclass

SEEDS = (0, 1)
FOLDS = (0, 1)          # positions in the evenly spaced subset of MAX_FOLDS folds
MAX_FOLDS = 6  # as the `quick` profile's subsets (one held-out object per material under LOO)


@dataclass(frozen=True)
class Cell:
    name: str
    what: str                 # which table cells it stands for
    overrides: tuple[str, ...]
    features: int             # feature count (checked against the data when it runs)
    models: tuple[str, ...] = ("gan", "mlp")


CELLS: tuple[Cell, ...] = (  # cheapest first, so an interrupted study has whole cells
    Cell("ft_kfold_4", "force+temperature, 6-fold, 4 % labeled (tables 1, 2; the headline cell)",
         ("modality=force_temperature", "protocol=kfold", "labeled_pct=4"), 1200),
    Cell("ft_loo_4", "force+temperature, leave-one-object-out, 4 % labeled (tables 3, 4)",
         ("modality=force_temperature", "protocol=loo", "labeled_pct=4"), 1200),
    Cell("ft_pool_0", "table 6, force+temperature, 40 labeled per material, no further unlabeled rows",
         ("+experiment=table6", "modality=force_temperature", "unlabeled_per_class=0"), 1200, ("gan",)),
    Cell("ft_pool_960", "table 6, force+temperature, 40 labeled + 960 unlabeled per material",
         ("+experiment=table6", "modality=force_temperature", "unlabeled_per_class=960"), 1200, ("gan",)),
    Cell("ft_kfold_100", "force+temperature, 6-fold, fully labeled (tables 1, 2, 5)",
         ("modality=force_temperature", "protocol=kfold", "labeled_pct=100"), 1200),
    Cell("mic_kfold_2", "microphone, 6-fold, 2 % labeled (table 1)",
         ("modality=contact_mic", "protocol=kfold", "labeled_pct=2"), 2432),
    Cell("all_kfold_4", "all three modalities, 6-fold, 4 % labeled (tables 1, 2)",
         ("modality=force_temperature_contact_mic", "protocol=kfold", "labeled_pct=4"), 3632),
    Cell("all_kfold_50", "all three modalities, 6-fold, 50 % labeled (tables 1, 2)",
         ("modality=force_temperature_contact_mic", "protocol=kfold", "labeled_pct=50"), 3632),
    Cell("mic1s_kfold_100", "microphone 1 s window (12,032 features), fully labeled (table 5)",
         ("+experiment=table5", "modality=contact_mic", "window_step=0"), 12032),
)
# Table 6 cells train the GAN only: the supervised MLP sees the same 40 labeled per material
# whatever the pool, i.e. exactly cell ft_kfold_4.


@dataclass(frozen=True)
class Unit:
    cell: Cell
    model: str
    seed: int
    fold: int

    @property
    def name(self) -> str:
        return f"{self.cell.name}__{self.model}__seed{self.seed}__fold{self.fold}"


def units(cells=CELLS, models: tuple[str, ...] = ("gan", "mlp")) -> list[Unit]:
    """Cell by cell in CELLS' order (most informative first), the cheap MLP after each GAN."""
    return [Unit(c, m, s, f) for c in cells for m in c.models if m in models for s in SEEDS for f in FOLDS]


def by_name(names: list[str] | None) -> tuple[Cell, ...]:
    if not names:
        return CELLS
    known = {c.name: c for c in CELLS}
    bad = [n for n in names if n not in known]
    if bad:
        raise SystemExit(f"mrbench.convergence: unknown cell(s) {', '.join(bad)}; known: {', '.join(known)}")
    return tuple(known[n] for n in names)
