# @package _global_
# Seconds per grid point, for tests: tiny simulated data, tiny networks, one epoch.
# `model_params.<model>` sets those parameters of that model only (by name, top level).
profile:
  name: smoke
  cap_unlabeled_pool: true  # table 6: pools larger than the tiny fold become the whole fold (noted in the report)
  max_folds:
    kfold6: 2
    loo: 2
  model_params:
    gan:
      epochs: 1
      batch_size: 10
      disc_hidden: [32, 16]
      gen_hidden: [16, 16]
    original_gan:
      epochs: 1
    mlp:
      epochs: 1
      batch_size: 10
      hidden: [32, 16]
    random_forest:
      n_estimators: 10
data:
  objects_per_material: 2
  touches_per_object: 6
