# v2i2v: make demo (a short simulation), make test (the test suite), make nets, make bench, make dist (the wheel)
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test demo nets bench dist clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q -e '.[dev]'
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

demo: $(STAMP)
	$(BIN)/v2i2v simulate --site tokushima --controller rsu-fcfs --passages 30 --seed 0 --out runs/demo --overwrite

nets: $(STAMP)
	$(BIN)/python -m v2i2v.sites.build

bench: $(STAMP)
	$(BIN)/python -m v2i2v.bench

# the wheel (bundled sites included, see setup.py) into dist/; no build isolation, so no download
dist: $(STAMP)
	$(BIN)/pip wheel -q --no-deps --no-build-isolation -w dist .

clean:
	rm -rf runs .pytest_cache build dist
