# The authors' own mr_gan (Keras 2.0.9 + Theano), run unmodified from YOUR clone of
# Healthcare-Robotics/mr-gan (not bundled: it has no licence). Set model.original=/path/to/mr-gan
# or $MRBENCH_ORIGINAL; `make original-env` builds the Python 2.7 environment it needs.
# Their code scales the fold and picks int(10 x labeled_pct) labeled rows per material itself.
_target_: mrbench.original.models.OriginalGAN
original: null
epochs: 100
percentunlabeled: null
python: null
timeout: 7200.0
threads: null
