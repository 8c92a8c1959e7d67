# freefloat developer targets. Every target goes through `install`, which creates .venv on a fresh
# machine and installs the package with the pins of constraints.txt; it does nothing when the
# environment is already up to date (the stamp file depends on the files that define it).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install demo test test-fast lint unit bench fuzz clean

# An installed package ships its modules byte-compiled; an editable install writes them on first
# import, unless PYTHONDONTWRITEBYTECODE is set, when every process compiles freefloat's ~100
# modules again (0.25 s of each command). compileall skips the modules already up to date.
install: $(STAMP)
	@$(BIN)/python -m compileall -q src >/dev/null

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[dev]"
	touch $(STAMP)

demo: install
	$(BIN)/freefloat compare examples/seed_two_link.toml --methods hp-radau,gpm --out out/seed_two_link --force

lint: install
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/pyright
	$(BIN)/lint-imports

unit: install
	$(BIN)/python -m pytest -n 2 -q

test: lint unit

# The fast tier: everything but the tests marked `slow` (Dask clusters, subprocesses, fuzzing,
# figures and long solves); for the edit-test loop. `make test` runs them all.
test-fast: install
	$(BIN)/python -m pytest -n 2 -q -m "not slow"

# Benchmarks live outside the test suite; each writes benchmarks/results/NAME.md and .json.
bench: install
	@date -u +"bench started %H:%M:%S"
	$(BIN)/python benchmarks/fixed_mesh.py
	$(BIN)/python benchmarks/refinement.py
	$(BIN)/python benchmarks/between_nodes.py
	$(BIN)/python benchmarks/gpm.py
	$(BIN)/python benchmarks/seed_reproduction.py
	$(BIN)/python benchmarks/dynamics.py
	$(BIN)/python benchmarks/derivatives.py
	$(BIN)/python benchmarks/peers.py
	$(BIN)/python benchmarks/scale.py --timeout 240
	$(BIN)/python benchmarks/spatial.py
	$(BIN)/python benchmarks/outputs.py
	@date -u +"bench finished %H:%M:%S"

# The long fuzzing profile: 20,000 hypothesis examples per fuzz test (make test runs 1,400).
fuzz: install
	FREEFLOAT_FUZZ=1 $(BIN)/python -m pytest -q -p no:cacheprovider tests/hardening/test_fuzz_config.py tests/hardening/test_fuzz_problem.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
