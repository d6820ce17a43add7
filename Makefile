# The two commands of the README, plus the pieces they are made of.
#   make demo   installs what is missing, builds, runs the whole pipeline on the built-in data
#   make test   installs what is missing, builds, runs the whole test suite
#   make fuzz   builds the libFuzzer targets with clang (ASan + UBSan) in $(FUZZ_BUILD) and runs
#               each for FUZZ_SECONDS seconds at nice 19 (docs/reliability.md)
BUILD ?= build
JOBS ?= $(shell nproc)
DEMO_OUT ?= demo_out
CMAKE_FLAGS ?=
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_CXX ?= clang++-14
FUZZ_CC ?= clang-14

.PHONY: all deps configure build test demo bench install clean fuzz fuzz-build

all: build

deps:
	scripts/install-deps.sh

configure: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) --timeout 900

demo: build
	scripts/demo.sh $(BUILD) $(DEMO_OUT)

bench: build
	scripts/run-benchmarks.sh $(BUILD)

# Only the libraries the fuzz targets link are built (no tests, benchmarks or commands).
fuzz-build: deps
	cmake -S . -B $(FUZZ_BUILD) -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS=-O1 -DCMAKE_CXX_COMPILER=$(FUZZ_CXX) \
	  -DCMAKE_C_COMPILER=$(FUZZ_CC) -DPAW4D_FUZZ=ON -DPAW4D_BUILD_TESTS=OFF -DPAW4D_BUILD_BENCH=OFF
	nice -n 19 cmake --build $(FUZZ_BUILD) -j $(JOBS) --target paw4d_fuzzers

fuzz: fuzz-build
	scripts/run-fuzzers.sh $(FUZZ_BUILD) $(FUZZ_SECONDS)

install: build
	cmake --install $(BUILD)

clean:
	rm -rf $(BUILD)
