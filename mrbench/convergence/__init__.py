"""The convergence study: held-out accuracy after every epoch, up to the paper's budget.

`python -m mrbench.convergence run` trains the GAN and the MLP on a fixed set of cells
(`cells.CELLS`) and records each model's per-epoch test accuracy; `report` draws the curves
and the thresholds; `check` tests the `quick` profile's budget against the recorded study.
"""
