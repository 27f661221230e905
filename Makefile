# raycga: two commands do all the set-up on a fresh machine.
#   make demo   creates the environment, builds, renders the demo scenes and validates them
#   make test   creates the environment, builds, runs the whole test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
DEPS   := $(VENV)/.raycga-deps
BUILT  := $(VENV)/.raycga-built
SOURCES := $(wildcard plugins/*.cpp plugins/*.h) CMakeLists.txt pyproject.toml $(shell find raycga -name '*.py')

.PHONY: all env install demo test bench clean

all: install

env: $(DEPS)

# The environment: pinned wheels (the C++ plugins are tied to their ABI), the
# build tools, and the test-only dependencies.
$(DEPS): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q "scikit-build-core>=0.10" "cmake>=3.20" ninja \
	    "mitsuba==3.9.1" "drjit==1.5.0" "nanobind==2.14.0"
	$(BIN)/python -m pip install -q --no-build-isolation ".[test]"
	touch $@

# Build the plugins and install raycga into the environment; the plugins are
# also copied into the source tree so that raycga imported from here finds them.
$(BUILT): $(DEPS) $(SOURCES)
	$(BIN)/python -m pip install -q --no-build-isolation --no-deps --force-reinstall .
	mkdir -p raycga/plugins
	cp $(VENV)/lib/python*/site-packages/raycga/plugins/*.so raycga/plugins/
	touch $@

install: $(BUILT)

demo: $(BUILT)
	$(BIN)/python -m raycga demo --out renders

test: $(BUILT)
	$(BIN)/python -m pytest -q --doctest-modules tests raycga

bench: $(BUILT)
	$(BIN)/python benchmarks/bench_cga.py
	$(BIN)/python benchmarks/bench_deform.py
	$(BIN)/python benchmarks/bench_mirrors.py

clean:
	rm -rf build $(VENV) raycga/plugins/*.so
