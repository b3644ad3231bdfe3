# Set-up and everyday targets. Each target creates .venv on first use and installs the project.
PYTHON ?= python3
VENV ?= .venv
TORCH_SPEC ?= torch==2.13.0
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT ?= build/demo

export OMP_NUM_THREADS ?= 1
# Python caches compiled modules (__pycache__, git-ignored). An environment that turns that off makes every
# process compile what it imports again: torch and transformers' Qwen3-VL alone cost 9 s per process, and a
# test run starts hundreds of processes.
unexport PYTHONDONTWRITEBYTECODE

.PHONY: demo demo-corpus demo-paper-corpus test test-fast test-all lint bench install clean schema lock

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

# Torch first, pinned to the local CPU build, so the loose range in pyproject never pulls a CUDA build;
# then every extra at the exact versions of requirements.lock (pyproject.toml holds ranges).
LOCK ?= requirements.lock
EXTRAS ?= all,dev
# --no-compile: pip would byte-compile every module of every wheel (torch alone: 37 s of a 49 s install
# here); Python compiles the modules actually imported on first use instead, once (see above).
$(STAMP): pyproject.toml $(LOCK) | $(BIN)/python
	$(BIN)/pip install -q --no-compile "$(TORCH_SPEC)"
	$(BIN)/pip install -q --no-compile -c $(LOCK) -e ".[$(EXTRAS)]"
	touch $(STAMP)

# The lock from the venv as it is now (after changing a range and installing): every package but torch
# (TORCH_SPEC) and this project.
lock: $(STAMP)
	@{ sed -n '1,2p' $(LOCK); $(BIN)/pip freeze --exclude-editable | grep -v -i -e '^torch==' -e '^mmabc-dataengine'; } > $(LOCK).new
	mv $(LOCK).new $(LOCK)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/dataengine demo --out $(DEMO_OUT)
	OMP_NUM_THREADS=1 $(BIN)/mmabc train --mixture $(DEMO_OUT)/mixture.json --config tiny --steps 200 \
		--holdout 0.2 --lr-expert 1e-3 --lr-backbone 3e-4 --out $(DEMO_OUT)/ckpt --force
	OMP_NUM_THREADS=1 $(BIN)/mmabc eval --checkpoint $(DEMO_OUT)/ckpt --mixture $(DEMO_OUT)/mixture.json
	OMP_NUM_THREADS=1 $(BIN)/mmabc sample --checkpoint $(DEMO_OUT)/ckpt --dataset $(DEMO_OUT)/ros2-mcap/dataset \
		--episode 0 --frame 10 --plot $(DEMO_OUT)/sample.png
	@echo "tiny MM-ABC checkpoint: $(DEMO_OUT)/ckpt; predicted vs recorded chunk (a training episode): $(DEMO_OUT)/sample.png"

# Every corpus embodiment from its real URDF (../shared/data/urdf): synth -> corpus build (convert, validate,
# mix, report) -> the tiny model trained on the mixture.
CORPUS_OUT ?= build/demo_corpus
demo-corpus: $(STAMP)
	$(BIN)/dataengine synth $(CORPUS_OUT)/src --robot all --episodes 3 --duration 8
	$(BIN)/dataengine corpus build $(CORPUS_OUT)/src/corpus.yaml
	OMP_NUM_THREADS=1 $(BIN)/mmabc train --mixture $(CORPUS_OUT)/src/corpus/mixture.json --config tiny --steps 60 \
		--lr-expert 1e-3 --lr-backbone 3e-4 --out $(CORPUS_OUT)/ckpt --force
	@echo "corpus: $(CORPUS_OUT)/src/corpus (report: $(CORPUS_OUT)/src/corpus/report/index.html); checkpoint: $(CORPUS_OUT)/ckpt"

# The replicas of the paper corpus's public sources (ABC-130k, DROID, RoboCOIN early and Split ALOHA at
# 30 and 50 fps, InternData-A1 x5, BEHAVIOR-1K 2025 and 2026, HIW-500, Galaxea, AgiBot World Beta and 2026,
# RealSource, Hy-Embodied: 18 profiles), each converted by its shipped contract, validated, mixed and
# reported. The raw releases (ABC-130k MCAP, DROID RLDS) repeat their ports' episodes: `synth --dataset`.
demo-paper-corpus: $(STAMP)
	$(BIN)/dataengine synth $(CORPUS_OUT)/paper --dataset all --episodes 3 --duration 10
	$(BIN)/dataengine corpus build $(CORPUS_OUT)/paper/corpus.yaml
	@echo "corpus: $(CORPUS_OUT)/paper/corpus (report: $(CORPUS_OUT)/paper/corpus/report/index.html)"

# `make test` is what CI runs (.ci/run): everything, the slow kill -9 runs included. `make test-all` is the
# same; `make test-fast` leaves the `slow` tests out, for the edit-test loop. Test files run on TEST_WORKERS
# pytest-xdist workers (auto: one per core), a whole file per worker so module fixtures are built once, in
# the order conftest.py gives (the longest files first; xdist would otherwise sort them by test count);
# TEST_WORKERS=0 runs them in this process.
TEST_WORKERS ?= auto
PYTEST := $(BIN)/python -m pytest $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder)
test: $(STAMP)
	$(PYTEST)

test-all: test

test-fast: $(STAMP)
	$(PYTEST) -m "not slow"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

bench: $(STAMP)
	@for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done
	@echo "== benchmarks/vs_lerobot.py --source lerobot"; $(BIN)/python benchmarks/vs_lerobot.py --source lerobot
	@echo "== benchmarks/project.py --mix"; $(BIN)/python benchmarks/project.py --mix

schema: $(STAMP)
	$(BIN)/dataengine contract schema --write
	$(BIN)/dataengine corpus schema --write

clean:
	rm -rf build .pytest_cache
