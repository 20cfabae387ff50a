# Set-up from nothing: every target below creates .venv (Python 3.12) on first use, installs
# the pinned dependencies into it, builds the ament_python packages with colcon into
# ros2_ws/install, and builds the interface packages no ROS install provides here
# (ros2_ws/interfaces: tf2_msgs) into ros2_ws/install/fallback (source env.sh to use them);
# build and test also install the suite's Node packages (tests/js).
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
PIP_VERSION := 26.3
PACKAGE_FILES := $(shell find ros2_ws/src -type f -not -path '*/build/*' -not -path '*.egg-info*' \
	-not -path '*__pycache__*')
BUILT := ros2_ws/install/.built
INTERFACE_FILES := $(shell find ros2_ws/interfaces -type f)
FALLBACK := ros2_ws/install/fallback
FALLBACK_BUILD := ros2_ws/build/fallback
FALLBACK_BUILT := $(FALLBACK)/.built
JS_DEPS := tests/js/node_modules/.package-lock.json
ENV := source ./env.sh &&

.PHONY: demo test test-fast bench build docs clean view-screenshots browser browser-where-possible
# The suite runs in TEST_WORKERS pytest-xdist processes, a file per worker at a time (--dist
# loadfile: a module's shared run is made once), the longest files first (tests/conftest.py); each
# worker takes ROS domains of its own (tests/helpers/domains.py). TEST_WORKERS=0 (the default)
# runs it in one process: with two workers on two cores a free-running graph test was still seen
# to fail (docs/testing.md), and a flake is a bug to fix, not a run to repeat.
TEST_WORKERS ?= 0
PYTEST_PARALLEL = $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile)

# The paper scenario through the ROS graph (lockstep), recorded to bags/, reported from the bag.
demo: $(BUILT) $(FALLBACK_BUILT)
	$(ENV) fxtsmc bringup --scenario paper68 --control-rate 1000 --physics-rate 10000 --plots
	@echo "To watch a run live in a browser and tune it from there (docs/view.md):"
	@echo "  source env.sh && fxtsmc bringup --scenario paper68 --mode free --real-time-factor 0.5 --duration 60 --view"
	@echo "and to replay this run's bag in the same page: fxtsmc view bags/<the bag above>"

test: $(BUILT) $(FALLBACK_BUILT) $(JS_DEPS) browser-where-possible
	$(ENV) python -m pytest $(PYTEST_PARALLEL)

# The inner loop (README): every test not marked slow (tests/conftest.py gives the markers).
test-fast: $(BUILT) $(FALLBACK_BUILT) $(JS_DEPS)
	$(ENV) python -m pytest -m "not slow" $(PYTEST_PARALLEL)

# The documentation site (mkdocs.yml) into site/, strict: a broken link or a page left out fails.
docs: $(VENV)/.deps
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --quiet

# The benchmark harnesses live in benchmarks/ (not installed with the packages).
bench: $(BUILT) $(FALLBACK_BUILT)
	$(ENV) python benchmarks/bench.py

build: $(BUILT) $(FALLBACK_BUILT) $(JS_DEPS)

# The browser the live view's tests drive (tests/test_view.py: skipped, with the reason, without
# it): Debian's chromium and its driver, a system package (as root, or through sudo).
browser:
	$$( [ "$$(id -u)" = 0 ] || echo sudo -n ) apt-get update && \
		$$( [ "$$(id -u)" = 0 ] || echo sudo -n ) apt-get install -y chromium chromium-driver

# `make test` installs it where it can (root, or sudo without a password, and apt); elsewhere it
# says so once and the browser tests are skipped with the reason.
browser-where-possible:
	@{ command -v chromium && command -v chromedriver; } >/dev/null 2>&1 || $(MAKE) --no-print-directory browser \
		>/dev/null 2>&1 || echo "make test: chromium could not be installed here (make browser): the browser tests skip"

# docs/view_live.png and docs/view_replay.png, taken by the browser tests of the live view.
view-screenshots: $(BUILT) $(FALLBACK_BUILT)
	$(ENV) FXTSMC_VIEW_SCREENSHOTS=docs python -m pytest tests/test_view.py -m browser -q

# Python 3.12 from pyenv (the ROS wheels are cp312); python3.12 elsewhere.
$(VENV)/.deps: requirements.txt constraints.txt
	PYENV_VERSION=3.12 python3.12 -m venv $(VENV)
	$(PY) -m pip install --quiet pip==$(PIP_VERSION)
	$(PY) -m pip install --quiet -r requirements.txt -c constraints.txt
	touch $@

# colcon as on a full ROS install: executables in install/<pkg>/lib/<pkg>/ (for `ros2 run`),
# the ament index in install/<pkg>/share/. Our `ros2` goes into a folder that env.sh puts at
# the end of PATH, and only where no other `ros2` exists, so a real ros2cli always wins.
$(BUILT): $(VENV)/.deps $(PACKAGE_FILES)
	# Fresh copies of the packages' modules: colcon would keep an installed module whose source
	# is gone (e.g. the harnesses moved to benchmarks/).
	rm -rf ros2_ws/src/*/build ros2_ws/src/*/*.egg-info ros2_ws/build/*/build/lib \
		ros2_ws/install/*/lib/python3*/site-packages/fxtsmc_*
	mkdir -p ros2_ws/log
	source $(VENV)/bin/activate && cd ros2_ws && \
		colcon --log-base log build --base-paths src --build-base build --install-base install \
		> log/colcon-build.txt 2>&1 || { cat log/colcon-build.txt; exit 1; }
	mkdir -p ros2_ws/install/ros2cli-fallback
	ln -sf ../fxtsmc_ros2cli/bin/fxtsmc-ros2 ros2_ws/install/ros2cli-fallback/ros2
	touch $@

# tf2_msgs (TFMessage, for /tf and /tf_static) where nothing provides it: built from
# ros2_ws/interfaces with the rosidl wheels against the venv's geometry_msgs, into a folder that
# env.sh puts at the end of the paths, and only where no other tf2_msgs is on
# AMENT_PREFIX_PATH, so that a ROS install's own always wins. Where one is found now, nothing is
# built (and the check is made again next time). The wheels' exported CMake targets name the
# Python headers of the host that built them: ros_wheels_host_paths.cmake puts this machine's
# in their place.
$(FALLBACK_BUILT): $(VENV)/.deps $(INTERFACE_FILES)
	@if prefix=$$(AMENT_PREFIX_PATH="$(CURDIR)/$(VENV)$${AMENT_PREFIX_PATH:+:$$AMENT_PREFIX_PATH}" \
			sh ros2_ws/interfaces/ament_prefix_of.sh tf2_msgs); then \
		echo "tf2_msgs: $$prefix provides it; ros2_ws/interfaces not built"; \
	else \
		rm -rf $(FALLBACK_BUILD) $(FALLBACK) && mkdir -p ros2_ws/log && \
		source $(VENV)/bin/activate && \
		env -u CMAKE_PREFIX_PATH AMENT_PREFIX_PATH="$(CURDIR)/$(VENV)" \
		colcon --log-base ros2_ws/log build --base-paths ros2_ws/interfaces \
			--build-base $(abspath $(FALLBACK_BUILD)) --install-base $(abspath $(FALLBACK)) \
			--cmake-args -DCMAKE_PROJECT_INCLUDE="$(CURDIR)/ros2_ws/interfaces/ros_wheels_host_paths.cmake" \
			> ros2_ws/log/colcon-build-interfaces.txt 2>&1 \
			|| { cat ros2_ws/log/colcon-build-interfaces.txt; exit 1; }; \
		touch $@; \
	fi

# Foxglove's own decoders for the suite (tests/js: @mcap/core, @foxglove/rosmsg2-serialization, ...,
# run by Node 20): installed once from the committed lock file, offline from then on.
$(JS_DEPS): tests/js/package.json tests/js/package-lock.json
	cd tests/js && npm ci --no-audit --no-fund --loglevel=error
	touch $@

clean:
	rm -rf $(VENV) ros2_ws/build ros2_ws/install ros2_ws/log tests/js/node_modules
