# Thin wrapper over the CMake presets. `make test` is the one test command.
JOBS ?= $(shell nproc)

.PHONY: all deps build test test-release test-asan test-aarch64 bench sim targets clean

all: build

deps:
	./scripts/install-deps.sh

build: deps
	cmake --preset release
	cmake --build --preset release -j $(JOBS)

# Every test through ctest, then again built with ASan+UBSan (-fno-sanitize-recover), then the
# firmware's and the HAL's tests cross-built for aarch64 and run under qemu-aarch64.
test: deps test-release test-asan test-aarch64

test-release:
	cmake --preset release
	cmake --build --preset release -j $(JOBS)
	ctest --preset release -j $(JOBS)

test-asan:
	cmake --preset asan
	cmake --build --preset asan -j $(JOBS)
	ctest --preset asan -j $(JOBS)

# (the aarch64 tests take the model as the host gimbal CLI's generated constants: built first)
test-aarch64:
	cmake --preset release
	cmake --build --preset release -j $(JOBS) --target gimbal
	cmake --preset aarch64
	cmake --build --preset aarch64 -j $(JOBS)
	ctest --preset aarch64 -j $(JOBS)

# Google Benchmark: this core against KDL and MuJoCo in the same run (docs/performance.md).
bench: build
	./build/release/tests/benchmarks/bench_dynamics --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
	./build/release/tests/benchmarks/bench_control --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

# The demo: the manoeuvre scenario with computed torque and the PID-only baseline, the summary
# tables, and the plot (build/sim/manoeuvre.png; the baseline's next to it).
SCENARIO ?= sim/scenarios/manoeuvre.toml
sim: deps
	cmake --preset release
	cmake --build --preset release -j $(JOBS) --target gimbal
	mkdir -p build/sim
	./build/release/sim/cli/gimbal sim --scenario $(SCENARIO) --compare --plot build/sim/$(notdir $(basename $(SCENARIO))).png --log build/sim/$(notdir $(basename $(SCENARIO))).csv; \
	  status=$$?; echo "plot: build/sim/$(notdir $(basename $(SCENARIO))).png"; [ $$status -le 1 ]

# Issue 5: the Cortex-M4F image for QEMU mps2-an386 (the host's gimbal CLI generates its model
# constants first), then its run.
targets: deps
	cmake --preset release
	cmake --build --preset release -j $(JOBS) --target gimbal
	cmake --preset m4f
	cmake --build --preset m4f -j $(JOBS)
	qemu-system-arm -M mps2-an386 -nographic -semihosting -icount shift=0 -kernel build/m4f/sim/targets/mps2_an386/gimbal_mps2_an386.elf

clean:
	rm -rf build
