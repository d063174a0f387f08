"""Child side of the driver: one call of one of the authors' functions on one fold.

Runs under the authors' Python 2.7 (and, in the tests, under Python 3 against a stand-in), so
it is written for both. It imports their module from their clone, hands it the fold's arrays
read from .npy files, and prints one line ``MRBENCH_RESULT {json}``: their return value (the
fold's test error) and the seconds the call took. Nothing of theirs is copied or changed.

    python call_original.py CLONE MODULE FUNCTION FOLD_DIR KWARGS_JSON [SEED]
"""
from __future__ import print_function

import json
import os
import sys
import time

PREFIX = "MRBENCH_RESULT "


def main(argv):
    clone, module, function, fold_dir, kwargs = argv[1:6]
    seed = int(argv[6]) if len(argv) > 6 and argv[6] != "none" else None
    import numpy as np

    arrays = [np.load(os.path.join(fold_dir, name + ".npy"))
              for name in ("X_train", "X_test", "y_train", "y_test")]
    kwargs = json.loads(kwargs)
    # Their functions re-seed numpy from numpy's own generator: seeding it first makes a
    # call depend on `seed` (weights, noise streams and labeled selection all draw from it).
    if seed is not None:
        np.random.seed(seed)
    sys.path.insert(0, clone)
    os.chdir(clone)  # their dataset() reads data_processed/ relative to the clone
    t0 = time.time()
    mod = __import__(module)
    t_import = time.time() - t0
    runs = []
    for epochs in kwargs.pop("_epochs_each", [None]):
        call = dict(kwargs)
        if epochs is not None:
            call["epochs"] = epochs
        t0 = time.time()
        error = getattr(mod, function)(None, None, trainTestSets=arrays, **call)
        runs.append({"epochs": epochs, "error": float(error), "seconds": time.time() - t0})
    out = dict(runs[-1], import_seconds=t_import, runs=runs, python=sys.version.split()[0])
    print(PREFIX + json.dumps(out))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
