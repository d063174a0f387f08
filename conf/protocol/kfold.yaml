# Stratified 6-fold cross-validation (StratifiedKFold, shuffled with the run's seed).
name: kfold6
max_folds: null   # evaluate only this many evenly spaced folds (profiles set it)
