#!/usr/bin/env bash
# Creates /opt/keras-env: Keras 2.0.9 + Theano 1.0.5 on the machine's Python 3.11,
# with the exact pins that were found to work (see README.md). Needs root for apt.
set -euo pipefail
ENV=${KERAS_ENV:-/opt/keras-env}
PY=${PYTHON:-/usr/bin/python3}

need=()
command -v g++ >/dev/null 2>&1 || need+=(g++)
[ -e /usr/lib/x86_64-linux-gnu/libopenblas.so ] || need+=(libopenblas-dev)
if [ ${#need[@]} -gt 0 ]; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${need[@]}"
fi

"$PY" -m venv "$ENV"
"$ENV/bin/pip" install -q --upgrade pip 'setuptools==69.5.1' wheel
# numpy 1.23.5: newest with np.bool & co. still present (Theano 1.0.5 needs them)
# and with CPython 3.11 wheels; scipy 1.10.1 is built against it.
"$ENV/bin/pip" install -q numpy==1.23.5 scipy==1.10.1 Theano==1.0.5 Keras==2.0.9 \
  PyYAML==6.0.4 six==1.17.0
THEANO_FLAGS="${THEANO_FLAGS:-floatX=float32,blas.ldflags=-lopenblas}" "$ENV/bin/python" -W ignore -c "import numpy, scipy, theano; print('numpy', numpy.__version__, 'scipy', scipy.__version__, 'theano', theano.__version__)"
echo "ok: run  $ENV/bin/python benchmarks/keras_original/keras_gan_step.py"
