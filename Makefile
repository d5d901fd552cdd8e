# srm-cosim: every target creates the virtual environment and builds what it needs.
#   make run    build the FMUs, simulate the default scenario, print figures, write results/
#   make test   the whole test suite, then the physics and bad-input tests on the ASan+UBSan build
#   make bench  cost figures: plant step, controller period, master overhead, scenario wall times
#   make table  the paper's comparison: 4 methods x 200/400/800 rpm, written to results/table/
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
FMU_INPUTS := $(shell find fmu_src modelDescription build_scripts tests/fmus -type f -not -name '*.pyc') \
              docs/machine-data-format.md docs/plant.md docs/controller.md
MODELS := SRMPlant DPTCController
FMUS   := $(MODELS:%=dist/%.fmu)
SANITIZED := $(MODELS:%=build/sanitize/%.fmu)
TEST_FMUS := build/test_fmus/Probe.fmu build/test_fmus/HysteresisController.fmu
ASAN_RUNTIME = $(shell gcc -print-file-name=libasan.so)

.PHONY: all venv fmus sanitize run test test-sanitize bench table clean
all: fmus

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $@
venv: $(STAMP)

dist/%.fmu: $(STAMP) $(FMU_INPUTS)
	$(PY) build_scripts/build_fmu.py $*
build/sanitize/%.fmu: $(STAMP) $(FMU_INPUTS)
	$(PY) build_scripts/build_fmu.py $* --sanitize
build/test_fmus/%.fmu: $(STAMP) $(FMU_INPUTS)
	$(PY) build_scripts/build_fmu.py $*

fmus: $(FMUS)
sanitize: $(SANITIZED)

run: fmus
	$(VENV)/bin/srm-cosim run --output results

test: fmus sanitize $(TEST_FMUS)
	$(PY) -m pytest tests
	$(MAKE) --no-print-directory test-sanitize

# The physics and bad-input tests again, loading the ASan+UBSan FMUs into this Python process.
test-sanitize: sanitize
	SRM_COSIM_FMU_DIR=build/sanitize LD_PRELOAD=$(ASAN_RUNTIME) ASAN_OPTIONS=detect_leaks=0 \
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 $(PY) -m pytest -m 'physics or robustness' -p no:cacheprovider tests

bench: fmus $(TEST_FMUS)
	$(PY) -m srm_cosim.bench

table: fmus
	$(VENV)/bin/srm-cosim table --output results/table

clean:
	rm -rf build dist results
