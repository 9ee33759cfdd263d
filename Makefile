# Two entry points (README quick start): `make reproduce` and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= results

.PHONY: reproduce test lint bench clean

$(BIN)/insectdyn: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $@

reproduce: $(BIN)/insectdyn
	$(BIN)/insectdyn reproduce --workers auto --out $(OUT)

# one pytest worker per core (pytest-xdist), each test file on one worker (its module fixtures
# computed once)
test: $(BIN)/insectdyn
	$(BIN)/python -m pytest -n auto --dist loadfile

lint: $(BIN)/insectdyn
	$(BIN)/ruff check insectdyn tests benchmarks

bench: $(BIN)/insectdyn
	$(BIN)/python benchmarks/dynamics_speed.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
