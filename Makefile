# Soft-manipulator ROS 2 stack: developer entry points.
#   make setup   create .venv (python3.11) if absent, install the pinned requirements and the four
#                packages editable; idempotent (a stamp file tracks requirements.txt and setup.py files)
#   make test    ruff + pytest over src/*/test and tests/ (prints pytest's summary)
#   make demo    run the demo (scripts/demo.sh)
#   make colcon  colcon build into build/ and install/ (ros2 run layout: install/<pkg>/lib/<pkg>/)
#   make bench   run every benchmarks/*.py
#   make lint    ruff check (make format: ruff format --check)

SHELL := /bin/bash
.SHELLFLAGS := -euo pipefail -c
.DEFAULT_GOAL := help

PYTHON ?= python3.11
VENV := $(CURDIR)/.venv
PY := $(VENV)/bin/python
PKGS := soft_model soft_drivers soft_perception soft_control
STAMP := $(VENV)/.setup.stamp
# Hard cap for the whole pytest run [s] (ARCHITECTURE: make test stays under 20 min on 2 cores);
# every single test also has a timeout (pytest-timeout, 300 s by default, see pyproject.toml).
TEST_TIMEOUT ?= 1800
PYTEST_ARGS ?=
# what pytest runs (override for a subset: make test TEST_PATHS=tests/test_colcon.py)
TEST_PATHS ?= src/*/test tests

export VIRTUAL_ENV := $(VENV)
export PATH := $(VENV)/bin:$(PATH)
# ROS_NOTES: colcon and the ament index need the venv as a prefix when ROS is not installed system-wide.
export AMENT_PREFIX_PATH := $(VENV)$(if $(AMENT_PREFIX_PATH),:$(AMENT_PREFIX_PATH))
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: help setup test lint format demo colcon bench clean

help:
	@echo "targets: setup test demo colcon bench lint format clean"

$(PY):
	@echo ">>> creating $(VENV) with $(PYTHON)"
	@$(PYTHON) -c 'import sys; assert sys.version_info[:2] == (3, 11), f"need Python 3.11, got {sys.version}"'
	$(PYTHON) -m venv $(VENV)

$(STAMP): requirements.txt $(foreach p,$(PKGS),src/$(p)/setup.py src/$(p)/setup.cfg) \
		interfaces/tf2_msgs/CMakeLists.txt scripts/build_tf2_msgs.sh | $(PY)
	$(PY) -m pip install --disable-pip-version-check $$(grep -E '^(pip|setuptools|wheel)==' requirements.txt)
	$(PY) -m pip install --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --disable-pip-version-check --no-deps --no-build-isolation \
		$(foreach p,$(PKGS),-e src/$(p))
	@# tf2_msgs/msg/TFMessage has no wheel: generate and build it from the rosidl wheels (~35 s)
	bash scripts/build_tf2_msgs.sh $(VENV)
	@# compile the numba kernels once (cached next to the sources) instead of in every first node/test
	$(PY) -m soft_model.tools.warmup
	@touch $@

setup: $(STAMP)
	@# headless Chromium (Debian package) for the report's browser test in tests/test_residual.py
	@command -v chromium >/dev/null 2>&1 || { \
		if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
			apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium; \
		else echo ">>> chromium missing and not root: the report's browser test skips (apt-get install chromium)"; fi; }

lint: setup
	ruff check .

format: setup
	ruff format --check .

test: setup
	@status=0; \
	echo ">>> ruff check"; ruff check . || status=1; \
	echo ">>> pytest"; \
	ROS_LOG_DIR=$$(mktemp -d /tmp/soft_ros_log.XXXXXX) \
	timeout --kill-after=30 $(TEST_TIMEOUT) \
		$(PY) -m pytest -ra --durations=10 -m "not heavy" $(PYTEST_ARGS) $(TEST_PATHS) || status=$$?; \
	if [ $$status -ne 0 ]; then echo ">>> make test: FAILED (status $$status)"; else echo ">>> make test: OK"; fi; \
	exit $$status

demo: setup
	bash scripts/demo.sh

colcon: setup
	colcon --log-base log build --base-paths src --build-base build --install-base install
	@echo ">>> built; use: export AMENT_PREFIX_PATH=$(VENV); source install/setup.bash"

bench: setup
	@shopt -s nullglob; files=(benchmarks/*.py); \
	if [ $${#files[@]} -eq 0 ]; then echo "no benchmarks/*.py yet"; exit 0; fi; \
	mkdir -p benchmarks/results; \
	for f in "$${files[@]}"; do echo ">>> $$f"; $(PY) "$$f"; done

clean:
	rm -rf build install log .pytest_cache .ruff_cache
