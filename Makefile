# The two commands a newcomer needs: `make sim` and `make test`. Both install what is missing first.
PY := .venv/bin/python
SIM_ARGS ?=

.PHONY: setup sim test bench clean
setup:
	@bash scripts/setup.sh

sim: setup
	$(PY) -m lta_bringup.run sim $(SIM_ARGS)

test: setup
	$(PY) -m pytest ros2_ws/src

bench: setup
	$(PY) -m lta_sim.benchmark

clean:
	rm -rf build .venv
