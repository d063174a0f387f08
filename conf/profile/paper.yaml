# @package _global_
# The paper's protocol exactly: every fold, the models' own defaults (100 epochs).
profile:
  name: paper
  cap_unlabeled_pool: false
  max_folds:
    kfold6: null
    loo: null
  model_params: {}
