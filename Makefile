# The two commands a fresh machine needs: `make demo` and `make test` (both set up first).
SHELL := /bin/bash
ENV := source scripts/env.sh
DEMO_ARGS ?=
PYTEST_ARGS ?=
STUDY_ARGS ?=
PROFILE_ARGS ?=

.PHONY: setup build demo test unit lint bench profile study clean

setup:
	@bash scripts/setup.sh

build: setup

demo: setup
	@$(ENV) && python -m mm_bringup.demo $(DEMO_ARGS)

lint: setup
	@$(ENV) && ruff check src tests bench scripts

test: setup
	@$(ENV) && ruff check src tests bench scripts && python -m pytest $(PYTEST_ARGS)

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
