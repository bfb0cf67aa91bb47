# Quick start: `make demo` plans Experiment 1, `make test` runs every test. Both install
# what is missing first (Debian packages, then a virtual environment in .venv).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
APT_PACKAGES := g++ cmake ninja-build libeigen3-dev libompl-dev libgtest-dev \
  libboost-serialization-dev libboost-filesystem-dev libboost-system-dev \
  chromium
# chromium: tests/test_view_browser.py opens view.html in it, headless, through playwright
# (pointed at /usr/bin/chromium; playwright's own browser downloads are never used).
SOURCES := $(shell find cpp baselines python -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.py' -o -name '*.pyi' -o -name '*.js' -o -name '*.html' -o -name '*.css' \) 2>/dev/null) CMakeLists.txt pyproject.toml
JOBS ?= 2

.PHONY: all deps venv demo test test-fast lint stubs ctest pytest test-sanitize bench clean

all: venv

deps:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi

$(VENV)/.installed: $(SOURCES) | deps
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q ".[test]"
	@touch $@

venv: deps $(VENV)/.installed

# --force: a second `make demo` replaces the first one's result (other files in out/demo stay).
demo: venv
	$(VENV)/bin/agplan plan --experiment 1 --seed 1 --out out/demo --force

ctest: deps
	cmake -S . -B build/ctest -G Ninja -DCMAKE_BUILD_TYPE=Release -DAGPLAN_BUILD_PYTHON=OFF -DAGPLAN_BUILD_TESTS=ON >/dev/null
	cmake --build build/ctest -j $(JOBS)
	cd build/ctest && ctest --output-on-failure -j $(JOBS)

pytest: venv
	$(PY) -m pytest tests

# The import layers and the judges' independence (pyproject.toml [tool.importlinter]),
# checked on the sources in python/.
lint: venv
	PYTHONPATH=python $(VENV)/bin/lint-imports

# The core's type stub, regenerated from the built module (tests/test_stubs.py fails while
# the committed one differs).
stubs: venv
	$(PY) tools/stubgen.py

test: lint ctest pytest

# The edit-test loop: everything but the tests marked slow (full paper-budget runs).
test-fast: venv lint
	$(PY) -m pytest tests -m 'not slow'

# The core, the baselines and the module built with AddressSanitizer and
# UndefinedBehaviorSanitizer; ctest and pytest run under them (python loads the ASan
# runtime first through LD_PRELOAD; leaks are not checked, CPython keeps memory on purpose).
# It runs as a build without the extra nlp (sitecustomize hides casadi, also from the
# tests' child processes): CasADi's prebuilt library aborts (SIGABRT, no sanitizer report)
# inside casadi.interpolant and nlpsol under the preloaded runtime, in no agplan code.
SAN_BUILD := build/sanitize
SAN_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g
SAN_ENV := ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:strict_string_checks=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 AGPLAN_TIME_SCALE=4

test-sanitize: venv
	$(PY) -m pip install -q "pybind11>=2.12"
	cmake -S . -B $(SAN_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DAGPLAN_BUILD_PYTHON=ON -DAGPLAN_BUILD_TESTS=ON -DPython_EXECUTABLE=$(abspath $(PY)) \
	  -Dpybind11_DIR="$$($(PY) -c 'import pybind11; print(pybind11.get_cmake_dir())')" \
	  -DCMAKE_CXX_FLAGS="$(SAN_FLAGS)" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
	  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
	cmake --build $(SAN_BUILD) -j $(JOBS)
	cd $(SAN_BUILD) && $(SAN_ENV) ctest --output-on-failure -j $(JOBS)
	rm -rf $(SAN_BUILD)/pkg && mkdir -p $(SAN_BUILD)/pkg
	cp -r --no-dereference python/agplan $(SAN_BUILD)/pkg/ && rm -f $(SAN_BUILD)/pkg/agplan/_core*.so
	cp $(SAN_BUILD)/_core*.so $(SAN_BUILD)/pkg/agplan/
	mkdir -p $(SAN_BUILD)/nonlp && printf 'import sys\nsys.modules["casadi"] = None\n' \
	  > $(SAN_BUILD)/nonlp/sitecustomize.py
	$(SAN_ENV) LD_PRELOAD="$$(g++ -print-file-name=libasan.so) $$(g++ -print-file-name=libubsan.so)" \
	  PYTHONPATH=$(abspath $(SAN_BUILD)/pkg):$(abspath $(SAN_BUILD)/nonlp) \
	  $(PY) -m pytest tests -q -p no:cacheprovider -rf

bench: venv
	$(PY) benchmarks/bench_exp1.py --out out/bench

clean:
	rm -rf build out $(VENV)
