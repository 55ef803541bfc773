# omnimimic-jax developer commands. `make install` once, then `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
SET ?= trot_pace_canter_pronk
VARIANT ?= R3
SEEDS ?= inverse_dynamics
SEED_DIR ?= motion_bank/tracked_seeds
LABELS_OUT ?= $(if $(filter tracked,$(SEEDS)),motion_bank/labels_tracked,motion_bank/labels)
EXPERIMENT ?= trot_pace_canter_pronk
# Test processes (pytest-xdist; 0 runs in this process). Whole files go to one worker (loadfile), so a
# file's tests keep sharing the trainers they compiled in-process (the two-device test reuses the smoke test's);
# in collection order, which tests/conftest.py makes heaviest file first.
TEST_WORKERS ?= 2

.PHONY: install test lint format labels train demo bench inspect clean device-wheels

install:  ## virtual environment in .venv with the package and its dev tools (CPU JAX)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install -e ".[dev]"

device-wheels:  ## the GPU machine's missing wheels in .whl/ (carry it), without what it never imports
	bash ../shared/tools/device-wheels.sh
	$(BIN)/python experiments/jobs/slim_wheels.py .whl

test:  ## the test suite (CPU, small batches)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder

lint:  ## ruff lint and format check
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format:
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

inspect:  ## statistics and plots of a motion set
	$(BIN)/python -m experiments.inspect_motions $(SET)

labels:  ## physical label bank (DMA) on the CPU: motion_bank/labels/<gait>.npz (SEEDS=tracked: labels_tracked/)
	$(BIN)/python -m experiments.make_labels --set $(SET) --variant $(VARIANT) --seeds $(SEEDS) \
		--out $(LABELS_OUT) $(if $(filter tracked,$(SEEDS)),--seed-dir $(SEED_DIR))

train:  ## train a named experiment (see experiments/configs.py)
	$(BIN)/python -m experiments.train $(EXPERIMENT)

POLICY ?= assets/policies/trot_pace_canter_pronk
GAIT ?= trot
COMMAND ?= 1 0 0
demo:  ## play the shipped four-gait policy in native MuJoCo (viewer with a display, else headless)
	$(BIN)/python -m experiments.play $(POLICY) --gait $(GAIT) --command $(COMMAND)

bench:  ## CPU benchmarks (GPU ones: benchmarks/env_step.py, train_throughput.py; see RESULTS.md)
	$(BIN)/python -m benchmarks.labels

clean:
	rm -rf runs/inspect .pytest_cache .ruff_cache
