PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: test test-fast demo lint docs bench

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install --quiet -e ".[test,bench,sfm,dask]"
	touch $(STAMP)

# make test: the lint below, then every test. make test-fast: the lint, then the tests that
# neither step MuJoCo closed loops (marker physics) nor start processes (marker processes).
# Both spread the tests over every core (pytest-xdist); `pytest` alone runs them in one.
test: lint
	$(BIN)/python -m pytest -n auto

test-fast: lint
	$(BIN)/python -m pytest -n auto -m "not physics and not processes"

demo: $(STAMP)
	mkdir -p runs
	$(BIN)/guide-sim run scene1 --planner mcts --seed 0 --record runs/demo.rrd --summary runs/demo.json

# The lint make test runs: ruff's checks and the import contracts (no formatter is enforced).
lint: $(STAMP)
	$(BIN)/ruff check planner guide_sim tests
	$(BIN)/lint-imports

# The generated pages of docs/, rewritten from the code (a test fails while either is stale).
docs: $(STAMP)
	$(BIN)/python -m guide_sim.summary.text > docs/summary.md.new
	mv docs/summary.md.new docs/summary.md
	$(BIN)/python -m guide_sim experiment --list-keys --markdown > docs/configuration.md.new
	mv docs/configuration.md.new docs/configuration.md

bench: $(STAMP)
	$(BIN)/guide-sim bench
