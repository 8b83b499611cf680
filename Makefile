# fusemap: two commands for a fresh Debian 12 machine.
#   make demo   installs the dependencies, builds, and runs the built-in demo
#   make test   installs the dependencies, builds, and runs the test suite
#   make fuzz   builds the libFuzzer targets with clang (build-fuzz/) and fuzzes each reader for
#               FUZZ_SECONDS; `make fuzz-ci` runs each a few seconds on its corpus (fails on a
#               crash; FUZZ_KEEP_GOING=1 goes on after one); `make sanitize-readers` runs the
#               readers' tests under ASan/UBSan (GCC, its own build); `make fuzz-reader-tests`
#               (in CI) runs them in the clang fuzz build, whose readers are already built with
#               ASan/UBSan; `make format` applies .clang-format and
#               `make format-check` (in CI) fails on any source that differs from it;
#               `make tidy` runs clang-tidy 14 (.clang-tidy) over the library sources
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

FUZZ_BUILD_DIR ?= build-fuzz
FUZZ_CI_RUNS ?= 300
FUZZ_SECONDS ?= 60
FUZZ_CI_SECONDS ?= 4
SANITIZE_READERS_DIR ?= build-asan-readers
# The readers' test binaries (io and core) that `make sanitize-readers` builds and runs.
READER_TESTS ?= core/test_core io/test_io_kitti io/test_io_readers io/test_io_files io/test_io_g2o \
  io/test_io_rosbag_reader io/test_io_rosbag_regressions io/test_io_scan_folder \
  io/test_io_rosbag2 io/test_io_rosbag

.PHONY: all deps configure build test test-long demo bench format format-check tidy clean sanitize \
  fuzz-build fuzz fuzz-ci fuzz-reader-tests sanitize-readers

all: build

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS) > $(BUILD_DIR).configure.log 2>&1 \
	  || (cat $(BUILD_DIR).configure.log; exit 1)

build: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	@ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS) -LE long

test-long: build
	@ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS) -L long

demo: build
	@$(BUILD_DIR)/apps/fusemap demo

bench: build
	@bash bench/run_all.sh $(BUILD_DIR)

sanitize:
	@$(MAKE) test BUILD_DIR=build-asan CMAKE_FLAGS="-DFUSEMAP_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo"

fuzz-build: deps
	@CC=clang CXX=clang++ cmake -S . -B $(FUZZ_BUILD_DIR) -DCMAKE_BUILD_TYPE=Debug -DFUSEMAP_FUZZ=ON \
	  -DFUSEMAP_BUILD_TESTS=ON -DFUSEMAP_BUILD_BENCH=OFF $(CMAKE_FLAGS) \
	  > $(FUZZ_BUILD_DIR).configure.log 2>&1 || (cat $(FUZZ_BUILD_DIR).configure.log; exit 1)
	@cmake --build $(FUZZ_BUILD_DIR) -j $(JOBS) --target fusemap_fuzzers
	@bash fuzz/seed_corpus.sh $(FUZZ_BUILD_DIR)

fuzz: fuzz-build
	@bash fuzz/run_fuzz.sh $(FUZZ_BUILD_DIR) $(FUZZ_SECONDS)

fuzz-ci: fuzz-build
	@FUZZ_RUNS=$(FUZZ_CI_RUNS) bash fuzz/run_fuzz.sh $(FUZZ_BUILD_DIR) $(FUZZ_CI_SECONDS)

# The readers' tests linked against the fuzz build's io and core (clang, ASan + UBSan, no
# recovery): only the test sources compile on top of the fuzzers' libraries.
fuzz-reader-tests: fuzz-build
	@cmake --build $(FUZZ_BUILD_DIR) -j $(JOBS) --target $(notdir $(READER_TESTS))
	@for t in $(READER_TESTS); do \
	  echo "fuzz-reader-tests: $$t"; \
	  $(FUZZ_BUILD_DIR)/tests/$$t --gtest_brief=1 || exit 1; \
	done

# ASan + UBSan (GCC) on the readers only: io and core, their tests, no other layer.
sanitize-readers: deps
	@cmake -S . -B $(SANITIZE_READERS_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFUSEMAP_SANITIZE=ON \
	  -DFUSEMAP_LAYERS=io -DFUSEMAP_BUILD_BENCH=OFF $(CMAKE_FLAGS) \
	  > $(SANITIZE_READERS_DIR).configure.log 2>&1 || (cat $(SANITIZE_READERS_DIR).configure.log; exit 1)
	@cmake --build $(SANITIZE_READERS_DIR) -j $(JOBS) --target $(notdir $(READER_TESTS))
	@for t in $(READER_TESTS); do \
	  echo "sanitize-readers: $$t"; \
	  $(SANITIZE_READERS_DIR)/tests/$$t --gtest_brief=1 || exit 1; \
	done

# fusemap's own C++ sources, formatted by .clang-format (clang-format 14, Debian 12).
FORMAT_DIRS ?= core preintegration factors backend frontend io sim eval pipeline apps tests bench \
  fuzz testing
FORMAT_FILES = $(shell find $(FORMAT_DIRS) \( -name '*.cpp' -o -name '*.h' \) 2>/dev/null | sort)

format: deps
	@clang-format -i $(FORMAT_FILES)

# Fails, naming each line, when a source differs from .clang-format.
format-check: deps
	@clang-format --dry-run -Werror $(FORMAT_FILES) && echo "format-check: $(words $(FORMAT_FILES)) files follow .clang-format"

# clang-tidy over the library sources with build/'s compile database and the checks of
# .clang-tidy (warnings are errors). Not in CI: on this 2-core machine it takes longer than the
# 2 minutes CI allows it (1.5-3 s CPU per file, 115 files).
TIDY_DIRS ?= core preintegration factors backend frontend io sim eval pipeline
TIDY_FILES = $(shell find $(TIDY_DIRS) -path '*/src/*' -name '*.cpp' 2>/dev/null | sort)

tidy: configure
	@cmake -S . -B $(BUILD_DIR) -DCMAKE_EXPORT_COMPILE_COMMANDS=ON > /dev/null
	@run-clang-tidy-14 -p $(BUILD_DIR) -j $(JOBS) -quiet -extra-arg=-Wno-unused-command-line-argument \
	  -extra-arg=-Wno-error \
	  $(TIDY_FILES) > $(BUILD_DIR).tidy.log 2>&1 \
	  || (grep -E 'warning:|error:' $(BUILD_DIR).tidy.log; exit 1)
	@echo "tidy: $(words $(TIDY_FILES)) files pass .clang-tidy"

clean:
	@rm -rf $(BUILD_DIR) $(BUILD_DIR).configure.log
