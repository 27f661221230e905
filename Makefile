# raycga: two commands do all the set-up on a fresh machine.
#   make demo   creates the environment, builds, renders the demo scenes and validates them
#   make test   creates the environment, builds, runs the whole test suite
# and, for the numpy layers alone (no plugins built):
#   make test-fast
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
DEPS   := $(VENV)/.raycga-deps
BUILT  := $(VENV)/.raycga-built
SOURCES := $(wildcard plugins/*.cpp plugins/*.h) CMakeLists.txt pyproject.toml $(shell find raycga -name '*.py')

.PHONY: all env install demo test test-fast bench clean

all: install

env: $(DEPS)

# The environment: exactly what pyproject.toml declares (the pinned wheels the
# C++ plugins are tied to, the build requirements, the test extra), and the
# build tools of the no-isolation build (cmake, ninja); no plugin is built yet.
$(DEPS): pyproject.toml .ci/requirements.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python .ci/requirements.py build test > $(VENV)/requirements.txt
	$(BIN)/python -m pip install -q -r $(VENV)/requirements.txt "cmake>=3.20" ninja
	touch $@

# Build the plugins and install raycga into the environment; the plugins are
# also copied into the source tree so that raycga imported from here finds them.
$(BUILT): $(DEPS) $(SOURCES)
	$(BIN)/python -m pip install -q --no-build-isolation --no-deps --force-reinstall .
	mkdir -p raycga/plugins
	# copy, then rename into place: a running process keeps the old file intact
	for f in $(VENV)/lib/python*/site-packages/raycga/plugins/*.so; do \
	  n=$$(basename $$f); cp $$f raycga/plugins/.$$n.tmp && mv -f raycga/plugins/.$$n.tmp raycga/plugins/$$n; done
	touch $@

install: $(BUILT)

# The demo, then the studies of validation/ on its renders (the second also
# checks the camera files the first one writes).
demo: $(BUILT)
	$(BIN)/python -m raycga demo --out renders
	$(BIN)/python validation/line_images.py --renders renders --out validation/line_images.md
	$(BIN)/python validation/omnidir_opencv.py --renders renders --out validation/omnidir_opencv.md
	$(BIN)/python validation/floor.py --out validation/floor.md

test: $(BUILT)
	$(BIN)/python -m pytest -q --doctest-modules tests raycga

# The numpy layers (cga, geometry, cameras, validation, animation) without
# building the plugins: the 'mitsuba' tests deselected.
test-fast: $(DEPS)
	$(BIN)/python -m pytest -q --doctest-modules -m "not mitsuba" tests raycga

bench: $(BUILT)
	$(BIN)/python benchmarks/bench_cga.py
	$(BIN)/python benchmarks/bench_deform.py
	$(BIN)/python benchmarks/bench_mirrors.py
	$(BIN)/python benchmarks/bench_dataset.py --frames 40 --render-frames 20

clean:
	rm -rf build $(VENV) raycga/plugins/*.so
