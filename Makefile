# Quick start: `make demo` runs the main job, `make test` runs the test suite.
# Both create .venv with Python >= 3.11 and install the project (editable) with its test and fast (numba,
# qdldl) extras; the pure-Python fallbacks are tested too (RAILCOSIM_NUMBA=0 runs in the suite).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.railcosim-installed
DEMO_SCENARIO ?= scenarios/suburban-short.toml
DEMO_OUT ?= runs/demo

.PHONY: demo test test-e2e venv bench clean lint

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,fast]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/railcosim run $(DEMO_SCENARIO) --out $(DEMO_OUT)

test: $(STAMP)
	$(PY) -m pytest -q

# the quick-start job end to end (slow-marked, ~25 min on 2 cores); .ci/run runs it after `make test`
test-e2e: $(STAMP)
	$(PY) -m pytest -q -m slow tests/test_scenarios_end_to_end.py

# the linter (ruff, configured in pyproject.toml); .ci/run runs it after `make test`
lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	for f in benchmarks/bench_*.py; do echo "== $$f"; $(PY) $$f || exit 1; done

clean:
	rm -rf $(VENV) runs .pytest_cache
