# The authors' own mr_svm (scikit-learn 0.19.1: SVC rbf, C = 1, gamma 'auto'), run unmodified
# from YOUR clone of mr-gan: model.original=/path/to/mr-gan or $MRBENCH_ORIGINAL;
# `make original-env` builds its Python 2.7 environment.
_target_: mrbench.original.models.OriginalSVM
original: null
python: null
timeout: 3600.0
threads: null
