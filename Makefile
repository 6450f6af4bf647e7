# The two commands of the README. Both create .venv and install the package themselves.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-dev
RUN_STAMP := $(VENV)/.installed

.PHONY: demo test lint clean worlds

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(RUN_STAMP): pyproject.toml | $(BIN)/python
	@echo "Installing rna_bullet with pybullet, numpy, scipy, imageio and matplotlib into $(VENV) (a minute or two, once)"
	$(BIN)/python -m pip install --quiet -e .
	touch $(RUN_STAMP)

$(STAMP): pyproject.toml | $(BIN)/python
	@echo "Installing rna_bullet and its test tools (pytest, ruff, hypothesis, distributed, gymnasium, rerun-sdk) into $(VENV) (a minute or two, once)"
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP) $(RUN_STAMP)

demo: $(RUN_STAMP)
	$(BIN)/rna-bullet check default
	$(BIN)/rna-bullet run default --out out/demo.json --record out/demo.mp4 --plot out/demo.png
	@echo ""
	@echo "make demo wrote:"
	@echo "  $(CURDIR)/out/demo.json  the run result (docs/results.md)"
	@echo "  $(CURDIR)/out/demo.mp4   the recording: the 3-D scene beside the planner's view"
	@echo "  $(CURDIR)/out/demo.png   the whole run in one picture"
	@echo "To have rna-bullet on your PATH:  . .venv/bin/activate   (then: rna-bullet list, rna-bullet --help, docs/cli.md)"

test: $(STAMP)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check rna_bullet tests scripts examples

worlds: $(STAMP)
	$(BIN)/python scripts/make_worlds.py

clean:
	rm -rf $(VENV) out build *.egg-info
