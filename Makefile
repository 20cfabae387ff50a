# Set-up from nothing: every target below creates .venv (Python 3.12) on first use and
# installs the pinned dependencies and the four packages into it.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
PIP_VERSION := 26.3
PACKAGES := fxtsmc_msgs_py fxtsmc_controller fxtsmc_sim fxtsmc_tools
PACKAGE_FILES := $(shell find $(addprefix ros2_ws/src/,$(PACKAGES)) -type f \
	-not -path '*/build/*' -not -path '*.egg-info*' -not -path '*__pycache__*')
ENV := source ./env.sh &&

.PHONY: demo test bench venv clean

# The paper scenario through the ROS graph (lockstep), recorded to bags/, reported from the bag.
demo: $(VENV)/.packages
	$(ENV) fxtsmc bringup --scenario paper68 --control-rate 1000 --physics-rate 10000 --plots

test: $(VENV)/.packages
	$(ENV) python -m pytest

bench: $(VENV)/.packages
	$(ENV) python -m fxtsmc_tools.bench

venv: $(VENV)/.packages

# Python 3.12 from pyenv (the ROS wheels are cp312); python3.12 elsewhere.
$(VENV)/.deps: requirements.txt constraints.txt
	PYENV_VERSION=3.12 python3.12 -m venv $(VENV)
	$(PY) -m pip install --quiet pip==$(PIP_VERSION)
	$(PY) -m pip install --quiet -r requirements.txt -c constraints.txt
	touch $@

$(VENV)/.packages: $(VENV)/.deps $(PACKAGE_FILES)
	rm -rf $(addsuffix /build,$(addprefix ros2_ws/src/,$(PACKAGES)))
	$(PY) -m pip install --quiet --no-deps --no-build-isolation --force-reinstall \
		$(addprefix ./ros2_ws/src/,$(PACKAGES))
	rm -rf $(addsuffix /build,$(addprefix ros2_ws/src/,$(PACKAGES))) ros2_ws/src/*/*.egg-info
	touch $@

clean:
	rm -rf $(VENV) ros2_ws/build ros2_ws/install ros2_ws/log
