# srm-cosim: every target creates the virtual environment and builds what it needs.
#   make run    build the FMUs, simulate the default scenario, print figures, write results/
#   make fmus   the FMUs with binaries for linux64 ($CC), win64 and darwin64 (zig, the build extra),
#               their FMI 3.0 builds (dist/fmi3/: x86_64-linux, x86_64-windows, x86_64-darwin,
#               aarch64-darwin), the master's native stepping kernel (linux64, $CC) and the drive
#               FMU's shim (build/drive_shim/<platform>/: what srm-cosim export-fmu puts in front of
#               the container's runtime)
#   make test   the whole test suite, then the physics and bad-input tests on the ASan+UBSan build
#   make test-fast  the quick tier for the inner loop (under a minute): every test not marked slow
#   make lint   text hygiene, ruff (lint and format), mypy on the harness, the import layers (import-linter),
#               the harness's shape (lint_structure.py: function and module sizes), clang-format on the C
#   make format ruff format and clang-format in place
#   make wheel  a wheel of the package that carries the FMUs: dist/srm_cosim-*.whl
#   make tolerances  the measurements behind the reference traces' tolerances (about 30 s)
#   make bench  cost figures: plant step, controller period, master overhead, scenario wall times
#   make table  the paper's comparison: 4 methods x 200/400/800 rpm, written to results/table/
#   make study  the paper study on both machines: docs/study.md, docs/study-fea.md and their figures (committed:
#               docs/img/study/, docs/img/study-fea/), CSVs in results/; under a minute
#   make fea    recompute the finite-element machine (docs/machine-fea.md; the fea extra, 15-25 min)
#   make fuzz   libFuzzer + ASan/UBSan on the machine-data loader and the FMU-state deserializer,
#               >= 1,000,000 executions each (installs clang-14 as root if missing; else skips)
#   make soak   60 s simulated closed loop (600,000 steps): time grid, energy, memory; valgrind
#   make fmi-sim  the Rust FMI 3.0 importer fmi-sim (crates.io, cargo) into build/fmi-sim/, in which
#               tests/test_fmi3_builds.py then also runs the FMI 3.0 builds (opt-in: a cargo build of
#               about ten minutes on two cores; without it that test skips and says so)
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# The C compiler of the FMUs and the bench drivers: $(CC) from the command line or the
# environment, else gcc (make's own default, cc, is not what the project is tested with).
ifeq ($(origin CC),default)
CC := gcc
endif
export CC
MODELS := SRMPlant DPTCController
FMUS   := $(MODELS:%=dist/%.fmu)
# the FMI 3.0 Co-Simulation builds of the same models (build_fmu.py --fmi 3)
FMUS3  := $(MODELS:%=dist/fmi3/%.fmu)
# the drive FMU's shim (fmu_src/drive_shim/, docs/interop.md), a library per platform: each folder's
# platforms.txt, written last, names the platforms built (build_fmu.py --drive-shim); it is compiled
# with the shared percent escape (fmu_util) and the host layer's list of the fmi2 functions
DRIVE_SHIM := build/drive_shim/platforms.txt
DRIVE_SHIM_SANITIZED := build/drive_shim/sanitize/platforms.txt
DRIVE_SHIM_INPUTS := $(wildcard fmu_src/drive_shim/*) fmu_src/common/fmu_util.c fmu_src/common/fmu_util.h \
                     fmu_src/host/fmi2_host.h
SANITIZED := $(MODELS:%=build/sanitize/%.fmu) $(MODELS:%=build/sanitize/fmi3/%.fmu) $(DRIVE_SHIM_SANITIZED)
# the master's native stepping kernel (fmu_src/host/srm_kernel.c): host-native, built with the FMUs
# (every target that runs the master depends on `fmus`)
KERNEL := build/kernel/linux64/libsrm_kernel.so
TEST_FMUS := build/test_fmus/Probe.fmu build/test_fmus/HysteresisController.fmu build/test_fmus/AngleProbe.fmu \
             build/test_fmus/Fault.fmu build/test_fmus/AveragedPlantME.fmu
# every FMU built with ThreadSanitizer, for the two-threads test (tests/test_threads.py)
TSAN_FMUS := $(MODELS:%=build/tsan/%.fmu) $(TEST_FMUS:build/test_fmus/%=build/tsan/%)
# libstdc++ too: ASan's __cxa_throw interceptor needs the real one loaded up front, or the first
# C++ exception in an extension module (matplotlib's ft2font at import) aborts the process
ASAN_RUNTIME = $(shell $(CC) -print-file-name=libasan.so) $(shell $(CC) -print-file-name=libstdc++.so)

# What each FMU is built from: the build scripts, the shared C folders it compiles, its own
# folder and model description, the docs it ships and, for the FMUs that ship machine data,
# the code that writes it (the generator and the project modules it imports, as build_fmu.py
# finds them; build_fmu.py also keeps a content hash of them next to the data), and the
# single-FMU reference cases it ships in documentation/references/.
BUILD_SCRIPTS := $(wildcard build_scripts/*.py)
# the shared FMI layer: an FMI 2.0 build compiles fmi2_cs.c, an FMI 3.0 build fmi3_cs.c (and fmi2_cs.h,
# the instance and hooks both are written on); each FMU's list below is its FMI 2.0 build's
FMI2_LAYER    := fmu_src/common/fmi2_cs.c
FMI3_LAYER    := fmu_src/common/fmi3_cs.c
COMMON_C      := $(filter-out $(FMI3_LAYER),$(wildcard fmu_src/common/*))
MACHINE_C     := $(wildcard fmu_src/machine/*) build_scripts/md_pack.c  # and the tool that packs the data
DATA_WRITERS  := $(shell $(PYTHON) build_scripts/build_fmu.py --list-data-writers)
MACHINE_DOCS  := docs/machine-data-format.md
REFERENCES    := python_harness/srm_cosim/traces/references
SRMPlant_INPUTS := $(COMMON_C) $(MACHINE_C) $(wildcard fmu_src/plant/*) modelDescription/SRMPlant.xml \
                   docs/plant.md $(MACHINE_DOCS) $(DATA_WRITERS) $(wildcard $(REFERENCES)/SRMPlant/*/*)
DPTCController_INPUTS := $(COMMON_C) $(MACHINE_C) $(wildcard fmu_src/controller/*) \
                   modelDescription/DPTCController.xml docs/controller.md $(MACHINE_DOCS) $(DATA_WRITERS) \
                   $(wildcard $(REFERENCES)/DPTCController/*/*)
Probe_INPUTS := $(COMMON_C) $(wildcard tests/fmus/probe/*) tests/fmus/Probe.xml
HysteresisController_INPUTS := $(COMMON_C) $(wildcard tests/fmus/hysteresis/*) tests/fmus/HysteresisController.xml
AngleProbe_INPUTS := $(COMMON_C) $(wildcard tests/fmus/angle_probe/*) tests/fmus/AngleProbe.xml
Fault_INPUTS := $(COMMON_C) $(wildcard tests/fmus/fault/*) tests/fmus/Fault.xml
AveragedPlantME_INPUTS := $(COMMON_C) $(wildcard tests/fmus/averaged_plant_me/*) tests/fmus/AveragedPlantME.xml

PY_SOURCES := python_harness tests build_scripts benchmarks
C_SOURCES  := $(wildcard fmu_src/*/*.c fmu_src/*/*.h tests/fmus/*/*.c tests/fmus/*/*.h tests/c/*.c tests/c/*.h tests/fuzz/*.c \
                         benchmarks/c/*.c build_scripts/*.c)

.PHONY: all venv fmus sanitize tsan fuzz soak fmi-sim run test test-fast test-sanitize lint format bench table study fea tolerances wheel clean
all: fmus

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[build,test,sweep,fea]'
	touch $@
venv: $(STAMP)

# $$*_INPUTS: each FMU's own list above, expanded once the pattern's stem is known
.SECONDEXPANSION:
dist/%.fmu: $(STAMP) $(BUILD_SCRIPTS) $$($$*_INPUTS)
	$(PY) build_scripts/build_fmu.py $*
build/sanitize/%.fmu: $(STAMP) $(BUILD_SCRIPTS) $$($$*_INPUTS)
	$(PY) build_scripts/build_fmu.py $* --sanitize
# the FMI 3.0 builds: the FMI 2.0 build's inputs with the FMI 3.0 layer in place of the FMI 2.0 one
# (these patterns win over the ones above: make takes the shortest stem)
dist/fmi3/%.fmu: $(STAMP) $(BUILD_SCRIPTS) $$(filter-out $(FMI2_LAYER),$$($$*_INPUTS)) $(FMI3_LAYER)
	$(PY) build_scripts/build_fmu.py $* --fmi 3
build/sanitize/fmi3/%.fmu: $(STAMP) $(BUILD_SCRIPTS) $$(filter-out $(FMI2_LAYER),$$($$*_INPUTS)) $(FMI3_LAYER)
	$(PY) build_scripts/build_fmu.py $* --fmi 3 --sanitize
build/test_fmus/%.fmu: $(STAMP) $(BUILD_SCRIPTS) $$($$*_INPUTS)
	$(PY) build_scripts/build_fmu.py $*
build/tsan/%.fmu: $(STAMP) $(BUILD_SCRIPTS) $$($$*_INPUTS)
	$(PY) build_scripts/build_fmu.py $* --extra-cflags '-fsanitize=thread -g -O1' --build-dir build/tsan --out-dir build/tsan

$(KERNEL): $(STAMP) $(BUILD_SCRIPTS) fmu_src/host/srm_kernel.c fmu_src/host/srm_kernel.h
	$(PY) build_scripts/build_fmu.py --kernel

$(DRIVE_SHIM): $(STAMP) $(BUILD_SCRIPTS) $(DRIVE_SHIM_INPUTS)
	$(PY) build_scripts/build_fmu.py --drive-shim
$(DRIVE_SHIM_SANITIZED): $(STAMP) $(BUILD_SCRIPTS) $(DRIVE_SHIM_INPUTS)
	$(PY) build_scripts/build_fmu.py --drive-shim --sanitize

fmus: $(FMUS) $(FMUS3) $(KERNEL) $(DRIVE_SHIM)

# fmi-sim's FMI bindings are generated by bindgen, which needs libclang: the one of the `libclang`
# package (PyPI), installed into build/fmi-sim/ beside it, not into the venv
FMI_SIM := build/fmi-sim/bin/fmi-sim
FMI_SIM_VERSION := 0.7.0
$(FMI_SIM): $(STAMP)
	$(PY) -m pip install --quiet --target build/fmi-sim/libclang libclang
	LIBCLANG_PATH=$(CURDIR)/build/fmi-sim/libclang/clang/native \
	BINDGEN_EXTRA_CLANG_ARGS=-I$(shell $(CC) -print-file-name=include) \
	cargo install --quiet fmi-sim --version $(FMI_SIM_VERSION) --root build/fmi-sim --target-dir build/fmi-sim/target
fmi-sim: $(FMI_SIM)
sanitize: $(SANITIZED)
tsan: $(TSAN_FMUS)

run: fmus
	$(VENV)/bin/srm-cosim run --output results

test: fmus sanitize tsan $(TEST_FMUS)
	$(PY) -m pytest tests
	$(MAKE) --no-print-directory test-sanitize

test-fast: fmus $(TEST_FMUS)
	$(PY) -m pytest -q -m 'not slow' tests

# The physics and bad-input tests again, loading the ASan+UBSan FMUs (and the drive FMU's shim)
# into this Python process.
test-sanitize: sanitize
	SRM_COSIM_FMU_DIR=build/sanitize SRM_COSIM_DRIVE_SHIM=build/drive_shim/sanitize \
	LD_PRELOAD="$(ASAN_RUNTIME)" ASAN_OPTIONS=detect_leaks=0 \
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 $(PY) -m pytest -m 'physics or robustness' -p no:cacheprovider tests

lint: $(STAMP)
	$(PY) build_scripts/lint_files.py
	$(VENV)/bin/ruff check $(PY_SOURCES)
	$(VENV)/bin/ruff format --check $(PY_SOURCES)
	$(VENV)/bin/mypy
	$(VENV)/bin/lint-imports
	$(PY) build_scripts/lint_structure.py
	$(VENV)/bin/clang-format --dry-run --Werror $(C_SOURCES)

format: $(STAMP)
	$(VENV)/bin/ruff check --fix $(PY_SOURCES)
	$(VENV)/bin/ruff format $(PY_SOURCES)
	$(VENV)/bin/clang-format -i $(C_SOURCES)

bench: fmus $(TEST_FMUS)
	$(PY) -m benchmarks

# The FMUs travel in the wheel as package data (srm_cosim/fmus/, not tracked by git), the kernel and
# the drive FMU's shim too (srm_cosim/native/, native/drive_shim/<platform>/).
wheel: fmus
	rm -rf python_harness/srm_cosim/fmus && mkdir -p python_harness/srm_cosim/fmus
	cp $(FMUS) python_harness/srm_cosim/fmus/
	mkdir -p python_harness/srm_cosim/fmus/fmi3 && cp $(FMUS3) python_harness/srm_cosim/fmus/fmi3/
	rm -rf python_harness/srm_cosim/native && mkdir -p python_harness/srm_cosim/native
	cp $(KERNEL) python_harness/srm_cosim/native/
	for p in $$(cat $(DRIVE_SHIM)); do mkdir -p python_harness/srm_cosim/native/drive_shim/$$p && \
	  cp build/drive_shim/$$p/drive_shim.* python_harness/srm_cosim/native/drive_shim/$$p/ || exit 1; done
	rm -rf build/lib build/bdist.*  # setuptools' staging: a module deleted since must not ship
	$(PY) -m pip wheel --quiet --no-deps --wheel-dir dist .

# Its outputs (python_harness/srm_cosim/machine/fea/fea_12_8*) are committed: nothing else needs NGSolve.
fea: $(STAMP)
	$(PY) -m pip install --quiet -e '.[fea]'
	$(PY) build_scripts/gen_machine_fea.py python_harness/srm_cosim/machine/fea/fea_12_8.toml

fuzz: fmus
	$(PY) build_scripts/fuzz.py

soak: fmus
	$(PY) build_scripts/soak.py

tolerances: fmus
	$(PY) build_scripts/reference_spread.py --markdown
	$(PY) build_scripts/measure_spreads.py

table: fmus
	$(VENV)/bin/srm-cosim table --output results/table

study: fmus
	$(VENV)/bin/srm-cosim study --output results/study --report docs/study.md --figures docs/img/study
	$(VENV)/bin/srm-cosim study --machine fea --output results/study-fea --report docs/study-fea.md \
	  --figures docs/img/study-fea

clean:
	rm -rf build dist results
