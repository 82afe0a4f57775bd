# The README's two set-up commands are `make play` and `make test`; both work on a fresh clone.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: play test bench lint clean clean-kernels

$(BIN)/omnisoccer: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev,envs,cluster]'
	$(BIN)/python -m omnisoccer.match.warmup  # compiles the match's kernels, with a progress bar
	touch $@

# A 10-minute 4 v 4 match on the default preset at real time, shown in the web monitor.
play: $(BIN)/omnisoccer
	$(BIN)/omnisoccer match --monitor

# Tests marked `serial` time real processes (a match as a dozen processes, a browser) against
# the clock; beside another test worker on 2 cores they fall behind, so they run alone.
test: $(BIN)/omnisoccer
	@bash scripts/ensure-chromium.sh
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q -n 2 -m "not slow and not serial"
	$(BIN)/python -m pytest -q -m "serial and not slow"

# Every benchmark, one JSON summary in out/bench.json (QUICK=1 for the short runs).
bench: $(BIN)/omnisoccer
	$(BIN)/python benchmarks/run_all.py $(if $(QUICK),--quick)

lint: $(BIN)/omnisoccer
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info

# numba's cache checks each kernel's own source file only: after editing a kernel that kernels
# in other files call, drop every cached kernel (the next run compiles them again).
clean-kernels:
	find src -path '*/__pycache__/*' \( -name '*.nbi' -o -name '*.nbc' \) -delete
