# The two commands a fresh machine needs: `make demo` and `make test` (both set up first).
SHELL := /bin/bash
ENV := source scripts/env.sh
DEMO_ARGS ?=
PYTEST_ARGS ?=
STUDY_ARGS ?=
PROFILE_ARGS ?=
# pytest-xdist workers (each on a DDS domain of its own: tests/conftest.py). make test: three
# on two cores, as a worker waiting on its processes or on discovery leaves its core to the
# others (the tier 339 s against 391 s with two, back to back); make check (no processes):
# one per core
TEST_JOBS ?= 3
CHECK_JOBS ?= 2
# the tests on all workers (--dist loadscope: tests/conftest.py's scheduler hands out whole
# modules, or single tests of the modules that allow it, longest first); the ones that load
# the machine on purpose (marked serial) after, alone
PYTEST := python -m pytest --durations=15
# the modules holding serial tests: the serial tier collects only them (collecting the whole
# suite to deselect all but one test took 3 s more)
SERIAL_MODULES = $(shell grep -l 'mark\.serial' tests/*.py src/*/test/*.py)

.PHONY: setup build demo test check unit lint bench profile study clean

setup:
	@bash scripts/setup.sh

build: setup

demo: setup
	@$(ENV) && python -m mm_bringup.demo $(DEMO_ARGS)

lint: setup
	@$(ENV) && ruff check src tests bench scripts

test: setup
	@$(ENV) && ruff check src tests bench scripts \
	  && $(PYTEST) -n $(TEST_JOBS) --dist loadscope -m "not serial" $(PYTEST_ARGS) \
	  && $(PYTEST) -m serial $(PYTEST_ARGS) $(SERIAL_MODULES)

# The inner loop: ruff, the packages' unit tests and the in-process tests (no processes, no DDS),
# but those that run the closed loop for more than a few seconds (slow)
check: setup
	@$(ENV) && ruff check src tests bench scripts \
	  && $(PYTEST) -n $(CHECK_JOBS) -m "not process and not serial and not slow" $(PYTEST_ARGS)

unit: setup
	@$(ENV) && python -m pytest src $(PYTEST_ARGS)

bench: setup
	@$(ENV) && python bench/run_all.py

profile: setup
	@$(ENV) && python bench/profile.py $(PROFILE_ARGS)

study: setup
	@$(ENV) && python -m mm_analysis.study $(STUDY_ARGS)

clean:
	rm -rf build install log .stamps
