# wetshear — the README's two commands are `make run` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
export NUMBA_THREADING_LAYER ?= omp

.PHONY: setup run test test-slow bench figures lint clean

setup: $(STAMP)

# Create the virtual environment once and reinstall when the package metadata changes.
# CHOLMOD (scikit-sparse) is optional: tried, and the suspension engine falls back to
# scipy's solvers when it is missing.
$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,lint]"
	-@sh scripts/install_cholmod.sh $(PY)
	@touch $(STAMP)

# A failed run does not hide the analysis of the others; the exit status still says so.
run: setup
	@status=0; $(VENV)/bin/wetshear run campaigns/quickstart.yaml || status=$$?; \
	$(VENV)/bin/wetshear analyse campaigns/quickstart.yaml && exit $$status

test: setup
	$(PY) -m pytest -q

test-slow: setup
	$(PY) -m pytest -q -m slow

bench: setup
	$(PY) scripts/bench.py
	$(PY) scripts/bench_suspension.py

figures: setup
	$(PY) scripts/make_figures.py

lint: setup
	$(VENV)/bin/ruff check wetshear tests scripts
	$(VENV)/bin/lint-imports

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
