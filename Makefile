# videoworld: the pipeline, one stage per fragment in stages/ (read them top to bottom:
# data -> tokenizer -> ldm -> ar -> idm -> eval). Every target depends on `setup`.
#
#   make all                 the main job on the CPU default (DOMAIN=go)
#   make test                the test suite (sets everything up from nothing)
#   make ldm DOMAIN=robot    one stage of the robot domain
#   make all TIER=smoke      the whole chain in seconds (configs/smoke)
SHELL := /bin/bash
.DEFAULT_GOAL := help

DOMAIN ?= go
TIER ?= default
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
VW := $(VENV)/bin/videoworld
# the stages that share the cores in `make all`'s lanes (see JOBS below) run with this prefix
VW_LANE := $(if $(LANE_THREADS),OMP_NUM_THREADS=$(LANE_THREADS) )$(VW)
TORCH_SPEC ?= torch==2.13.0
STAMP := $(VENV)/.setup.stamp

ifeq ($(filter $(DOMAIN),go robot),)
$(error DOMAIN=$(DOMAIN) is not known: use DOMAIN=go or DOMAIN=robot)
endif
ifeq ($(filter $(TIER),smoke default paper),)
$(error TIER=$(TIER) is not known: use TIER=smoke, default or paper)
endif

TIER_DIR := $(if $(filter default,$(TIER)),,/$(TIER))
CFG := configs$(if $(filter robot,$(DOMAIN)),/robot)$(TIER_DIR)
export VW_DATA ?= data$(TIER_DIR)
export VW_RUNS ?= runs$(TIER_DIR)
DATA := $(VW_DATA)/$(DOMAIN)
RUNS := $(VW_RUNS)/$(DOMAIN)
# Go has a test split (positions with oracle labels); the robot is tested in the simulator, from
# layouts no split holds, so its shards have train and val only
SPLITS := train val$(if $(filter go,$(DOMAIN)), test)

include stages/setup.mk
include stages/data.mk
-include stages/tokenizer.mk stages/ldm.mk stages/ar.mk stages/idm.mk stages/eval.mk stages/ar_oracle.mk

# `make all` runs the stages in JOBS lanes. The LDM needs only the frames, so with JOBS=2 it
# trains beside the tokenizer, its exports and the video-only AR, each with LANE_THREADS torch
# thread(s); the AR and the IDM wait for the LDM's codes (then side by side, one thread each),
# and the eval for every stage, on every core.
# JOBS=1 runs the stages one by one on every core, as `make <stage>` always does. It is the
# paper tier's default (its stages each want the whole GPU node) and the robot's: its longest
# stage, the tokenizer's 2500 steps, took 39.6 min at one thread in the lanes (session 26) against
# 15.7 min on both threads one stage at a time (session 16: the chain in 70.9 min).
JOBS ?= $(if $(filter paper,$(TIER))$(filter robot,$(DOMAIN)),1,2)
# the order make starts ready stages in: the stages' own order, so Go's AR takes the lane the
# LDM frees (while the video-only AR still holds the other) and the IDM follows whichever AR ends
# first. Sessions 26-40 named the IDM first, when the AR trained 1000 steps (with the AR first
# the IDM then ran its last ~5 min alone: session 25); at 2500 steps the AR is the longer fit
# (14.2 min against the IDM's 5.9 in session 40's lanes), so it goes first since session 41
# (session 41: the fits ended at 29.6 min, 31.2 in session 40, with bf16 attention as well).
ALL_ORDER = $(ALL_TARGETS)

.PHONY: all help test lint format clean-runs
all: | setup ## the main job: every stage of DOMAIN on the tier's configs
	@$(MAKE) --no-print-directory -j$(JOBS) $(if $(filter 1,$(JOBS)),,LANE_THREADS=1) $(ALL_ORDER)
	@echo "done: $(ALL_TARGETS) for DOMAIN=$(DOMAIN) TIER=$(TIER); runs in $(RUNS), report in $(RUNS)/report.md"

test: setup ## run the test suite (fails if no test ran)
	@$(PY) -m pytest -q $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests: failing"; exit 1; fi; exit $$rc

lint: setup ## ruff check and format check
	$(VENV)/bin/ruff check videoworld data_recipes tests benchmarks
	$(VENV)/bin/ruff format --check videoworld data_recipes tests benchmarks

format: setup ## ruff format in place
	$(VENV)/bin/ruff format videoworld data_recipes tests benchmarks
	$(VENV)/bin/ruff check --fix videoworld data_recipes tests benchmarks

clean-runs: ## remove the runs of DOMAIN and TIER (keeps data)
	rm -rf $(RUNS)

help: ## list the targets
	@echo "usage: make TARGET [DOMAIN=go|robot] [TIER=smoke|default|paper]"
	@grep -hE '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | sort -u | \
	  awk 'BEGIN {FS = ":.*## "}; {printf "  %-14s %s\n", $$1, $$2}'
