# The authors' own mr_nn (their supervised Keras network, 100 epochs fixed in their code), run
# unmodified from YOUR clone of mr-gan: model.original=/path/to/mr-gan or $MRBENCH_ORIGINAL;
# `make original-env` builds its Python 2.7 environment.
_target_: mrbench.original.models.OriginalMLP
original: null
python: null
timeout: 7200.0
threads: null
