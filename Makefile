# The two entry points are `make demo` and `make test`; both set up .venv themselves.
SHELL := /bin/bash
VENV ?= .venv
# The venv as an absolute path, for recipes that change directory (VENV may be either).
VENV_ABS := $(abspath $(VENV))
PY := $(VENV)/bin/python
OBJECT ?= box1
DEMO_OUT ?= out/demo

.PHONY: setup demo test test-unit lint eval bench colcon clean

setup:
	@bash scripts/bootstrap.sh

demo: setup
	@$(VENV)/bin/grasp_demo --object $(OBJECT) --out $(DEMO_OUT) --record $(DEMO_OUT)/bag --record-zstd --foxglove

test: setup
	@bash scripts/run_tests.sh

# The ROS-free tier only (ruff first, as in `make test`): no rclpy, no ROS process.
test-unit: setup
	@bash scripts/run_tests.sh -m unit

lint: setup
	@$(VENV)/bin/ruff check .
	@$(VENV)/bin/ruff format --check .

eval: setup
	@$(VENV)/bin/grasp_eval --scenario thesis-ch3 --out out/eval-ch3

bench: setup
	@for b in benchmarks/*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

colcon: setup
	@cd ros2_ws && "$(VENV_ABS)/bin/colcon" build --base-paths ../src --symlink-install

clean:
	rm -rf out ros2_ws/build ros2_ws/install ros2_ws/log ros2_ws/ros2_ws
