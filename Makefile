# Two-command quick start: `make demo` and `make test` each set up .venv when absent.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test docs lint bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,docs]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/lftid demo

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mkdocs build --strict --site-dir site
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup

# the documentation site (docs/, mkdocs.yml) into site/, warnings as errors
docs: $(STAMP)
	$(BIN)/mkdocs build --strict --site-dir site

bench: $(STAMP)
	$(BIN)/python -m pytest -q -m slow
	for f in benchmarks/bench_*.py; do $(BIN)/python $$f || exit 1; done
	# the paper's study on the generic UAV, complete: five aids, a 15 x 15 map
	$(BIN)/lftid demo --complete --force --out benchmarks/out/uav_study

clean:
	rm -rf $(VENV) build site *.egg-info src/*.egg-info
