# Two-command quick start: `make demo` and `make test` each set up .venv when absent.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/lftid demo

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m pytest -q -m slow
	for f in benchmarks/bench_*.py; do $(BIN)/python $$f || exit 1; done
	# the UAV basin maps and the aid comparison of issue 9 (the demo's study)
	$(BIN)/lftid demo --out benchmarks/out/uav_study

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info
