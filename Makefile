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
	$(BIN)/python -m pip install --quiet -e .
	touch $(RUN_STAMP)

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP) $(RUN_STAMP)

demo: $(RUN_STAMP)
	$(BIN)/rna-bullet check worlds/default.toml
	$(BIN)/rna-bullet run worlds/default.toml --out out/demo.json --record out/demo.mp4 --plot out/demo.png

test: $(STAMP)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check rna_bullet tests scripts

worlds: $(STAMP)
	$(BIN)/python scripts/make_worlds.py

clean:
	rm -rf $(VENV) out build *.egg-info
