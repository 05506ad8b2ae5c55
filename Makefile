# Quickstart targets. Each creates the virtual environment it needs (Python >= 3.11).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
JOBS ?= 2
# The studies of `make report`: the paper's Section 4 experiments, the as-printed variants, the three
# ablations and the small benchmark. `make report-all` adds the step-size study (dt down to 1e-6 s: half
# the CPU of the rest together), the tuning grids, the control-rate study and the 32-sample benchmark.
MAIN_STUDIES := exp1 exp2 exp3 as_printed ablation_epsilon ablation_objective ablation_noise benchmark benchmark_limited

.PHONY: report report-all test test-fast bench mutate lint clean

# The venv installs with uv (from PyPI): the same packages as pip, in half the time on a fresh machine (43 s
# instead of 93 s for the main install, measured). --compile-bytecode as pip does: without .pyc files (and with
# PYTHONDONTWRITEBYTECODE set) every interpreter compiled numpy, pandas and matplotlib again, 10 s of imports
# instead of 4. Where uv cannot be installed, pip does it all.
INSTALL = if [ -x $(BIN)/uv ]; then $(BIN)/uv pip install -q --compile-bytecode --python $(BIN)/python $(1); \
	else $(BIN)/python -m pip install -q $(1); fi

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q uv || $(BIN)/python -m pip install -q --upgrade pip

$(VENV)/.main: pyproject.toml | $(BIN)/python
	$(call INSTALL,-e .)
	touch $@

$(VENV)/.test: pyproject.toml | $(BIN)/python
	$(call INSTALL,-e ".[test]")
	touch $@

## report: run the paper's experiments, the ablations and the small benchmark into store/results.h5, then build reports/index.html
report: $(VENV)/.main
	$(BIN)/tsm run $(MAIN_STUDIES:%=experiments/%.yaml) --jobs $(JOBS)
	$(BIN)/tsm report

# report-all's studies need the optional optimiser of the search (cma, for worst_case_seeds_cmaes) and the URDF
# arm's extra (Pinocchio, example-robot-data: experiments/panda.yaml and its tuning grids)
$(VENV)/.all: pyproject.toml | $(BIN)/python
	$(call INSTALL,-e ".[search,robots]")
	touch $@

## report-all: every study of experiments/ (with step_size, tuning, servo_rate, the worst_case search, the Panda) and the full benchmark (1120 runs), then the report
report-all: $(VENV)/.all
	$(BIN)/tsm run experiments/*.yaml benchmarks/benchmark_full.yaml benchmarks/benchmark_limited_full.yaml --jobs $(JOBS)
	$(BIN)/tsm report

## test: lint and run the whole test suite, slow tests included (what CI runs): the fast tests on JOBS processes, then the slow ones (signals, kill -9, timing) in one
test: $(VENV)/.test
	$(BIN)/ruff check tsm_pipeline tests benchmarks
	$(BIN)/python -m pytest -q -n $(JOBS) -m "not slow"
	$(BIN)/python -m pytest -q -m slow

## test-fast: lint and run the suite without the tests marked slow (the edit-run loop, under 5 minutes)
test-fast: $(VENV)/.test
	$(BIN)/ruff check tsm_pipeline tests benchmarks
	$(BIN)/python -m pytest -q -n $(JOBS)

## bench: speed of the simulator and of the store
bench: $(VENV)/.test
	$(BIN)/python benchmarks/bench_sim.py
	$(BIN)/python benchmarks/bench_store.py

## mutate: mutation testing of the metrics, run ids, option plumbing, noise, Monte Carlo statistics, gain selection, baseline laws (slow)
# Two passes ([tool.mutmut] in pyproject.toml): mutmut over the Python modules, with the core compiled, then
# tests/mutate_uncompiled.py over control/osc.py and control/jt_pd.py with NUMBA_DISABLE_JIT=1 (mutmut skips
# decorated functions and numba cannot compile its trampolines). Each lists its survivors; the counts and how
# long a run takes: docs/pipeline.md, "Mutation testing".
mutate: $(VENV)/.test
	$(call INSTALL,-e ".[mutate]")
	$(BIN)/mutmut run --max-children $(JOBS)
	$(BIN)/mutmut results
	$(BIN)/python tests/mutate_uncompiled.py run --max-children $(JOBS)
	$(BIN)/python tests/mutate_uncompiled.py results

clean:
	rm -rf $(VENV) .pytest_cache mutants mutants-uncompiled
