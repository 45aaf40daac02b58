# wetshear — the README's two commands are `make run` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# The versions `make` installs and CI tests (pyproject.toml keeps the loose bounds that
# `pip install .` resolves); regenerate with `make lock`.
LOCK     := requirements.lock
LOCK_MIN := requirements-min.lock
VENV_MIN ?= build/venv-min
UV_VERSION := 0.13.15
export NUMBA_THREADING_LAYER ?= omp

.PHONY: setup run test test-min test-slow bench figures lint lock clean

setup: $(STAMP)

# Create the virtual environment once and reinstall when the lock file or the package
# metadata changes. Plain pip, no root: every dependency (CHOLMOD included, from cvxopt's
# wheel) is a wheel from the package index.
$(STAMP): pyproject.toml $(LOCK)
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r $(LOCK)
	$(PY) -m pip install --quiet --no-deps -e .
	@touch $(STAMP)

# A failed run does not hide the analysis of the others; the exit status still says so.
run: setup
	@status=0; $(VENV)/bin/wetshear run campaigns/quickstart.yaml || status=$$?; \
	$(VENV)/bin/wetshear analyse campaigns/quickstart.yaml && exit $$status

test: setup
	$(PY) -m pytest -q

test-slow: setup
	$(PY) -m pytest -q -m slow

# The minimum versions pyproject.toml declares (requirements-min.lock, lowest-direct
# resolution) in a separate environment, on a quick subset of the tests.
MIN_TESTS := tests/suspension/test_solver.py tests/campaign tests/analysis/test_cf_compliance.py
test-min:
	@test -x $(VENV_MIN)/bin/python || $(PYTHON) -m venv $(VENV_MIN)
	$(VENV_MIN)/bin/python -m pip install --quiet --upgrade pip
	$(VENV_MIN)/bin/python -m pip install --quiet -r $(LOCK_MIN)
	$(VENV_MIN)/bin/python -m pip install --quiet --no-deps -e .
	$(VENV_MIN)/bin/python -m pytest -q -p no:cacheprovider $(MIN_TESTS)

# Re-resolve both lock files (keeps the current pins unless pyproject.toml forces a change;
# `make lock UPGRADE=--upgrade` moves everything to the newest versions).
lock:
	@test -x build/venv-tools/bin/uv || ($(PYTHON) -m venv build/venv-tools && \
	  build/venv-tools/bin/pip install --quiet uv==$(UV_VERSION))
	build/venv-tools/bin/uv pip compile pyproject.toml --extra test --extra lint --universal \
	  --python-version 3.11 --custom-compile-command "make lock" $(UPGRADE) -o $(LOCK)
	build/venv-tools/bin/uv pip compile pyproject.toml --extra test --universal \
	  --python-version 3.11 --resolution lowest-direct --custom-compile-command "make lock" \
	  -o $(LOCK_MIN)

bench: setup
	$(PY) scripts/bench.py
	$(PY) scripts/bench_dem_vs_lammps.py --threads 1 2 --lammps-ranks 1 2
	$(PY) scripts/bench_suspension.py

figures: setup
	$(PY) scripts/make_figures.py

lint: setup
	$(VENV)/bin/ruff check wetshear tests scripts
	$(VENV)/bin/lint-imports

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
