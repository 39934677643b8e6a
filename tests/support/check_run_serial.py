#!/usr/bin/env python3
"""Every test that ctest runs from the given executables has RUN_SERIAL, as ctest itself
reports it (`ctest --show-only=json-v1`), and each executable built in BIN_DIR has tests.

A property written in CMakeLists.txt can be dropped on the way: gtest_discover_tests ends
its PROPERTIES list at its next keyword. Real-time tests that share the machine with their
neighbours measure them, so this checks the effect, not the declaration. The sanitizer
tree builds only some of the executables; those it does not build are passed over, and at
least one must be checked.

    check_run_serial.py CTEST BUILD_DIR BIN_DIR EXECUTABLE...
"""
import json
import os
import subprocess
import sys


def main():
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    ctest, build, bin_dir = sys.argv[1:4]
    executables = {e for e in sys.argv[4:] if os.path.exists(os.path.join(bin_dir, e))}
    for e in sorted(set(sys.argv[4:]) - executables):
        print(f"{e}: not built in this tree, passed over")
    if not executables:
        sys.exit(f"none of {sys.argv[4:]} is built in {bin_dir}: nothing to check")
    out = subprocess.run([ctest, "--show-only=json-v1"], cwd=build, capture_output=True,
                         text=True, check=True).stdout
    seen = {name: 0 for name in executables}
    failures = []
    for test in json.loads(out)["tests"]:
        command = test.get("command") or []
        exe = os.path.basename(command[0]) if command else ""
        if exe not in executables:
            continue
        seen[exe] += 1
        props = {p["name"]: p["value"] for p in test.get("properties", [])}
        if props.get("RUN_SERIAL") is not True:
            failures.append(f"{test['name']} ({exe}) is not RUN_SERIAL")
    failures += [f"{exe}: no tests registered" for exe, n in sorted(seen.items()) if n == 0]
    for f in failures:
        print(f, file=sys.stderr)
    print(f"{sum(seen.values())} real-time tests from {len(seen)} executables checked, "
          f"{len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
