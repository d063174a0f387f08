# mrbench: one-command set-up, tests, tables, UI.
SHELL := /bin/bash
# MLflow's usage telemetry off in every target (server and UI included); set it to false to allow it.
export MLFLOW_DISABLE_TELEMETRY ?= true
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PROFILE ?= quick
DATA ?= sim
DATA_ROOT ?=
PYTEST_ARGS ?=
# Test files spread over two processes (pytest-xdist; one file stays in one process, so its
# module fixtures are built once): most tests wait on subprocesses, servers and SQLite. Files go
# out in collection order, the longest first (tests/conftest.py: LONG_FILES).
TEST_WORKERS ?= 2
BENCH_ARGS ?=
# torch's build as requirements.lock pins it (2.13.0+cpu): one pin, read here, not typed twice.
TORCH_VERSION := $(shell sed -n 's/^torch==//p' requirements.lock)
TORCH_INDEX ?= https://download.pytorch.org/whl/cpu

.PHONY: install test test-slow tables report ui server bench clean browser jemalloc original-env convergence publish precision-study

$(STAMP): pyproject.toml requirements.lock
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# The exact CPU build of torch first (PyPI's plain torch==2.13.0 is the multi-GB CUDA build):
	# from the configured indexes and wheel folders where they hold it, else from PyTorch's CPU index.
	$(PY) -m pip install -q 'torch==$(TORCH_VERSION)' 2>/dev/null || $(PY) -m pip install -q 'torch==$(TORCH_VERSION)' --extra-index-url $(TORCH_INDEX)
	$(PY) -m pip install -q -c requirements.lock -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# Debian's Chromium for the browser test (never a downloaded browser).
browser:
	@command -v chromium >/dev/null 2>&1 || (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null)

# Checks kept out of `make test` for time (the server claim race, the end-to-end SIGKILL resume,
# tables 1 and 3 swept whole through the CLI, the submitit launcher).
test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow $(PYTEST_ARGS)

# pdflatex for the tables.tex compile test (Debian's TeX Live, base + recommended: booktabs).
# The 30 slowest test phases are listed at the end, so every CI log says where the suite's time goes.
test: $(STAMP) browser
	@command -v pdflatex >/dev/null 2>&1 || (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends texlive-latex-base texlive-latex-recommended >/dev/null)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder --durations=30 $(PYTEST_ARGS)

clean:
	rm -rf $(VENV) .pytest_cache

# On 2 cores two single-thread worker processes beat one two-thread process (reports/bench.json).
WORKERS_TABLES ?= 2
OVERRIDES ?= hydra/launcher=joblib hydra.launcher.n_jobs=$(WORKERS_TABLES) threads=1 fold_jobs=1
JEMALLOC := /usr/lib/x86_64-linux-gnu/libjemalloc.so.2
PRELOAD := $(if $(wildcard $(JEMALLOC)),LD_PRELOAD=$(JEMALLOC))

# The paper's six tables: sweeps (finished grid points are skipped), then the report.
#   make tables PROFILE=quick|paper|smoke  DATA=sim|mreo DATA_ROOT=/path/to/processed  TABLES=1,2
# ORIGINAL=/path/to/mr-gan adds the authors' own models beside each table's (same folds).
# PRECISION=published (default: where the profile's GAN is `auto`, the missing points train in the
# published points' precision, so those are reused) | profile | auto | float32 | bfloat16.
PRECISION ?= published
# PUBLISHED=no: leave docs/results/ out of the store (every missing point trains here).
PUBLISHED ?= yes
tables: $(STAMP)
	$(if $(ORIGINAL),MRBENCH_ORIGINAL='$(ORIGINAL)') $(PRELOAD) $(PY) -m mrbench.make_tables --profile $(PROFILE) --data $(DATA) $(if $(DATA_ROOT),--data-root $(DATA_ROOT)) $(if $(TABLES),--tables $(TABLES)) $(if $(ORIGINAL),--with-original) --gan-precision $(PRECISION) $(if $(filter no,$(PUBLISHED)),--no-published) $(OVERRIDES)

# Write the store's finished grid points of PROFILE into docs/results/<profile>-simulated/ (commit
# them: `make tables` restores them first on any checkout, so the tables build up over sessions).
publish: $(STAMP)
	$(PY) -m mrbench.published export --profile $(PROFILE) --source $(if $(filter mreo,$(DATA)),mreo,simulated)

# bf16 against float32 at the quick budget, paired fold by fold (hours; resumable; STUDY_ARGS e.g.
# --precision float32 --stop-after 18:00). `python -m benchmarks.precision_study compare` prints the verdict.
precision-study: $(STAMP) jemalloc
	$(PRELOAD) $(PY) -m benchmarks.precision_study run $(STUDY_ARGS)

# The convergence study (hours; resumable): trains, then writes the table and figure (README).
convergence: $(STAMP)
	$(PRELOAD) $(PY) -m mrbench.convergence run
	$(PY) -m mrbench.convergence report

# glibc malloc page-faults on the GAN's large temporaries; jemalloc removes that (optional).
jemalloc:
	@test -e $(JEMALLOC) || (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libjemalloc2 >/dev/null)

# Compile reports/ (index.html first) from the MLflow store alone (any MLFLOW_TRACKING_URI),
# running nothing. UI_URL=http://127.0.0.1:5000 (what `make ui` prints; or $$MRBENCH_UI_URL)
# links each cell of index.html to its MLflow run.
UI_URL ?=
report: $(STAMP)
	$(PY) -m mrbench.report $(if $(UI_URL),--ui-url '$(UI_URL)')

# make bench: the GAN step, reference vs optimised, against the matmul peak; with
# ORIGINAL=/path/to/your/mr-gan clone (and `make original-env`) also one epoch of the authors'
# own mr_gan, timed in the same run, and the per-model ratio.
ORIGINAL ?= $(MRBENCH_ORIGINAL)
bench: $(STAMP) jemalloc
	$(PY) -m benchmarks.bench $(if $(ORIGINAL),--original '$(ORIGINAL)') $(BENCH_ARGS)

# The authors' code needs Python 2.7 + Keras 2.0.9 + Theano 0.9.0 (.venv-original; pyenv's
# 2.7.18 or PYTHON27=..., pip + Debian's g++/OpenBLAS). Their code itself is never bundled.
original-env:
	@bash mrbench/original/setup_env.sh

# Browsing and sharing the MLflow store (mrbench/ui.py). Both print the runs-view URL.
#   make ui     [PORT=5000] [STORE=sqlite:///...|postgresql://...] [ARTIFACTS=/path|s3://...]
#   make server [same] [HOST=0.0.0.0 for workers on other machines] [WORKERS=4]
#               [AUTH=1: MLflow basic auth, admin password from $MLFLOW_AUTH_ADMIN_PASSWORD]
#               [AUTH_CONFIG=file.ini: MLflow's basic-auth ini (implies AUTH=1)]
#               [ALLOW_OPEN=1: bind beyond loopback without authentication, on a trusted net]
# STORE/ARTIFACTS empty: $MLFLOW_BACKEND_STORE_URI, else the project's mlruns/mlflow.db and
# mlruns/artifacts. A database password belongs in `export MLFLOW_BACKEND_STORE_URI=...`, not in
# STORE= on make's command line (every local user sees that in ps); the store reaches MLflow by
# environment either way, and the recipes are not echoed.
PORT ?= 5000
STORE ?=
ARTIFACTS ?=
HOST ?= 127.0.0.1
WORKERS ?=
AUTH ?=
AUTH_CONFIG ?=
ALLOW_OPEN ?=
UI_ENV = $(if $(STORE),MLFLOW_BACKEND_STORE_URI='$(STORE)')
UI_ARGS = --port $(PORT) $(if $(ARTIFACTS),--artifacts '$(ARTIFACTS)') $(if $(WORKERS),--workers $(WORKERS))
SERVER_ARGS = $(if $(filter 1 yes true,$(AUTH)),--auth) $(if $(AUTH_CONFIG),--auth-config '$(AUTH_CONFIG)') $(if $(filter 1 yes true,$(ALLOW_OPEN)),--allow-open)
STORE_ON_ARGV = $(if $(and $(filter command line,$(origin STORE)),$(findstring @,$(STORE))),$(warning STORE=... on make's command line shows its password in ps; export MLFLOW_BACKEND_STORE_URI=... instead))

ui: $(STAMP)
	$(STORE_ON_ARGV)
	@$(UI_ENV) $(PY) -m mrbench.ui ui $(UI_ARGS)

# Workers then log to it with: export MLFLOW_TRACKING_URI=http://<this host>:$(PORT)
# (and, with AUTH, MLFLOW_TRACKING_USERNAME / MLFLOW_TRACKING_PASSWORD).
server: $(STAMP)
	$(STORE_ON_ARGV)
	@$(UI_ENV) $(PY) -m mrbench.ui server --host $(HOST) $(UI_ARGS) $(SERVER_ARGS)
