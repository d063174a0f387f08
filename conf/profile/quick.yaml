# @package _global_
# The same grid on the full data with budgets chosen by the convergence study, not by the clock:
# `python -m mrbench.convergence check` reads docs/convergence/convergence.csv (the study's
# own per-epoch numbers) and passes only if every study cell, at these epochs, is within 1.5
# points of its epoch-100 level.
# Chosen 2026-12-18 from that CSV and confirmed the same day on the complete study (sha256
# 9b250e595cab..., all 64 units: 40 trained on an Intel Xeon, MLflow run
# 7c92b409cb374a2aaed0657478ec8ee1, commit 40f1013; 24 (all_kfold_4, all_kfold_50, mic1s_kfold_100)
# on an AMD EPYC, MLflow run d13bb87723914982b1575926514b0e9b, commits 202757b, 20a7091 and
# 6f66490; both of experiment mrbench-convergence on the machine that ran them). The GAN budget is
# set by ft_loo_4 (95; mic1s_kfold_100 sits 1.41 points below its level there, inside the
# tolerance); the MLP's, 98, by mic1s_kfold_100 and ft_loo_4 together (it was 85 before that cell ran).
# Folds are cut before epochs: 3 of the 6 folds (3 is the fewest a verdict accepts) and 6 of
# the 72 leave-one-object-out folds (one held-out object per material).
# The GAN's precision is `auto` (bfloat16 where the CPU has bf16 matmuls, float32 elsewhere) since
# the bf16 study (`python -m benchmarks.precision_study compare`, finished 2026-12-22 on an AMD
# EPYC Zen 4; its 16 points in docs/results/precision_check-quick-simulated/): 4 cells of table 1
# x 6 folds x 2 seeds at these epochs, bf16 - float32 = -0.07 points over 48 paired folds, plain
# 95 % interval -0.48 to +0.33, inside +-1; `... precision_study check` keeps this file to it.
# `make tables` trains the points still missing in the published points' precision (float32),
# so those are reused (PRECISION=auto: this CPU's own).
# `model_params.<model>` sets those parameters of that model only (by name, top level).
profile:
  name: quick
  cap_unlabeled_pool: false
  max_folds:
    kfold6: 3
    loo: 6
  model_params:
    gan:
      epochs: 95
      precision: auto
    original_gan:
      epochs: 95
    mlp:
      epochs: 98
