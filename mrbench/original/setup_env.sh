#!/usr/bin/env bash
# Builds the Python 2.7 environment the authors' mr_gan.py needs (make original-env).
# Idempotent: a finished env (stamp file) is left as it is.
set -euo pipefail
ENV_DIR=${ORIGINAL_ENV:-.venv-original}
PY27=${PYTHON27:-$HOME/.pyenv/versions/2.7.18/bin/python2.7}
STAMP=$ENV_DIR/.installed
if [ -e "$STAMP" ]; then echo "original-env: $ENV_DIR is ready"; exit 0; fi
if [ ! -x "$PY27" ]; then
  PY27=$(command -v python2.7 || true)
fi
if [ -z "$PY27" ] || ! "$PY27" -c 'import sys; assert sys.version_info[:2] == (2, 7)' 2>/dev/null; then
  echo "original-env: no Python 2.7 found. Install one with pyenv (pyenv install 2.7.18)" >&2
  echo "  or point PYTHON27=/path/to/python2.7 at an existing interpreter, then rerun make original-env." >&2
  exit 2
fi
# Theano compiles C++ against BLAS at run time.
if ! command -v g++ >/dev/null 2>&1 || ! ls /usr/lib/x86_64-linux-gnu/libopenblas.so >/dev/null 2>&1; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq g++ libopenblas-dev >/dev/null
fi
# virtualenv 20.15.1 is the last that creates Python 2 environments; kept outside any project venv.
TOOLS=$ENV_DIR.tools
if [ ! -e "$TOOLS/virtualenv/__init__.py" ]; then
  python3 -m pip install -q --target "$TOOLS" virtualenv==20.15.1
fi
test -x "$ENV_DIR/bin/python" || PYTHONPATH="$TOOLS" python3 -m virtualenv -q -p "$PY27" "$ENV_DIR"
PIP="$ENV_DIR/bin/python -m pip install -q --no-cache-dir"
# numpy first: several of the others build against it.
$PIP numpy==1.13.3
$PIP scipy==1.0.1 scikit-learn==0.19.1 six h5py==2.10.0 PyYAML==5.4.1
$PIP Theano==0.9.0 Keras==2.0.9
# joblib 0.11: 0.14.1 breaks librosa 0.5.1's import.
$PIP llvmlite==0.23.2 numba==0.38.1 joblib==0.11 decorator==4.4.2 audioread==2.1.9 resampy==0.2.2 librosa==0.5.1
CACHE=${MRBENCH_THEANO_CACHE:-$HOME/.cache/mrbench/theano}
mkdir -p "$CACHE"
KERAS_BACKEND=theano THEANO_FLAGS="blas.ldflags=-lopenblas,floatX=float32,base_compiledir=$CACHE" "$ENV_DIR/bin/python" -c 'import theano, keras, librosa, sklearn; print("original-env: theano %s keras %s" % (theano.__version__, keras.__version__))'
touch "$STAMP"
