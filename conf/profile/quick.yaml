# @package _global_
# The same grid on the full data with smaller budgets: 2 of the 6 folds, 6 of the 72
# leave-one-object-out folds (one held-out object per material), one GAN epoch (120
# iterations instead of 12,000) and 5 MLP epochs. Indicative numbers, not the paper's protocol.
# `model_params.<model>` sets those parameters of that model only (by name, top level).
profile:
  name: quick
  cap_unlabeled_pool: false
  max_folds:
    kfold6: 2
    loo: 6
  model_params:
    gan:
      epochs: 1
    original_gan:
      epochs: 1
    mlp:
      epochs: 5
