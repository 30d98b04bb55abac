# rss6 build. `make run` sets everything up and runs the main job; `make test` sets up and
# runs the tests. Both are idempotent: with nothing changed they only check timestamps.
PY ?= python3
VENV := .venv
PYTHON := $(VENV)/bin/python
RSS6 := $(VENV)/bin/rss6
STAMP := $(VENV)/.installed-stamp
CC ?= cc
CFLAGS_C99 := -std=c99 -O2 -Wall -Wextra -Werror=implicit-function-declaration -fPIC
BUILD := build
FMU_BUILD := fmus/build
OUT ?= out

# Each component adds its artefacts to BUILD_TARGETS in its own build.mk; the benchmarks'
# last, since they link the components' sources with the components' flags.
BUILD_TARGETS :=
include $(sort $(wildcard controller/build.mk cosim/master/build.mk fmus/*/build.mk))
include cosim/bench/build.mk

.PHONY: setup run test clean model-descriptions
.DEFAULT_GOAL := run

setup: $(STAMP) $(BUILD_TARGETS)

# The main job: the paper's case I (a sustained push on the platform: detect, comply, recover)
# through the whole loop of three FMUs, its animation in its report.html, plus the robot's
# picture and workspace check.
MAIN_SCENARIO ?= comply_platform

run: setup
	$(RSS6) draw --out $(OUT)/robot.png
	$(RSS6) workspace --out $(OUT)/workspace
	$(RSS6) run scenarios/$(MAIN_SCENARIO).toml --out $(OUT)/$(MAIN_SCENARIO)
	$(RSS6) animate $(OUT)/$(MAIN_SCENARIO)
	@echo "main job done: open $(OUT)/$(MAIN_SCENARIO)/report.html (checks, animation, plots); figures in $(OUT)/$(MAIN_SCENARIO)/summary.json"

# The report tests load the HTML pages in a real browser: Debian's chromium, installed here
# when missing (as root, through apt-get; elsewhere the browser tests skip and say why).
CHROMIUM := /usr/bin/chromium

test: setup $(CHROMIUM)
	$(PYTHON) -m pytest -q

$(CHROMIUM):
	@if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core; \
	else echo "no $(CHROMIUM) and no root apt-get: the browser tests will skip"; fi

$(STAMP): pyproject.toml
	test -x $(PYTHON) || $(PY) -m venv $(VENV)
	$(PYTHON) -m pip install -q --disable-pip-version-check -e '.[test]'
	touch $@

# The generated model descriptions are committed beside their sources, as the Reference-FMUs
# keep theirs; tests/test_model_descriptions.py fails when they differ from a fresh build.
MODEL_DESCRIPTIONS := DynamixelBus.gen:bus CascadeController_generated:controller \
                      Rss6Plant.gen:plant Rss6PlantMuJoCo_generated:plant_mujoco
model-descriptions: setup
	@for pair in $(MODEL_DESCRIPTIONS); do \
	    cp -v $(FMU_BUILD)/$${pair%%:*}/modelDescription.xml fmus/$${pair##*:}/modelDescription.xml; done

clean:
	rm -rf $(BUILD) $(FMU_BUILD) $(COSIM_FMI_CALLS)
