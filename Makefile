# The two commands of the README. Each builds .venv from nothing when it is missing.
PY      ?= python3.11
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
ARGS    ?=
STRESS_S ?= 3600

.PHONY: run test test-stress lint bench clean chromium

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# torch first, pinned, so pip takes the local CPU build and never a CUDA one.
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[models,test,cluster,ros]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/dressing-console serve $(ARGS)

chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  echo "installing Debian chromium for the browser tests"; \
	  export DEBIAN_FRONTEND=noninteractive; \
	  apt-get update -qq && apt-get install -y -qq --no-install-recommends chromium fonts-liberation libgl1-mesa-dri; }

test: $(STAMP) chromium
	$(BIN)/ruff check console tests benchmarks
	CI=$${CI:-true} HF_HUB_OFFLINE=1 $(BIN)/python -m pytest -q tests

# `make test` with one core kept busy, like a slower machine of our kind. The busy loop is bounded by
# `timeout $(STRESS_S)` and killed when pytest ends, whatever the outcome (or on Ctrl-C).
test-stress: $(STAMP) chromium
	$(BIN)/ruff check console tests benchmarks
	@timeout $(STRESS_S) sh -c 'while :; do :; done' & hog=$$!; \
	trap 'kill $$hog 2>/dev/null' EXIT INT TERM HUP; \
	echo "test-stress: one core kept busy by pid $$hog (at most $(STRESS_S) s)"; \
	CI=$${CI:-true} HF_HUB_OFFLINE=1 $(BIN)/python -m pytest -q tests; rc=$$?; \
	kill $$hog 2>/dev/null; wait $$hog 2>/dev/null; exit $$rc

bench: $(STAMP)
	$(BIN)/dressing-console bench loop --json

# ACT and Diffusion Policy: LeRobot in its own .venv-lerobot (Python >= 3.12, several GB); never touches .venv.
.PHONY: baselines test-baselines
baselines: $(STAMP)
	$(BIN)/dressing-console baselines setup

# Not in CI (it needs .venv-lerobot): ACT trained for a few steps on 2 demos, then one evaluated episode.
test-baselines: baselines
	@d=$$(mktemp -d); trap 'rm -rf "$$d"' EXIT; set -e; \
	$(BIN)/dressing-console demos --count 2 --out "$$d/demos"; \
	$(BIN)/dressing-console baselines train act --demos "$$d/demos" --out "$$d/act" --steps 4 --batch-size 2; \
	HF_HUB_OFFLINE=1 $(BIN)/dressing-console evaluate --policy "lerobot:$$d/act" --trials 1 --angles 30 --json

clean:
	rm -rf $(VENV)
