"""Running the authors' own code (Healthcare-Robotics/mr-gan) from the user's clone, unmodified.

``models``: the grid entries (``OriginalGAN``, ``OriginalSVM``, ``OriginalMLP``); ``driver``:
the fold hand-over to their Python 2.7 process; ``locate``: the clone, the interpreter, the
Theano settings; ``call_original.py``: the child script; ``setup_env.sh``: ``make original-env``.
"""
