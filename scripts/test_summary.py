#!/usr/bin/env python3
"""Counts test cases in the JUnit XML files under a results directory and prints one closing line,
'tests: N passed, N failed, N skipped'. catkin_test_results double-counts gtest >= 1.10 files (it adds the
<testsuites> total to the <testsuite> ones), so we count <testcase> elements ourselves.
Exit status 1 if any test failed or errored, or if no test ran."""
import pathlib
import sys
import xml.etree.ElementTree as ET


def main(root):
    passed = failed = skipped = 0
    bad_files = []
    for path in sorted(pathlib.Path(root).rglob("*.xml")):
        try:
            tree = ET.parse(path)
        except ET.ParseError as e:
            bad_files.append(f"{path}: {e}")
            continue
        for case in tree.iter("testcase"):
            if case.find("failure") is not None or case.find("error") is not None:
                failed += 1
                print(f"FAILED: {path.name}: {case.get('classname')}.{case.get('name')}")
            elif case.find("skipped") is not None or case.get("status") == "notrun":
                skipped += 1
            else:
                passed += 1
    for b in bad_files:
        print(f"FAILED: unreadable result file {b}")
    failed += len(bad_files)
    if passed + failed == 0:
        print("tests: 0 passed, 1 failed (no test results found)")
        return 1
    print(f"tests: {passed} passed, {failed} failed, {skipped} skipped")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "build/test_results"))
