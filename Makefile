# eigenskill — the two entry points of the README, plus helpers.
BUILD      ?= build
NOSIM_BUILD ?= build-nosim
ASAN_BUILD ?= build-asan
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 30
JOBS       ?= $(shell nproc)
CMAKE_ARGS ?=

.PHONY: all deps build test demo asan nosim fuzz bench report clean

all: build

deps:
	@bash scripts/install-deps.sh test

$(BUILD)/CMakeCache.txt:
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS) >/dev/null

build: deps $(BUILD)/CMakeCache.txt
	@cmake --build $(BUILD) -j $(JOBS) -- --no-print-directory

# Every test: unit and property tests, cross-checks against numpy/scipy/scikit-learn,
# the install/export check and the browser check of the report. Ends with ctest's summary.
test: build
	@bash scripts/install-deps.sh test browser
	@cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# The same tests under AddressSanitizer + UndefinedBehaviorSanitizer. Without the Python module:
# /usr/bin/python3 is not built with ASan, so an instrumented extension cannot be loaded into it.
# Debug (assertions on, Eigen's included) at -O1, as ASan's authors advise: Eigen at -O0 made the
# tests take 29 minutes on a 2-core VM.
asan: deps
	@cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-g -O1" -DCMAKE_C_FLAGS_DEBUG="-g -O1" -DEIGENSKILL_SANITIZE=ON -DEIGENSKILL_NATIVE=OFF -DEIGENSKILL_PYTHON=OFF >/dev/null
	@cmake --build $(ASAN_BUILD) -j $(JOBS) -- --no-print-directory
	@cd $(ASAN_BUILD) && LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp ASAN_OPTIONS=detect_leaks=1 \
	  ctest --output-on-failure -j $(JOBS) -LE slow

# The library, the command and the Python module built and tested without MuJoCo (-DEIGENSKILL_SIM=OFF).
nosim: deps
	@cmake -S . -B $(NOSIM_BUILD) -DCMAKE_BUILD_TYPE=Release -DEIGENSKILL_SIM=OFF -DEIGENSKILL_BENCH=OFF >/dev/null
	@cmake --build $(NOSIM_BUILD) -j $(JOBS) -- --no-print-directory
	@cd $(NOSIM_BUILD) && ctest --output-on-failure -j $(JOBS)

# libFuzzer targets (model loader, image decoders, CSV parser) under ASan + UBSan, each run for
# FUZZ_SECONDS over its seed corpus (fuzz/corpus); longer: make fuzz FUZZ_SECONDS=3600.
fuzz:
	@bash scripts/install-deps.sh build fuzz
	@CC=clang-16 CXX=clang++-16 cmake -S . -B $(FUZZ_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DEIGENSKILL_FUZZ=ON \
	  -DEIGENSKILL_SANITIZE=ON -DEIGENSKILL_NATIVE=OFF -DEIGENSKILL_PYTHON=OFF -DEIGENSKILL_TESTS=OFF \
	  -DEIGENSKILL_BENCH=OFF >/dev/null
	@cmake --build $(FUZZ_BUILD) -j $(JOBS) --target fuzz_model fuzz_image fuzz_csv -- --no-print-directory
	@bash scripts/fuzz.sh $(FUZZ_BUILD) $(FUZZ_SECONDS)

# The main job end to end on the simulated robot cell.
demo: build
	@bash scripts/demo.sh $(BUILD)

bench: build
	@$(BUILD)/bench/eigenskill_bench --benchmark_min_time=0.2

clean:
	rm -rf $(BUILD) $(NOSIM_BUILD) $(ASAN_BUILD) $(FUZZ_BUILD)
