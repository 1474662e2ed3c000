# `make demo` and `make test` do all set-up themselves on a fresh machine:
# create .venv, install the pinned dependencies and the project, then run.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.cablekit-deps
EDITABLE := --config-settings editable_mode=strict

.PHONY: demo test lint typecheck unit fuzz bench docs install urdf clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade "pip>=24" "setuptools>=68" wheel
	$(BIN)/python -m pip install -q -c constraints.txt -e ".[dev]" $(EDITABLE)
	touch $(STAMP)

# Strict editable installs link files, so a new module needs a re-link:
# cheap (no dependency resolution), done before every run.
install: $(STAMP)
	$(BIN)/python -m pip install -q --no-deps --no-build-isolation -e . $(EDITABLE)

demo: install
	$(BIN)/cablekit reproduce all --out out

test: lint typecheck unit

lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	cd $(VENV) && bin/lint-imports --no-logo --no-cache ../pyproject.toml  # the layers (docs/architecture.md)

# mypy runs outside the checkout so it resolves cablekit through the
# installed link tree (the subpackages are mapped folders).
typecheck: install
	cd $(VENV) && bin/mypy --config-file ../pyproject.toml -p cablekit

unit: install
	$(BIN)/pytest

# The suite with 20 times the property-test (hypothesis) examples of `make test`.
fuzz: install
	HYPOTHESIS_PROFILE=fuzz $(BIN)/pytest -q

bench: install
	$(BIN)/cablekit bench

# The documentation site into site/ (warnings are errors).
docs: install
	$(BIN)/mkdocs build --strict

urdf: install
	cd $(VENV) && bin/python -m cablekit.robots.generate  # not from the root: see cablekit/__init__.py

clean:
	rm -rf $(VENV) build *.egg-info out
