# Two commands on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= out/demo

.PHONY: venv test lint demo bench fmus example docs clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

# The suite on TEST_WORKERS processes; a test file stays on one process (--dist
# loadfile), so its module fixtures (built FMUs, compiled hosts) are made once.
TEST_WORKERS ?= 2
test: $(STAMP)
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

lint: $(STAMP)
	$(BIN)/ruff check src tests fmus benchmarks examples docs
	$(BIN)/ruff format --check src tests fmus benchmarks examples docs

demo: $(STAMP)
	$(BIN)/cosim model
	$(BIN)/cosim bearing static --diameter 0.070 --length 0.014 --clearance 150e-6 \
	    --viscosity 0.02 --speed 700 --load 2047 --plot $(OUT)/bearing
	$(BIN)/cosim run --engine cosim --bearing nonlinear --out $(OUT)/paper-nonlinear --plot
	$(BIN)/cosim run --engine cosim --bearing linear --out $(OUT)/paper-linear --plot
	$(BIN)/cosim run --engine cosim --bearing finite --out $(OUT)/paper-finite --plot
	$(BIN)/cosim run --engine monolithic --bearing nonlinear --out $(OUT)/paper-monolithic
	$(BIN)/cosim paper --quick --out $(OUT)/paper
	@echo "demo results and plots in $(OUT)/"

fmus: $(STAMP)
	$(BIN)/python -m cosim.fmi.build --out build/fmus
	$(BIN)/python -m cosim.io.ssp_pack --fmus build/fmus --out build/ssp

# A user's own bearing FMU (examples/user_bearing, force only) in a hand-written SSP.
example: $(STAMP)
	$(BIN)/python examples/pack.py --out build/examples
	$(BIN)/cosim run build/examples/user_bearing.ssp --periods 32 --out out/user_bearing

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py
	$(BIN)/python benchmarks/cosim_runs.py
	$(BIN)/python benchmarks/fmu_startup.py
	$(BIN)/python benchmarks/composite.py

# The documentation site (docs/) into build/docs, warnings as errors.
DOCS_STAMP := $(VENV)/.installed-docs
$(DOCS_STAMP): $(STAMP) pyproject.toml
	$(BIN)/pip install --quiet -e '.[test,docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	$(BIN)/sphinx-build -b html -W --keep-going -n -q docs build/docs
	@touch build/docs/index.html  # the build's time (tests/test_docs.py: is the site stale?)
	@echo "documentation in build/docs/index.html"

clean:
	rm -rf build out .pytest_cache .ruff_cache
