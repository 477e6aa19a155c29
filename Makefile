# canopy_mcl: the two commands of the README (make demo, make test), plus make bench.
#
# Everything installs from Debian's archive, builds out of source into build/ and writes demo
# output into output/ (both git-ignored). Re-running is quick: packages are checked, not
# reinstalled, and the build is incremental.

SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
.DEFAULT_GOAL := help

# Debian's Python and ROS tools, whatever python3 comes first on the caller's PATH.
export PATH := /usr/bin:/bin:/usr/sbin:/sbin:$(PATH)
PYTHON := /usr/bin/python3

ROOT := $(abspath .)
BUILD := $(ROOT)/build
DEVEL := $(BUILD)/devel
RESULTS := $(BUILD)/test_results/canopy_mcl
OUTPUT := $(ROOT)/output
JOBS ?= $(shell nproc)
export ROS_HOME := $(BUILD)/ros_home

# Debian 12 packages the project needs (also declared, as rosdep keys, in package.xml).
DEBIAN_PACKAGES := \
  build-essential cmake pkg-config python3-dev \
  catkin python3-catkin-pkg ros-environment ros-base-dev ros-message-generation ros-message-runtime \
  libroscpp-dev libnodeletlib-dev libnodelet-dev libnodeletlib-tools pluginlib-dev \
  ros-std-msgs ros-std-srvs libstd-srvs-dev ros-sensor-msgs ros-nav-msgs ros-geometry-msgs \
  libtf2-ros-dev libtf2-msgs-dev libtf2-geometry-msgs-dev libmessage-filters-dev libcv-bridge-dev python3-cv-bridge libimage-transport-dev \
  librostest-dev python3-rostest python3-rosunit python3-rospy python3-rosbag python3-roslaunch \
  rosbash rosout python3-std-msgs python3-std-srvs python3-sensor-msgs python3-nav-msgs \
  python3-geometry-msgs python3-nodelet python3-tf2-msgs python3-rosgraph-msgs \
  libmrpt-dev libopencv-dev python3-opencv libeigen3-dev pybind11-dev libyaml-cpp-dev \
  libpcg-cpp-dev \
  libgtest-dev libgmock-dev googletest libbenchmark-dev \
  python3-numpy python3-yaml python3-matplotlib python3-pil python3-pandas python3-dask python3-distributed \
  python3-tqdm python3-pytest python3-roslz4 python3-scipy python3-gdal python3-pyproj gdal-bin \
  libdiagnostic-updater-dev python3-diagnostic-msgs libdynamic-reconfigure-config-init-mutex-dev \
  python3-dynamic-reconfigure

SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
ENV := source $(DEVEL)/setup.bash &&
DEPS_STAMP := $(BUILD)/.deps-installed

.PHONY: help deps build demo test bench soak docs clean

help:
	@echo "make demo   install what is missing, build, synthesize the default orchard into output/demo"
	@echo "make test   install, build, run every test (gtest, rostest, pytest); ends 'N passed, N failed'"
	@echo "make bench  benchmarks (perception, filter, laser models, synthesis, experiment runner, campaign)"
	@echo "make soak   the live pipeline on a looping bag for SOAK_MINUTES (10): memory and CPU, CSV + PNG"
	@echo "make docs   regenerate the parameter table in docs/parameters.md from the code"
	@echo "make clean  remove build/ and output/"

# ---- Dependencies: install only what is missing ---------------------------------------------
$(DEPS_STAMP): Makefile
	@missing=""; for p in $(DEBIAN_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' "$$p" 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get update -qq; \
	  $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing >/dev/null; \
	fi
	@mkdir -p $(BUILD) && touch $@

deps: $(DEPS_STAMP)

# ---- Build (catkin package, built on its own with CMake; devel space in build/devel) -------
$(BUILD)/Makefile: $(DEPS_STAMP) CMakeLists.txt package.xml setup.py
	cmake -S $(ROOT) -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DPYTHON_EXECUTABLE=$(PYTHON) -DCATKIN_DEVEL_PREFIX=$(DEVEL) -DCATKIN_ENABLE_TESTING=ON \
	  -DCMAKE_INSTALL_PREFIX=$(BUILD)/install > $(BUILD)/configure.log || { cat $(BUILD)/configure.log; exit 1; }

build: $(BUILD)/Makefile
	@cmake --build $(BUILD) -j$(JOBS) -- --no-print-directory -s

# ---- The main job on the project's own default data -----------------------------------------
demo: build
	@$(ENV) rosrun canopy_mcl run_demo --out $(OUTPUT)/demo

# ---- Every test; the last line counts them all ----------------------------------------------
test: build
	@cmake --build $(BUILD) -j$(JOBS) --target tests -- --no-print-directory -s \
	  || { echo "the tests did not build"; echo "0 passed, 1 failed"; exit 1; }
	@rm -rf $(BUILD)/test_results && mkdir -p $(RESULTS)
	@echo "== gtest and rostest =="
	@$(ENV) cmake --build $(BUILD) --target run_tests -- -s -j1 2>&1 | tee $(BUILD)/run_tests.log \
	  | grep -E '^\[ *(OK|FAILED|PASSED|SKIPPED) *\]|^\[Testcase| \* (ERRORS|FAILURES):' || true
	@echo "(full log: $(BUILD)/run_tests.log)"
	@echo "== pytest =="
	@$(ENV) CANOPY_MCL_TEST_OUTPUT=$(BUILD)/test_output $(PYTHON) -m pytest -q -p no:cacheprovider -o junit_family=xunit1 --junitxml=$(RESULTS)/pytest.xml test/python || true
	@$(PYTHON) test/summarize_results.py $(RESULTS)

bench: build
	@cmake --build $(BUILD) -j$(JOBS) --target bench_perception bench_localizer bench_live_chain -- --no-print-directory -s
	@mkdir -p $(BUILD)/bench
	@$(ENV) $(PYTHON) bench/make_bench_input.py $(BUILD)/bench/orchard_4000x3000.png
	@echo "== perception (single thread; medians of 5 repetitions) =="
	@$(BUILD)/devel/lib/canopy_mcl/bench_perception --image $(BUILD)/bench/orchard_4000x3000.png \
	  --benchmark_repetitions=5 --benchmark_report_aggregates_only=true 2>&1 | grep -v "_mean\|_stddev\|_cv"
	@echo "== localization: one filter update (single thread; medians of 5 repetitions) =="
	@$(BUILD)/devel/lib/canopy_mcl/bench_localizer --image $(BUILD)/bench/orchard_4000x3000.png \
	  --benchmark_repetitions=5 --benchmark_report_aggregates_only=true 2>&1 | grep "_median"
	@echo "== the live chain per 1920 x 1080 frame, as the nodelets run it (single thread; medians of 5) =="
	@$(BUILD)/devel/lib/canopy_mcl/bench_live_chain --image $(BUILD)/bench/orchard_4000x3000.png \
	  --benchmark_repetitions=5 --benchmark_report_aggregates_only=true 2>&1 | grep "_median"
	@echo "== laser models on the synthetic orchard (about 4 minutes) =="
	@$(ENV) $(PYTHON) bench/compare_laser_models.py
	@echo "== the amcl comparison protocol on the real CearLab map (skipped without the shared data; about 1 minute) =="
	@$(ENV) $(PYTHON) bench/amcl_protocol.py --out $(BUILD)/bench
	@echo "== synthesis =="
	@$(ENV) $(PYTHON) bench/bench_synthesis.py
	@echo "== offline experiment runner =="
	@$(ENV) $(PYTHON) bench/bench_experiment.py
	@echo "== campaign: 1/20 of the default (Table 6-sized) campaign on a local Dask cluster (about 3 minutes) =="
	@$(ENV) $(PYTHON) bench/bench_campaign.py

SOAK_MINUTES ?= 10
soak: build
	@$(ENV) $(PYTHON) bench/soak.py --minutes $(SOAK_MINUTES) --out $(BUILD)/bench/soak

docs: build
	@$(ENV) $(PYTHON) -m canopy_mcl.localization.parameters --write docs/parameters.md

clean:
	rm -rf $(BUILD) $(OUTPUT)
