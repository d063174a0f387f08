# @package _global_
# The same grid on the full data with smaller budgets: 2 of the 6 folds, 6 of the 72
# leave-one-object-out folds (one held-out object per material), one GAN epoch (120
# iterations instead of 12,000) and 5 MLP epochs. Indicative numbers, not the paper's protocol.
# On this 2-core machine the six tables take about the time quoted in the README
# (`make tables` runs it with two single-thread worker processes).
profile:
  name: quick
  max_folds:
    kfold6: 2
    loo: 6
  estimator_params:
    epochs: 1
  model_params:
    mlp:
      epochs: 5
