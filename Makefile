# Set-up from nothing: every target below creates .venv (Python 3.12) on first use, installs
# the pinned dependencies into it, and builds the four ament_python packages with colcon into
# ros2_ws/install (source env.sh to use them).
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
PIP_VERSION := 26.3
PACKAGE_FILES := $(shell find ros2_ws/src -type f -not -path '*/build/*' -not -path '*.egg-info*' \
	-not -path '*__pycache__*')
BUILT := ros2_ws/install/.built
ENV := source ./env.sh &&

.PHONY: demo test bench build clean

# The paper scenario through the ROS graph (lockstep), recorded to bags/, reported from the bag.
demo: $(BUILT)
	$(ENV) fxtsmc bringup --scenario paper68 --control-rate 1000 --physics-rate 10000 --plots

test: $(BUILT)
	$(ENV) python -m pytest

# The benchmark harnesses live in benchmarks/ (not installed with the packages).
bench: $(BUILT)
	$(ENV) python benchmarks/bench.py

build: $(BUILT)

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
		colcon --log-base log build --build-base build --install-base install \
		> log/colcon-build.txt 2>&1 || { cat log/colcon-build.txt; exit 1; }
	mkdir -p ros2_ws/install/ros2cli-fallback
	ln -sf ../fxtsmc_tools/bin/fxtsmc-ros2 ros2_ws/install/ros2cli-fallback/ros2
	touch $@

clean:
	rm -rf $(VENV) ros2_ws/build ros2_ws/install ros2_ws/log
