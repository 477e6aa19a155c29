#!/usr/bin/env python3
"""Count every test result (gtest, rostest, pytest: JUnit XML) and print 'N passed, N failed'.

Exits non-zero if any test failed or errored, or if no result was found at all. catkin writes a
MISSING-*.xml placeholder for a test that produced no result; it counts as a failure. rostest
writes one wrapper case per launch file beside its test node's own cases: only the latter count
(a failed wrapper counts as a failure).
"""
import glob
import os
import sys
import xml.etree.ElementTree as ET


def cases(path):
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        yield (os.path.basename(path), "unreadable result file: %s" % e, "failed")
        return
    found = False
    for case in root.iter("testcase"):
        found = True
        name = "%s.%s" % (case.get("classname", ""), case.get("name", ""))
        wrapper = case.get("classname") == "rostest.runner.RosTest"
        if wrapper and case.find("failure") is None and case.find("error") is None:
            continue  # rostest's per-launch wrapper: its test node's own cases are counted
        if case.find("failure") is not None or case.find("error") is not None:
            node = case.find("failure") if case.find("failure") is not None else case.find("error")
            yield (name, (node.get("message") or node.text or "").strip()[:300], "failed")
        elif case.find("skipped") is not None:
            yield (name, (case.find("skipped").get("message") or "").strip()[:300], "skipped")
        else:
            yield (name, "", "passed")
    if not found:
        yield (os.path.basename(path), "no test case ran (%s errors reported: did the test "
               "node die? see build/ros_home/log)" % root.get("errors", "?"), "failed")


def main(folder):
    files = sorted(glob.glob(os.path.join(folder, "**", "*.xml"), recursive=True))
    counts = {"passed": 0, "failed": 0, "skipped": 0}
    failures, skips = [], []
    if not os.path.exists(os.path.join(folder, "pytest.xml")):
        counts["failed"] += 1
        failures.append(("pytest", "pytest wrote no results (did it crash?)"))
    for path in files:
        for name, message, status in cases(path):
            counts[status] += 1
            if status == "failed":
                failures.append((name, message))
            elif status == "skipped":
                skips.append((name, message))
    for name, message in skips:
        print("SKIPPED %s: %s" % (name, message))
    for name, message in failures:
        print("FAILED  %s: %s" % (name, message.splitlines()[0] if message else ""))
    if not files:
        counts["failed"] += 1
        print("FAILED  no test results found in %s" % folder)
    if counts["skipped"]:   # before the last line, which stays exactly 'N passed, N failed'
        print("%d skipped (named above)" % counts["skipped"])
    print("%d passed, %d failed" % (counts["passed"], counts["failed"]))
    return 1 if counts["failed"] else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "build/test_results"))
