# Quick start: `make demo` (set-up plus the main job) and `make test` (set-up plus every test).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test model check-model clean

setup: $(STAMP)

# (Re)create the virtual environment whenever pyproject.toml changes.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: setup
	$(BIN)/validate model

test: setup
	$(BIN)/python -m pytest -q

model: setup
	$(BIN)/python -m validate.model_builder

check-model: setup
	$(BIN)/python -m validate.model_builder --check

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
