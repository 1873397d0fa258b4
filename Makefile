# Thin wrapper over the CMake presets. `make test` is the one test command.
JOBS ?= $(shell nproc)

.PHONY: all deps build test test-release test-asan bench clean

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

clean:
	rm -rf build
