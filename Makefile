# `make test` and `make demo` each build the local virtual environment they need.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: test demo bench mutants clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

demo: $(STAMP)
	$(BIN)/granfrag run examples/quick.toml -o demo_output --overwrite

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_step.py

# plants each physics error of tests/mutants.py in a copy and runs the physics and unit tests
# (docs/mutants.md); about 25-45 min on 2 cores
mutants: $(STAMP)
	$(BIN)/python tests/mutants.py

clean:
	rm -rf $(VENV) build src/*.egg-info
