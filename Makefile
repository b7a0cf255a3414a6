# The two commands of the README: `make demo` (the main job) and `make test` (everything CI checks).
SHELL := /bin/bash
VENV := .venv
BIN := $(VENV)/bin
export UV_PYTHON_DOWNLOADS := never

.PHONY: setup demo test lint format fuzz bench
setup:
	@bash scripts/setup.sh

demo: setup
	$(BIN)/palmpick table2

lint: setup
	$(BIN)/ruff check src tests bench scripts
	$(BIN)/ruff format --check src tests bench scripts

format: setup
	$(BIN)/ruff format src tests bench scripts
	$(BIN)/ruff check --fix src tests bench scripts

test: lint
	$(BIN)/python -m pytest -q

bench: setup
	$(BIN)/palmpick bench ik --json
