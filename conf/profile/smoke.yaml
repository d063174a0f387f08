# @package _global_
# Seconds per grid point, for tests: tiny simulated data, tiny networks, one epoch.
profile:
  name: smoke
  max_folds:
    kfold6: 2
    loo: 2
  estimator_params:
    epochs: 1
    batch_size: 10
    disc_hidden: [32, 16]
    gen_hidden: [16, 16]
    hidden: [32, 16]
    n_estimators: 10
data:
  objects_per_material: 2
  touches_per_object: 6
