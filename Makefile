# Quick start: `make demo` plans Experiment 1, `make test` runs every test. Both install
# what is missing first (Debian packages, then a virtual environment in .venv).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
APT_PACKAGES := g++ cmake ninja-build libeigen3-dev libompl-dev libgtest-dev \
  libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
SOURCES := $(shell find cpp baselines python -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.py' -o -name '*.pyi' \) 2>/dev/null) CMakeLists.txt pyproject.toml
JOBS ?= 2

.PHONY: all deps venv demo test ctest pytest bench clean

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

demo: venv
	$(VENV)/bin/agplan plan --experiment 1 --seed 1 --out out/demo

ctest: deps
	cmake -S . -B build/ctest -G Ninja -DCMAKE_BUILD_TYPE=Release -DAGPLAN_BUILD_PYTHON=OFF -DAGPLAN_BUILD_TESTS=ON >/dev/null
	cmake --build build/ctest -j $(JOBS)
	cd build/ctest && ctest --output-on-failure -j $(JOBS)

pytest: venv
	$(PY) -m pytest tests

test: ctest pytest

bench: venv
	$(PY) benchmarks/bench_exp1.py --out out/bench

clean:
	rm -rf build out $(VENV)
