# The two commands a newcomer needs: `make sim` and `make test`. Both install what is missing first.
PY := .venv/bin/python
SIM_ARGS ?=

.PHONY: setup sim test bench mutation clean
setup:
	@bash scripts/setup.sh

sim: setup
	$(PY) -m lta_bringup.run sim $(SIM_ARGS)

test: setup
	$(PY) -m pytest ros2_ws/src

bench: setup
	$(PY) -m lta_sim.benchmark

# Mutation testing of the pure cores with mutmut (docs/testing.md); not part of `make test` or CI.
# A full run takes about 6 to 7 minutes on 2 cores. MUTATION_MODULES narrows it to packages or
# modules, e.g. `make mutation MUTATION_MODULES="lta_bgs lta_estimator.kinematics"`.
# It stages the packages and their tests in build/mutation (scripts/mutmut.cfg says why), runs
# one mutant at a time at the lowest CPU priority, and prints the score per module.
MUTATION_DIR := build/mutation
MUTATION_MODULES ?=
MUTMUT := $(CURDIR)/.venv/bin/mutmut

mutation: setup
	@$(PY) -m pip install -q --disable-pip-version-check -r requirements-dev.txt
	@rm -rf $(MUTATION_DIR) && mkdir -p $(MUTATION_DIR)/tests
	@for p in lta_bgs lta_estimator lta_policies; do \
	  cp -r ros2_ws/src/$$p/$$p $(MUTATION_DIR)/$$p && cp -r ros2_ws/src/$$p/test $(MUTATION_DIR)/tests/$$p; \
	done
	@find $(MUTATION_DIR) -name __pycache__ -prune -exec rm -rf {} +
	@cp scripts/mutmut.cfg $(MUTATION_DIR)/setup.cfg
	@echo "mutmut: running, progress in $(MUTATION_DIR)/run.log"
	@cd $(MUTATION_DIR) && nice -n 19 $(MUTMUT) run --max-children 1 $(foreach m,$(MUTATION_MODULES),'$(m).*') \
	  > run.log 2>&1 || { tail -n 40 run.log; exit 1; }
	@cd $(MUTATION_DIR) && $(MUTMUT) results --all true > results.txt
	@awk '{ n = split($$1, part, "."); module = part[1]; \
	        for (i = 2; i <= n && part[i] !~ /^x(_|ǁ)/; i++) module = module "." part[i]; \
	        status = $$2; for (i = 3; i <= NF; i++) status = status " " $$i; \
	        if (status == "not checked" || status == "skipped") next; \
	        total[module]++; total[part[1]]++; \
	        if (status == "killed" || status == "timeout") { killed[module]++; killed[part[1]]++ } } \
	      END { printf "%-28s %9s %7s\n", "module (package: all)", "killed", "score"; fflush(); \
	            for (m in total) printf "%-28s %4d/%-4d %6.1f%%\n", m, killed[m], total[m], \
	                                    100 * killed[m] / total[m] | "sort"; \
	            close("sort") }' $(MUTATION_DIR)/results.txt
	@echo "survivors: cd $(MUTATION_DIR) && $(MUTMUT) results; $(MUTMUT) show NAME (the diff of one)"

clean:
	rm -rf build .venv
