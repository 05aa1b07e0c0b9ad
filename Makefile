# v2i2v: make demo (a short simulation), make test (the test suite), make nets, make bench, make eval (the paper's
# matrix and its report), make dist (the wheel)
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test demo nets bench eval dist clean layouts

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

# the paper's matrix: three sites, every controller, 2000 passages, seed 0; rerunning resumes it
EVAL_OUT ?= runs/eval
EVAL_CONTROLLERS ?= rule,rsu-fcfs,autoware,coop-perception,policy
EVAL_WORKERS ?= 2
EVAL_POLICY ?=
eval: $(STAMP)
	$(BIN)/v2i2v evaluate --sites hyogo,fukuoka,tokushima --controllers $(EVAL_CONTROLLERS) --seeds 0 \
	    --passages 2000 --workers $(EVAL_WORKERS) --out $(EVAL_OUT) $(if $(EVAL_POLICY),--policy $(EVAL_POLICY))
	$(BIN)/v2i2v report $(EVAL_OUT)

# the generated test layouts (tests/layouts), every controller, LAYOUT_PASSAGES each (issue 10's target is 500:
# `make layouts LAYOUT_PASSAGES=500 LAYOUTS_OUT=runs/layouts500`, 16-22 min a crossroads run on one core; at
# 704ce55 three crossroads runs under autoware/coop-perception gridlocked there and two had a CAV-CAV collision,
# at dce7ef1 none of those five does), seed 0, one run at a time; rerunning reuses finished runs
LAYOUT_PASSAGES ?= 100
LAYOUTS_OUT ?= runs/layouts
layouts: $(STAMP)
	$(BIN)/python benchmarks/layouts.py --out $(LAYOUTS_OUT) --passages $(LAYOUT_PASSAGES) --seed 0

# the wheel (bundled sites included, see setup.py) into dist/; no build isolation, so no download
dist: $(STAMP)
	$(BIN)/pip wheel -q --no-deps --no-build-isolation -w dist .

clean:
	rm -rf runs .pytest_cache build dist
