# Quick start: `make demo` and `make test` (each creates .venv and installs the package first).
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
DEMO_OUT ?= runs/demo
DEMO_STEPS ?= 200000
DEMO_CURRICULUM ?= scg
# the test suite exercises the report, TensorBoard logs and the Ray backend, so it installs their extras
EXTRAS ?= dev,analysis,tensorboard,ray
# test files run in parallel, one pytest-xdist worker per core; a file stays on one worker, so its
# module-scoped fixtures (tiny real runs) are built once. TEST_WORKERS=0 runs them in this process.
TEST_WORKERS ?= auto
# a pip constraints file to install against, e.g. constraints/numerics.txt: the exact numeric stack
# the committed runs were trained on (a run records its own in summary.json); empty: the newest allowed
CONSTRAINTS ?=

.PHONY: install demo test bench clean

install: $(STAMP)

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Python >= 3.11 is required"'
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[$(EXTRAS)]' $(if $(CONSTRAINTS),--constraint $(CONSTRAINTS))
	@touch $(STAMP)

# A short real Safety-Maze run; re-running it reuses the finished run (or resumes an interrupted one).
demo: $(STAMP)
	$(VENV)/bin/safe-curricula train --env maze --curriculum $(DEMO_CURRICULUM) --seed 1 \
		--total-steps $(DEMO_STEPS) --out $(DEMO_OUT) --resume
	$(VENV)/bin/safe-curricula report $(DEMO_OUT) --out $(DEMO_OUT)/report
	@echo "summary: $$(ls -d $(DEMO_OUT)/*/summary.json)"
	@echo "report:  $(DEMO_OUT)/report/report.html"

# pytest exit code 5 means "no tests collected": that is a failure, not a pass.
test: $(STAMP)
	@$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile; status=$$?; \
	if [ $$status -eq 5 ]; then echo "make test: pytest collected no tests" >&2; exit 1; fi; \
	exit $$status

# Timing scripts (never part of the test suite); each prints what it measured.
bench: $(STAMP)
	@for script in benchmarks/bench_*.py; do echo "== $$script"; $(PY) $$script || exit 1; done

clean:
	rm -rf $(VENV) runs .pytest_cache
