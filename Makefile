# The two commands of the README:
#   make reproduce   set everything up, then run the paper's experiment (blfquad reproduce)
#   make test        set everything up, then run the linter and the test suite
#   make test-long   the long cases (-m long: the evidence, the full effect sweep); make evidence: store fresh figures
# and `make docs`: the documentation site, built strict (any warning fails) into site/
# Every setup installs the locked versions (requirements/*.txt, hashed; docs/reproducibility.md), then blfquad
# itself without its dependencies. `make lock` refreshes the lock within pyproject.toml's ranges (uv pip compile);
# `make test-newest` runs the suite on the newest versions those ranges allow, in .venv-newest, and only warns.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= blfquad-out/reproduce
LOCK := requirements
UV_VERSION := 0.13.8
PIP_LOCKED := $(BIN)/python -m pip install --quiet --require-hashes --only-binary :all:

.PHONY: reproduce test test-long test-newest evidence setup setup-test setup-docs docs bench lock clean-cache

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade 'pip>=24'

setup: $(BIN)/python
	$(PIP_LOCKED) -r $(LOCK)/run.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .

setup-test: $(BIN)/python
	$(PIP_LOCKED) -r $(LOCK)/test.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .

setup-docs: $(BIN)/python
	$(PIP_LOCKED) -r $(LOCK)/docs.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .

lock:  # the newest versions pyproject.toml's ranges allow, for every Python >= 3.11 and platform, with hashes
	$(PYTHON) -m venv .venv-tools
	.venv-tools/bin/python -m pip install --quiet uv==$(UV_VERSION)
	.venv-tools/bin/uv pip compile pyproject.toml --universal --python-version 3.11 --generate-hashes --no-header \
	    --upgrade --quiet -o $(LOCK)/run.txt
	.venv-tools/bin/uv pip compile pyproject.toml --extra test --universal --python-version 3.11 --generate-hashes \
	    --no-header --upgrade --quiet -o $(LOCK)/test.txt
	.venv-tools/bin/uv pip compile pyproject.toml --extra test --extra docs --universal --python-version 3.11 \
	    --generate-hashes --no-header --upgrade --quiet -o $(LOCK)/docs.txt

test-newest:  # warns, never fails: the suite on the newest releases the ranges allow (scripts/test_newest.py)
	$(PYTHON) scripts/test_newest.py $(ARGS)

docs: setup-docs
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

reproduce: setup
	$(BIN)/blfquad reproduce --out $(OUT)

test: setup-test
	$(BIN)/ruff check src tests benchmarks examples scripts
	$(BIN)/python -m pytest -q

test-long: setup-test  # the long evidence cases (the ablation) and the full effect sweep: about 2 minutes
	$(BIN)/python -m pytest -q -m long tests/test_evidence.py tests/test_effect_sweep.py

evidence: setup-test  # fly every case the docs quote again and store the figures (docs/evidence.json, .md, img/)
	$(BIN)/python scripts/evidence.py --write --all

bench: setup
	$(BIN)/python benchmarks/bench_closed_loop.py

clean-cache:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
