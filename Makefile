# Active bevel-tip needle: magnet FE loads -> point loads -> insertion model.
#
#   make                        set up .venv and reproduce the paper into results/
#   make test                   the fast test suite
#   make smoke                  a coarse two-depth end-to-end run into results/smoke/
#   CONFIG=configs/x.toml make  another study into results/<name>/
#   make fe-check               (self-consistent configs) the coupled shapes through the FE
#   make bench                  FE and needle-model benchmarks
#   make tissue                 tissue characterisation on the synthetic records
#   make design                 example: the actuator force for a 50 mm tip deflection
#
# Every output is a real file target; stage stamps (build/<config>/*.json) change
# only when the config values a stage depends on change, so a config edit rebuilds
# what depends on it and nothing else.

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DELETE_ON_ERROR:
# Meshes and sweep manifests are made by pattern rules: keep them (they are results, not scratch).
.SECONDARY:
.DEFAULT_GOAL := reproduce
MAKEFLAGS += --no-builtin-rules

CONFIG ?= configs/paper.toml
STEM := $(basename $(notdir $(CONFIG)))
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
INSTALLED := $(VENV)/.installed
RUN := $(PY) -m pipeline

# One BLAS thread per process: under load, unpinned runs were 4x slower.
export OPENBLAS_NUM_THREADS := 1
export OMP_NUM_THREADS := 1
export MKL_NUM_THREADS := 1
export MPLBACKEND := Agg
export PYTHONHASHSEED := 0

.PHONY: reproduce all test smoke lint bench bench-fem bench-needle tissue design clean distclean venv \
        help fe-check

help:
	@sed -n '2,12p' Makefile

venv: $(INSTALLED)

$(INSTALLED): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e '.[dev]'
	touch $@

test: $(INSTALLED)
	$(PY) -m pytest -q

lint: $(INSTALLED)
	$(VENV)/bin/ruff check .

smoke:
	$(MAKE) CONFIG=configs/smoke.toml reproduce

bench: bench-fem bench-needle

bench-fem: $(INSTALLED)
	$(PY) bench/bench_fem.py

bench-needle: $(INSTALLED)
	$(PY) bench/bench_needle.py

TISSUE_OUT := results/tissue
TISSUE_CODE := $(wildcard tissue/*.py) pipeline/tissue_cli.py
tissue: $(TISSUE_OUT)/tissue-check.json $(TISSUE_OUT)/recovery.csv

$(TISSUE_OUT)/tissue-check.json: configs/paper.toml $(TISSUE_CODE) | $(INSTALLED)
	$(RUN) tissue paper-check --config configs/paper.toml --outdir $(@D)

$(TISSUE_OUT)/recovery.csv: configs/paper.toml $(TISSUE_CODE) | $(INSTALLED)
	$(RUN) tissue recovery --config configs/paper.toml --seeds 100 --out $@

# The design tool (pipeline/design.py): change DESIGN_ARGS for another request.
DESIGN_ARGS ?= actuator --diameter-mm 0.38 --target-tip-mm 50 --distance-from-tip-mm 10
design: $(INSTALLED)
	$(RUN) design $(DESIGN_ARGS) --config $(CONFIG)

clean:
	rm -rf build results meshes

distclean: clean
	rm -rf $(VENV) *.egg-info

# ------------------------------------------------------------ the study ---
# Goals that need the study graph read the config (through targets.mk).
STUDY_GOALS := $(filter-out test lint smoke bench bench-fem bench-needle tissue design clean distclean venv help,$(or $(MAKECMDGOALS),reproduce))

ifneq ($(STUDY_GOALS),)
TARGETS_MK := build/$(STEM)/targets.mk
$(TARGETS_MK): $(CONFIG) $(INSTALLED) pipeline/config.py pipeline/stages.py
	$(RUN) targets --config $(CONFIG) --out $@
include $(TARGETS_MK)

FEM_CODE := $(wildcard fem/*.py fem/data/*) pipeline/fem_stage.py
MODEL_CODE := $(wildcard needle/*.py) pipeline/model_stage.py pipeline/plotting.py
LOADS := $(CASES:%=$(OUT)/loads/%.csv)
FITS := $(OUT)/loads/fits.json
MODEL_OUT := $(OUT)/table1.csv $(OUT)/fig9_shapes.csv $(OUT)/figures/fig5.png $(OUT)/figures/fig9.png \
             $(if $(HAS_CALIBRATION),$(OUT)/table1_calibrated.csv) \
             $(if $(HAS_FIG10),$(OUT)/fig10.csv $(OUT)/figures/fig10.png)
LOAD_FIGS := $(OUT)/figures/fig7.png $(OUT)/figures/fig8.png
AIR := $(if $(HAS_AIR),$(OUT)/air_check.json)

reproduce all: $(OUT)/provenance.json

ifeq ($(COUPLING),self_consistent)
# The shape comes from the model: one coupled step (magnetostatics on the model's shapes,
# iterated) writes every table and figure; no meshes, sweep files, fits or model step.
COUPLED_OUT := $(OUT)/table1.csv $(OUT)/coupling.csv $(OUT)/comparison.csv $(OUT)/coupled.json \
               $(OUT)/figures/coupling_iterations.png $(OUT)/figures/coupled_shapes.png
COUPLE_CODE := $(FEM_CODE) $(MODEL_CODE) pipeline/coupling.py pipeline/reduce.py pipeline/fits.py

$(COUPLED_OUT) &: $(STAMPS)/couple.json $(COUPLE_CODE) | $(INSTALLED)
	$(RUN) couple --config $(CONFIG) --out $(OUT)

# Minutes: every depth of every diameter meshed and solved by the 3-D FE once.
fe-check: $(OUT)/fe_check.json
$(OUT)/fe_check.json: $(STAMPS)/couple.json $(COUPLE_CODE) | $(INSTALLED)
	$(RUN) couple-fe-check --config $(CONFIG) --out $@

$(OUT)/provenance.json: $(COUPLED_OUT)
	$(RUN) provenance --config $(CONFIG) --out $@ $^
else
$(MESHDIR)/%.msh: $(STAMPS)/fem-%.json $(FEM_CODE) | $(INSTALLED)
	$(RUN) mesh --config $(CONFIG) --case $* --out $@

# The sweep writes one table per depth (each atomically) and manifest.json last.
$(OUT)/forces/%/manifest.json: $(MESHDIR)/%.msh $(STAMPS)/fem-%.json $(FEM_CODE)
	$(RUN) sweep --config $(CONFIG) --case $* --mesh $< --out $(@D)

$(OUT)/loads/%.csv: $(OUT)/forces/%/manifest.json $(STAMPS)/loads.json pipeline/reduce.py
	$(RUN) loads --config $(CONFIG) --forces $(<D) --out $@

$(FITS): $(LOADS) $(STAMPS)/loads.json pipeline/fits.py
	$(RUN) fits --config $(CONFIG) --out $@ $(LOADS)

# Point-load mode reads the fits; distributed mode the per-depth q(s) tables.
MODEL_LOADS := $(if $(filter distributed,$(LOADS_MODE)),$(CASES:%=$(OUT)/forces/%/manifest.json),$(FITS))
$(MODEL_OUT) &: $(MODEL_LOADS) $(STAMPS)/model.json $(MODEL_CODE)
	$(RUN) model --config $(CONFIG) --fits $(FITS) --forces $(OUT)/forces --out $(OUT)

$(LOAD_FIGS) &: $(FITS) pipeline/figures.py pipeline/plotting.py
	$(RUN) figures --config $(CONFIG) --forces $(OUT)/forces --loads $(OUT)/loads --out $(OUT)

$(OUT)/air_check.json: $(STAMPS)/air.json $(FEM_CODE) pipeline/reduce.py pipeline/stages.py
	$(RUN) air-check --config $(CONFIG) --out $@

$(OUT)/provenance.json: $(FITS) $(MODEL_OUT) $(LOAD_FIGS) $(AIR)
	$(RUN) provenance --config $(CONFIG) --out $@ $^
endif
endif
