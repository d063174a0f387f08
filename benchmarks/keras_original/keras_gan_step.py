#!/usr/bin/env python
"""Time the original-style semi-supervised GAN training iteration in Keras 2.0.9 + Theano.

What this is
    A transcription, written from the facts in docs/PROTOCOL.md, of the
    structure the paper's authors used (Keras 2.0.9, Theano backend): the generator
    and the discriminator are Keras functional ``Model``s; the losses are built on
    ``K.placeholder`` inputs by calling the models on them; one ``Adam(lr=6e-4,
    beta_1=0.5)`` object produces the update lists of both networks through
    ``get_updates``; each network has one compiled ``K.function`` that takes the
    learning phase as its first input (1 = training, so GaussianNoise and the
    BatchNormalization batch statistics are active) and applies only the
    optimizer's updates (the BatchNormalization moving averages are not part of
    the update list, as in the original's structure). Per iteration: one
    discriminator call (labeled batch + unlabeled batch + fresh noise batch), then
    one generator call (a second, independently permuted unlabeled batch + fresh
    noise batch). Per epoch, before the iterations, the labeled set is re-permuted
    and repeated to fill the epoch and the unlabeled training set is permuted three
    times, as in the original. Inputs are float64 NumPy arrays (as StandardScaler
    gives), downcast by Keras' Theano function (allow_input_downcast=True).
    This is not the authors' unmodified script.

Data
    Synthetic standard-normal X (n_train x features, float64) with 6 balanced
    classes; 100 % labeled by default (timing does not depend on it).

Timing
    One warm-up epoch (compilation happens before it and is reported separately)
    is excluded; then ``--repeats`` timed epochs of ``--iterations`` iterations
    (default floor(n_train / 50) = 120). Each repeat's time includes the per-epoch
    permutations, the batch slicing and the noise drawing (np.random.normal), i.e.
    the whole training loop body of one epoch; the per-epoch test pass of the
    original is timed separately (``test_pass_s``) and not included.

Python 3.11 compatibility patches (applied at import time, in this process only)
    1. ``collections.Iterable`` / ``Mapping`` / ``MutableMapping`` / ``Sequence`` /
       ``Callable`` aliased to ``collections.abc`` (Keras 2.0.9 imports
       ``from collections import Iterable``; removed in Python 3.10).
    2. ``warnings`` filter for NumPy DeprecationWarnings (Theano 1.0.5 uses
       ``np.bool`` etc., deprecated-but-present in NumPy 1.23.5).
    3. ``import theano.ifelse`` before Keras: Keras 2.0.9's Theano backend calls
       ``theano.ifelse.ifelse`` (BatchNormalization's train/test switch) without
       importing the submodule; Theano 1.0.5 no longer imports it as a side effect.
    No file of Keras or Theano is modified.

Environment set by this script if not already set (before importing Theano)
    KERAS_BACKEND=theano
    OMP_NUM_THREADS=<nproc>, OPENBLAS_NUM_THREADS=<nproc>  (all cores, as the original)
    THEANO_FLAGS default: floatX=float32,blas.ldflags=-lopenblas  (Debian's
    libopenblas-dev, pthread variant). Override by exporting THEANO_FLAGS.
"""
from __future__ import print_function

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import time
import warnings

NPROC = os.cpu_count() or 1
os.environ.setdefault("KERAS_BACKEND", "theano")
os.environ.setdefault("OMP_NUM_THREADS", str(NPROC))
os.environ.setdefault("OPENBLAS_NUM_THREADS", os.environ["OMP_NUM_THREADS"])
os.environ.setdefault("THEANO_FLAGS", "floatX=float32,blas.ldflags=-lopenblas")

# --- patch 1: collections ABC aliases removed in Python 3.10 -----------------
import collections
import collections.abc

for _name in ("Iterable", "Mapping", "MutableMapping", "Sequence", "Callable"):
    if not hasattr(collections, _name):
        setattr(collections, _name, getattr(collections.abc, _name))

# --- patch 2: silence NumPy alias deprecation warnings from Theano ------------
warnings.filterwarnings("ignore", category=DeprecationWarning)
warnings.filterwarnings("ignore", category=FutureWarning)

import numpy as np  # noqa: E402
import scipy  # noqa: E402
import theano  # noqa: E402
import theano.ifelse  # noqa: E402,F401  (patch 3, see docstring)
import keras  # noqa: E402
from keras import backend as K  # noqa: E402
from keras.layers import Dense, GaussianNoise, Input  # noqa: E402
from keras.layers.normalization import BatchNormalization  # noqa: E402
from keras.models import Model  # noqa: E402
from keras.optimizers import Adam  # noqa: E402

N_CLASSES = 6
NOISE_SIZE = 100
BATCH = 50


def build(n_features):
    """Build the two models and the two compiled training functions."""
    # Generator: 100-d N(0,1) -> 500 softplus -> BN -> 500 softplus -> linear
    g_in = Input(shape=(NOISE_SIZE,))
    h = Dense(500, activation="softplus")(g_in)
    h = BatchNormalization(epsilon=2e-5, momentum=0.9)(h)
    h = Dense(500, activation="softplus")(h)
    g_out = Dense(n_features)(h)
    generator = Model(inputs=g_in, outputs=g_out)

    # Discriminator: noise 0.3 -> 1000 -> 500 -> 250 -> 250 (noise 0.5 after each)
    # -> 250 (feature layer) -> K logits (fake logit implicitly 0)
    d_in = Input(shape=(n_features,))
    h = GaussianNoise(0.3)(d_in)
    for units in (1000, 500, 250, 250):
        h = Dense(units, activation="relu")(h)
        h = GaussianNoise(0.5)(h)
    feat = Dense(250, activation="relu")(h)
    logits = Dense(N_CLASSES)(feat)
    discriminator = Model(inputs=d_in, outputs=logits)
    features = Model(inputs=d_in, outputs=feat)

    y_lab = K.placeholder(ndim=1, dtype="int32")
    x_lab = K.placeholder(shape=(None, n_features))
    x_unl = K.placeholder(shape=(None, n_features))
    z = K.placeholder(shape=(None, NOISE_SIZE))

    out_lab = discriminator(x_lab)
    out_unl = discriminator(x_unl)
    out_fake = discriminator(generator(z))

    # supervised cross-entropy over the K real classes
    picked = out_lab[K.arange(BATCH), y_lab]
    loss_lab = K.mean(K.logsumexp(out_lab, axis=1)) - K.mean(picked)
    # Salimans et al. unsupervised loss
    lse_unl = K.logsumexp(out_unl, axis=1)
    lse_fake = K.logsumexp(out_fake, axis=1)
    loss_unl = 0.5 * (-K.mean(lse_unl) + K.mean(K.softplus(lse_unl))
                      + K.mean(K.softplus(lse_fake)))
    train_err = K.mean(K.not_equal(K.argmax(out_lab, axis=1), y_lab))

    # feature matching on the last hidden layer (new graph pass, as the original)
    m_fake = K.mean(features(generator(z)), axis=0)
    m_real = K.mean(features(x_unl), axis=0)
    loss_gen = K.mean(K.square(m_fake - m_real))

    opt = Adam(lr=0.0006, beta_1=0.5)
    d_updates = opt.get_updates(loss=loss_lab + 1.0 * loss_unl,
                                params=discriminator.trainable_weights)
    g_updates = opt.get_updates(loss=loss_gen, params=generator.trainable_weights)

    t0 = time.time()
    train_d = K.function([K.learning_phase(), x_lab, y_lab, x_unl, z],
                         [loss_lab, loss_unl, train_err], updates=d_updates)
    train_g = K.function([K.learning_phase(), x_unl, z], [loss_gen], updates=g_updates)
    test_err_fn = K.function([K.learning_phase(), x_lab, y_lab], [train_err])
    compile_s = time.time() - t0
    return train_d, train_g, test_err_fn, compile_s


def op_census(fn):
    """Class names of the ops in a compiled Keras/Theano function (BLAS check)."""
    names = {}
    for node in fn.function.maker.fgraph.toposort():
        n = type(node.op).__name__
        names[n] = names.get(n, 0) + 1
    return names


def run_epoch(train_d, train_g, x_lab, y_lab, x_train, iters, rng):
    n = x_train.shape[0]
    nl = x_lab.shape[0]
    inds = np.concatenate([rng.permutation(nl) for _ in range(n // nl)]
                          + [rng.permutation(n % nl)])
    tx, ty = x_lab[inds], y_lab[inds]
    tu = x_train[rng.permutation(n)]
    tu2 = x_train[rng.permutation(n)]
    tu3 = x_train[rng.permutation(n)]  # noqa: F841  (the original draws it too)
    s = 0.0
    for t in range(iters):
        sl = slice((t * BATCH) % n, (t * BATCH) % n + BATCH)
        z = rng.normal(0, 1, size=(BATCH, NOISE_SIZE))
        ll, lu, te = train_d([1, tx[sl], ty[sl], tu[sl], z])
        z = rng.normal(0, 1, size=(BATCH, NOISE_SIZE))
        lg, = train_g([1, tu2[sl], z])
        s += float(ll) + float(lu) + float(lg)
    return s


def sh(cmd):
    try:
        return subprocess.check_output(cmd, shell=True, stderr=subprocess.STDOUT).decode().strip()
    except Exception as exc:  # pragma: no cover
        return "unavailable (%s)" % exc


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--features", type=int, default=1200)
    ap.add_argument("--n-train", type=int, default=6000)
    ap.add_argument("--n-test", type=int, default=1200)
    ap.add_argument("--labeled-per-class", type=int, default=1000,
                    help="int(10*p) per material; 1000 = 100%% labeled")
    ap.add_argument("--iterations", type=int, default=None,
                    help="iterations per timed repeat (default floor(n_train/50))")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--warmup-epochs", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=os.path.join(here, "keras_result.json"))
    args = ap.parse_args()

    iters = args.iterations or args.n_train // BATCH
    load_before = os.getloadavg()
    rng = np.random.RandomState(args.seed)
    x_train = rng.normal(size=(args.n_train, args.features))
    y_train = np.arange(args.n_train) % N_CLASSES
    x_test = rng.normal(size=(args.n_test, args.features))
    y_test = np.arange(args.n_test) % N_CLASSES
    x_lab = np.concatenate([x_train[y_train == c][:args.labeled_per_class]
                            for c in range(N_CLASSES)])
    y_lab = np.concatenate([[c] * min(args.labeled_per_class, int((y_train == c).sum()))
                            for c in range(N_CLASSES)]).astype("int32")

    train_d, train_g, test_err_fn, compile_s = build(args.features)
    census = {"discriminator_step": op_census(train_d), "generator_step": op_census(train_g)}
    print("compiled in %.1f s; ops d-step: %s" % (compile_s, census["discriminator_step"]))
    sys.stdout.flush()

    t0 = time.time()
    for _ in range(args.warmup_epochs):
        run_epoch(train_d, train_g, x_lab, y_lab, x_train, iters, rng)
    warm_s = time.time() - t0

    per_repeat = []
    for r in range(args.repeats):
        t0 = time.perf_counter()
        run_epoch(train_d, train_g, x_lab, y_lab, x_train, iters, rng)
        dt = time.perf_counter() - t0
        per_repeat.append(dt)
        print("repeat %d: %d iterations in %.3f s = %.2f ms/iteration"
              % (r, iters, dt, 1000 * dt / iters))
        sys.stdout.flush()

    t0 = time.perf_counter()
    nb = args.n_test // BATCH
    for t in range(nb):
        test_err_fn([0, x_test[t * BATCH:(t + 1) * BATCH],
                     y_test[t * BATCH:(t + 1) * BATCH].astype("int32")])
    test_pass_s = time.perf_counter() - t0
    load_after = os.getloadavg()

    ms = [1000.0 * d / iters for d in per_repeat]
    epoch_iters = args.n_train // BATCH
    result = {
        "ms_per_iteration_median": float(np.median(ms)),
        "ms_per_iteration_repeats": ms,
        "s_per_epoch": float(np.median(ms)) * epoch_iters / 1000.0,
        "s_per_repeat": per_repeat,
        "iterations_per_repeat": iters,
        "repeats": args.repeats,
        "iterations_per_epoch": epoch_iters,
        "warmup_epochs": args.warmup_epochs,
        "warmup_s": warm_s,
        "compile_s": compile_s,
        "test_pass_s": test_pass_s,
        "features": args.features,
        "n_train": args.n_train,
        "batch_size": BATCH,
        "labeled_per_class": args.labeled_per_class,
        "keras_version": keras.__version__,
        "keras_backend": K.backend(),
        "keras_floatx": K.floatx(),
        "theano_version": theano.__version__,
        "numpy_version": np.__version__,
        "scipy_version": scipy.__version__,
        "python_version": platform.python_version(),
        "THEANO_FLAGS": os.environ.get("THEANO_FLAGS"),
        "theano_floatX": theano.config.floatX,
        "theano_mode": str(theano.config.mode),
        "theano_cxx": theano.config.cxx,
        "theano_openmp": bool(theano.config.openmp),
        "blas_ldflags": theano.config.blas.ldflags,
        "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
        "op_census": census,
        "cpu_model": sh("lscpu | sed -n 's/^Model name:[ ]*//p'"),
        "nproc": NPROC,
        "date_utc": datetime.datetime.utcnow().strftime("%Y-%m-%dT%H:%M:%SZ"),
        "loadavg_before": list(load_before),
        "loadavg_after": list(load_after),
        "patches": ["collections ABC aliases (Iterable, Mapping, MutableMapping, "
                    "Sequence, Callable) -> collections.abc",
                    "DeprecationWarning/FutureWarning filtered",
                    "import theano.ifelse before keras"],
    }
    print(json.dumps({k: result[k] for k in ("ms_per_iteration_median", "ms_per_iteration_repeats",
                                             "s_per_epoch", "loadavg_before", "loadavg_after")}))
    with open(args.out, "w") as f:
        json.dump(result, f, indent=2)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
