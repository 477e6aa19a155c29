"""The package from an install space alone, as a workspace would use it: `cmake --install`, then a
tool, a launch file, and a downstream catkin package that includes the core's headers and links
the core, with nothing of the source or devel space on the paths."""
import os
import shutil
import subprocess

import cv2
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.environ.get("CANOPY_MCL_BUILD", os.path.join(ROOT, "build"))
DEVEL_VARS = ("ROS_PACKAGE_PATH", "PYTHONPATH", "CMAKE_PREFIX_PATH", "LD_LIBRARY_PATH", "PKG_CONFIG_PATH",
              "ROSLISP_PACKAGE_DIRECTORIES", "CATKIN_SETUP_DIR")


@pytest.fixture(scope="module")
def install_space():
    """The build installed into its configured prefix (the Makefile's: build/install), removed
    afterwards: a second copy of the launch files under the source tree would make
    `roslaunch canopy_mcl X.launch` ambiguous for the tests that follow."""
    cache = os.path.join(BUILD, "CMakeCache.txt")
    if not os.path.isfile(cache):
        pytest.skip(f"no build at {BUILD}")
    prefix = next(line.split("=", 1)[1].strip() for line in open(cache) if line.startswith("CMAKE_INSTALL_PREFIX:"))
    if not os.path.realpath(prefix).startswith(os.path.realpath(BUILD) + os.sep):
        pytest.skip(f"the install prefix {prefix} is not the build's own (build/install): not installing there")
    done = subprocess.run(["cmake", "--install", BUILD], capture_output=True, text=True, timeout=600)
    try:
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
        yield prefix
    finally:
        shutil.rmtree(prefix, ignore_errors=True)


def in_install(prefix, command, env=None, timeout=600, **kwargs):
    """`command` (a shell line) with only the install space's setup sourced."""
    clean = {k: v for k, v in (env or os.environ).items() if k not in DEVEL_VARS}
    clean["PATH"] = "/usr/bin:/bin:/usr/sbin:/sbin"
    return subprocess.run(["bash", "-c", f"source {prefix}/setup.bash && {command}"], env=clean,
                          capture_output=True, text=True, timeout=timeout, **kwargs)


def test_a_tool_runs_from_the_install_space(install_space, default_orchard, tmp_path):
    folder, gt = default_orchard
    image = os.path.join(folder, gt["snapshots"][0]["image"])
    where = in_install(install_space, "rospack find canopy_mcl && /usr/bin/python3 -c "
                                      "'import canopy_mcl._core as c; print(c.__file__)'")
    assert where.returncode == 0, where.stderr
    assert all(line.startswith(install_space) for line in where.stdout.split()), where.stdout
    done = in_install(install_space, f"rosrun canopy_mcl build_canopy_map {image} --resolution {gt['resolution']} "
                                     f"--out {tmp_path}/map --no-preview")
    assert done.returncode == 0, done.stderr
    assert cv2.imread(f"{tmp_path}/map.pgm") is not None


def test_a_launch_file_runs_from_the_install_space(install_space, default_orchard, roscore):
    folder, gt = default_orchard
    image = os.path.join(folder, gt["snapshots"][0]["image"])
    port = roscore["ROS_MASTER_URI"].rsplit(":", 1)[1]
    clean = {k: v for k, v in roscore.items() if k not in DEVEL_VARS}
    clean["PATH"] = "/usr/bin:/bin:/usr/sbin:/sbin"
    launch = subprocess.Popen(["bash", "-c", f"source {install_space}/setup.bash && exec roslaunch -p {port} canopy_mcl "
                               f"perception.launch map_image:={image} map_resolution:={gt['resolution']}"],
                              env=clean, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        got = in_install(install_space, "rostopic echo -n 1 /map_metadata/resolution", env=roscore, timeout=90)
        assert got.returncode == 0, got.stderr
        assert float(got.stdout.split()[0]) == pytest.approx(gt["resolution"])
    finally:
        import signal
        os.killpg(launch.pid, signal.SIGINT)
        try:
            launch.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(launch.pid, signal.SIGKILL)


DOWNSTREAM_CMAKE = """cmake_minimum_required(VERSION 3.16)
project(uses_canopy_mcl)
set(CMAKE_CXX_STANDARD 17)
find_package(catkin REQUIRED COMPONENTS canopy_mcl)
include_directories(${catkin_INCLUDE_DIRS})
add_executable(uses_core main.cpp)
target_link_libraries(uses_core ${catkin_LIBRARIES})
"""

DOWNSTREAM_MAIN = """#include <canopy_mcl/localizer.h>
#include <cstdio>
int main() {
  canopy_mcl::LocalizerParams p;
  canopy_mcl::validate(p);
  std::printf("%d\\n", p.max_particles);
  return 0;
}
"""


def test_a_package_that_depends_on_canopy_mcl_builds_against_its_exports(install_space, tmp_path):
    src, build = tmp_path / "src", tmp_path / "build"
    src.mkdir()
    (src / "CMakeLists.txt").write_text(DOWNSTREAM_CMAKE)
    (src / "main.cpp").write_text(DOWNSTREAM_MAIN)
    done = in_install(install_space, f"cmake -S {src} -B {build} -DPYTHON_EXECUTABLE=/usr/bin/python3 > {tmp_path}/cmake.log "
                                     f"2>&1 && cmake --build {build} -- -s && {build}/uses_core", timeout=900)
    log = (tmp_path / "cmake.log").read_text() if (tmp_path / "cmake.log").exists() else ""
    assert done.returncode == 0, log[-3000:] + done.stdout[-2000:] + done.stderr[-3000:]
    assert done.stdout.strip().endswith("20000")
