"""The closing line of `make test` ('N passed, N failed') is what CI reads: it must be right."""
import os
import subprocess
import sys

SCRIPT = os.path.join(os.path.dirname(__file__), "..", "summarize_results.py")

GTEST = """<?xml version="1.0"?><testsuites><testsuite name="S" tests="3">
<testcase name="a" classname="S"/><testcase name="b" classname="S"><failure message="boom"/></testcase>
<testcase name="c" classname="S"><skipped message="no data"/></testcase></testsuite></testsuites>"""
ROSTEST_WRAPPER = """<?xml version="1.0"?><testsuite tests="1" errors="0" failures="0">
<testcase classname="rostest.runner.RosTest" name="testx"/></testsuite>"""
ROSUNIT_DIED = """<?xml version="1.0"?><testsuite tests="0" errors="1" failures="0"></testsuite>"""
PYTEST = """<?xml version="1.0"?><testsuites><testsuite name="pytest" tests="1">
<testcase classname="t" name="ok"/></testsuite></testsuites>"""


def run(tmp_path, files):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    p = subprocess.run([sys.executable, SCRIPT, str(tmp_path)], capture_output=True, text=True)
    return p.returncode, p.stdout.strip().splitlines()


def test_counts_passes_failures_and_skips(tmp_path):
    rc, lines = run(tmp_path, {"gtest-x.xml": GTEST, "pytest.xml": PYTEST})
    # the last line is exactly 'N passed, N failed', skips or not; the skips are counted before it
    assert lines[-1] == "2 passed, 1 failed"
    assert lines[-2] == "1 skipped (named above)"
    assert rc == 1
    assert any("S.b" in line and "boom" in line for line in lines)


def test_rostest_wrapper_is_not_counted_but_a_dead_test_node_fails(tmp_path):
    rc, lines = run(tmp_path, {"rostest-x.xml": ROSTEST_WRAPPER, "rosunit-x.xml": ROSUNIT_DIED,
                               "pytest.xml": PYTEST})
    assert lines[-1] == "1 passed, 1 failed"
    assert rc == 1


def test_all_green_exits_zero(tmp_path):
    rc, lines = run(tmp_path, {"pytest.xml": PYTEST})
    assert (rc, lines[-1]) == (0, "1 passed, 0 failed")


def test_missing_results_fail(tmp_path):
    rc, lines = run(tmp_path, {})
    assert rc == 1 and lines[-1].endswith("failed") and not lines[-1].endswith(" 0 failed")
