# @package _global_
# The same grid on the full data with smaller budgets, sized for all six tables in about
# 20 minutes on 2 cores: fewer folds evaluated and fewer epochs.
profile:
  name: quick
  max_folds:
    kfold6: 2
    loo: 6
  estimator_params:
    epochs: 4
