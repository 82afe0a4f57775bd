# The README's two set-up commands are `make play` and `make test`; both work on a fresh clone.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: play test bench lint clean

$(BIN)/omnisoccer: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $@

play: $(BIN)/omnisoccer
	$(BIN)/omnisoccer play

test: $(BIN)/omnisoccer
	@bash scripts/ensure-chromium.sh
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n 2

bench: $(BIN)/omnisoccer
	@for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b --quick || exit 1; done

lint: $(BIN)/omnisoccer
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info
