# Quick start: `make demo` (set-up plus the main job) and `make test` (set-up plus every test).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
MODEL_STAMP := $(VENV)/.installed-model

.PHONY: setup demo lint test test-portable model check-model sweep study seeds golden golden-paper envelope readings range range-knee split-table shapes report bench clean

setup: $(STAMP)

# (Re)create the virtual environment whenever pyproject.toml changes.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The main job: replay the designed gait 1 at 0.5 m/s of the committed validated range on the
# nominal robot, under the robot's servo, check it and record the replay for Rerun; it fails
# unless every check passes. (Without --ensemble 0 the command also replays the range's
# ensemble of robots with model errors and gives the range's verdict.)
demo: setup
	$(BIN)/validate --gait 1 --speed 0.5 --ensemble 0 --rrd build/demo.rrd

# Style and static errors (ruff, configured in pyproject.toml); `make test` runs it first.
lint: setup
	$(BIN)/ruff check .

test: lint
	$(BIN)/python -m pytest -q

# make test under each of the BLAS kernels a user's CPU may select (OpenBLAS's Haswell, SkylakeX
# and Sandybridge): no result may tip on how a kernel rounds.
test-portable: lint
	for kernel in Haswell SkylakeX Sandybridge; do \
		echo "== OPENBLAS_CORETYPE=$$kernel"; \
		OPENBLAS_CORETYPE=$$kernel $(BIN)/python -m pytest -q || exit 1; \
	done

# The model builder needs dm_control, an optional extra installed only for these two targets.
$(MODEL_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,model]'
	touch $(MODEL_STAMP)

model: $(MODEL_STAMP)
	$(BIN)/python -m design.model_builder

check-model: $(MODEL_STAMP)
	$(BIN)/python -m design.model_builder --check

# Feasible-speed map of both gaits by continuation (reports/feasibility.json and its Fig. 8,
# reports/figures/cost_vs_speed.png; the golden table is reports/golden_feasibility.json).
sweep: setup
	$(BIN)/optimise sweep --gait 1 2 --speeds 0.1:1.2:0.02 --profile paper

# The design study of the report: both gaits' feasible speeds against the knee torque limit
# (reports/study_knee_torque.json and reports/figures/study_knee_torque.png; Ctrl-C, then the
# same command with --resume, continues it). Deterministic: running it twice gives no diff.
study: setup
	$(BIN)/optimise study --param knee_torque=5:30:5 --gait 1 2 --speeds 0.1:1.2:0.05 --profile paper

# Re-derive the shipped seeds (optimise/seeds/): a continuation sweep on the 0.05 m/s grid, then
# every grid speed re-solved cold from those seeds, whose solutions (and solve grids) are shipped.
seeds: setup
	$(BIN)/optimise sweep --gait 1 2 --speeds 0.1:1.2:0.05 --profile paper --write-seeds \
		--out build/seeds_feasibility.json --figure build/seeds_cost.png
	$(BIN)/optimise table --gait 1 2 --speeds 0.1:1.2:0.05 --profile paper --write-seeds \
		--out build/seeds_table.json

# The golden tables of the regression tests, both profiles. Paper profile
# (reports/golden_feasibility.json): every 0.05 m/s grid speed solved cold from the shipped seeds,
# each feasible row replayed in MuJoCo for 10 steps, the verdicts in
# reports/golden_validation.json. Walkable profile: make range. Deterministic: running it twice
# gives no diff.
golden: golden-paper range

# The lower envelope of the paper's problem (reports/envelope.json, optimise.envelope): every
# 0.05 m/s grid speed from the shipped seeds, a profile of fixed double-support durations,
# space-filling starts, the study's and the sweep's continuations and both neighbours' optima,
# the cheapest feasible point of each kept.
# The report's costs come from it. Deterministic: running it twice gives no diff.
envelope: setup
	$(BIN)/optimise envelope --gait 1 2 --speeds 0.1:1.2:0.05 --out reports/envelope.json

# Gait 1's frontier with each reading of the paper flipped alone, from the envelope's point at
# 0.85 m/s (reports/readings.json, optimise.readings; the report's section on it).
readings: setup
	$(BIN)/python -m optimise.readings

golden-paper: setup
	$(BIN)/optimise table --gait 1 2 --speeds 0.1:1.2:0.05 --profile paper --perturbations 5 --out reports/golden_feasibility.json \
		--gait-files build/golden_gaits
	$(BIN)/validate table --feasibility reports/golden_feasibility.json --gait-files build/golden_gaits \
		--out reports/golden_validation.json --figure reports/figures/cost_vs_speed_golden.png

# The validated speed range of the walkable profile (reports/validated_range.json, the designed
# gait files reports/gaits/ and reports/figures/validated_range.png): at each 0.05 m/s speed the
# designer (optimise, judge with the nominal robot, the model-error ensemble, a 3 ms delay and
# the weak plans; raise the margin a failed check maps to, at most 5 times and 3 more while each
# raise improves on the best), the robustness radii and the cost against the paper's optimum.
# Both cores; deterministic.
range: setup
	$(BIN)/design range --gait 1 2 --speeds 0.2:0.9:0.05

# The same range on the robot with 12.5 N*m knee actuators instead of Table IV's 10 (the optimiser
# plans for them, the MuJoCo knees clamp there), from the same anchor and one speed further:
# reports/validated_range_knee12.5.json, its gait files and figure, which make report sets
# beside the range.
range-knee: setup
	$(BIN)/design range --gait 1 2 --speeds 0.2:0.95:0.05 --anchor 0.55 --torque-limit knee=12.5 \
		--gait-dir reports/gaits_knee12.5

# The same table with the constrained double-support split (the report compares the two; ~8 min).
split-table: setup
	$(BIN)/optimise table --gait 1 2 --speeds 0.1:1.2:0.05 --profile paper --split constrained \
		--out reports/feasibility_constrained.json

# The paper's gait shapes at 0.9 m/s beside the free optimum (reports/paper_shapes.json): each
# gait with the paper's double support fixed, and with a slow landing. A few minutes.
shapes: setup
	$(BIN)/python -m optimise.shapes

# The reproduction report, reports/README.md (needs reports/golden_feasibility.json; shows
# reports/study_knee_torque.json and reports/paper_shapes.json when they are there).
report: setup
	$(BIN)/python -m optimise.reproduction

bench: setup
	$(BIN)/python -m optimise.bench
	$(BIN)/python -m validate.bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
