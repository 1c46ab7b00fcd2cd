# The two commands a newcomer needs: `make demo` (the full experiment) and `make test`.
VENV := .venv
BIN := $(VENV)/bin
export AMENT_PREFIX_PATH := $(CURDIR)/$(VENV)
export PYTHONUNBUFFERED := 1

.PHONY: demo test env lint bags bench lock clean

env:
	@bash scripts/bootstrap.sh

demo: env
	$(BIN)/skill_experiment --out out

test: env
	$(BIN)/python -m pytest

lint: env
	$(BIN)/ruff check src tests scripts

bags: env
	$(BIN)/make_expert_bags --out bags

bench: env
	$(BIN)/python scripts/bench_learners.py --out out/bench
	$(BIN)/python scripts/bench_loop.py --out out/bench

lock: env
	$(BIN)/python -m pip freeze --exclude-editable | sort -f > requirements-lock.txt

clean:
	rm -rf out build install log
