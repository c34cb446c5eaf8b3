# Set-up and entry points of cdpr_workspace. Everything goes into a
# project-local venv (.venv); nothing has to be sourced afterwards.
#   make lint   ruff (pyflakes, pycodestyle, import order) over the tree, mypy over the core
#   make test   set up (if needed), lint, and run the test suite
#   make demo   set up (if needed) and run the node on the bundled robot and pose bag
#   make bench  set up (if needed) and run the benchmarks

PYTHON ?= python3
# DDS discovery stays on this machine (loopback only)
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMPS := $(VENV)/.stamps

MSG_SOURCES := $(wildcard msg_defs/msg/*.msg msg_defs/srv/*.srv) msg_defs/CMakeLists.txt msg_defs/package.xml
PKG_SOURCES := setup.py setup.cfg package.xml

.PHONY: setup lint test demo bench clean

setup: $(STAMPS)/kernels

$(STAMPS)/deps: requirements.txt requirements-test.txt
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Python 3.11+ needed, found " + sys.version' 
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt -r requirements-test.txt
	mkdir -p $(STAMPS) && touch $@

$(STAMPS)/msgs: $(STAMPS)/deps $(MSG_SOURCES)
	rm -rf build/msg_defs && mkdir -p build
	AMENT_PREFIX_PATH=$(abspath $(VENV)) cmake -S msg_defs -B build/msg_defs \
	  -DCMAKE_PREFIX_PATH=$(abspath $(VENV)) -DCMAKE_INSTALL_PREFIX=$(abspath $(VENV)) \
	  -DPython3_EXECUTABLE=$(abspath $(PY)) -DBUILD_TESTING=OFF > build/msg_defs.log 2>&1 \
	  || (cat build/msg_defs.log; exit 1)
	cmake --build build/msg_defs -j2 --target install >> build/msg_defs.log 2>&1 \
	  || (tail -50 build/msg_defs.log; exit 1)
	$(PY) -c 'import cdpr_workspace_msgs.msg, cdpr_workspace_msgs.srv'
	touch $@

$(STAMPS)/package: $(STAMPS)/msgs $(PKG_SOURCES)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $@

# Compile every Numba kernel once, here, so that no later start compiles. The cache is
# keyed on a hash of the core's sources (cdpr_workspace/core/_cache.py): it cannot go stale.
CORE_SOURCES := $(shell find cdpr_workspace/core -name '*.py')
$(STAMPS)/kernels: $(STAMPS)/package $(CORE_SOURCES)
	$(PY) -m cdpr_workspace.runtime.warmup
	touch $@

lint: $(STAMPS)/deps
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy

# The core tests (no ROS, CPU-bound, seeded) run on two processes, each test file whole on one (module
# caches stay shared); then everything else, serially: the ROS and DDS tests are timing-sensitive.
test: setup lint
	$(PY) -m pytest test/core -q -n 2 --dist loadfile; core=$$?; \
	$(PY) -m pytest test -q --ignore=test/core && exit $$core

demo: setup
	$(VENV)/bin/cdpr-workspace demo

bench: setup
	$(PY) bench/run.py

clean:
	rm -rf build $(VENV) *.egg-info

# Remove every compiled kernel (never needed for correctness: the cache is keyed on the source).
.PHONY: clean-cache
clean-cache:
	$(PY) -c 'from cdpr_workspace.core._cache import cache_root; import shutil; shutil.rmtree(cache_root(), ignore_errors=True)'
	find cdpr_workspace -name '*.nbi' -delete -o -name '*.nbc' -delete
