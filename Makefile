# Thin wrapper over the CMake presets. `make test` is the one test command.
JOBS ?= $(shell nproc)

.PHONY: all deps build test test-release test-asan bench sim clean

all: build

deps:
	./scripts/install-deps.sh

build: deps
	cmake --preset release
	cmake --build --preset release -j $(JOBS)

# Every test through ctest, then again built with ASan+UBSan (-fno-sanitize-recover).
test: deps test-release test-asan

test-release:
	cmake --preset release
	cmake --build --preset release -j $(JOBS)
	ctest --preset release -j $(JOBS)

test-asan:
	cmake --preset asan
	cmake --build --preset asan -j $(JOBS)
	ctest --preset asan -j $(JOBS)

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

clean:
	rm -rf build
