# EH tracking stack. Every target creates what it needs (.venv, editable
# installs) from nothing. ROS traffic stays on this machine by default:
# override ROS_AUTOMATIC_DISCOVERY_RANGE / ROS_DOMAIN_ID on a real robot.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PACKAGES := eh_msgs_py eh_plant_sim eh_reference eh_controller eh_bag eh_bringup eh_live

export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
# ROS_DOMAIN_ID is not fixed here: every test, the bringup and each
# benchmark lease a free domain of their own (eh_msgs_py.runtime.environment), so
# concurrent runs never see each other. Set it to pin one on a robot.
export PYTHONDONTWRITEBYTECODE := 1
export MPLBACKEND := Agg

.PHONY: all venv demo figure test lint typecheck pytest bench colcon clean help

help:
	@echo "make demo   - closed loop on the simulator, recorded, with its report"
	@echo "make test   - ruff, mypy and the test suite"
	@echo "make figure - regenerate docs/img/tracking.png (the demo's lockstep run and its report)"
	@echo "make bench  - benchmarks (print figures, assert nothing)"
	@echo "make colcon - colcon build of the workspace into build/ install/"
	@echo "make clean  - remove build products (keeps .venv)"

venv: $(STAMP)

$(STAMP): requirements.txt $(foreach p,$(PACKAGES),src/$(p)/setup.py)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check "$$(grep '^pip==' requirements.txt)"
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
	    $(foreach p,$(PACKAGES),-e src/$(p))
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/eh-bringup demo

# The README's picture: the demo's run (lockstep, 10 s; eh-bringup writes its eh-bag report into
# the run folder) and the report's tracking plot reduced to a 64-colour PNG (committed).
FIGURE_DIR := out/figure
figure: $(STAMP)
	rm -rf $(FIGURE_DIR)
	$(VENV)/bin/eh-bringup run --mode lockstep --duration 10 --quiet \
	    --bag $(FIGURE_DIR)/bag --run-dir $(FIGURE_DIR)/run
	mkdir -p docs/img
	$(PY) -c "from PIL import Image; Image.open('$(FIGURE_DIR)/run/report/tracking.png').convert('RGB')\
	    .quantize(64).save('docs/img/tracking.png', optimize=True)"
	@ls -l docs/img/tracking.png

test: lint typecheck pytest

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests
	$(VENV)/bin/ruff format --check src tests

# The container in mypy's strict mode without the project's relaxation for rclpy's unannotated calls,
# and without an explicit Any (its errors only: the modules it imports are checked by the first run).
typecheck: $(STAMP)
	$(VENV)/bin/mypy
	$(VENV)/bin/mypy --strict --disallow-any-explicit --follow-imports=silent src/eh_bringup/eh_bringup/container.py

pytest: $(STAMP)
	$(VENV)/bin/pytest

bench: $(STAMP)
	$(PY) -m eh_bringup.bench

colcon: $(STAMP)
	source $(VENV)/bin/activate && colcon build --symlink-install

clean:
	rm -rf build install log .pytest_cache .mypy_cache .ruff_cache
