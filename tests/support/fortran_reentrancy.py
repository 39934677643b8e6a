#!/usr/bin/env python3
"""Checks that Fortran routines ncs calls without its lock keep no static state.

core/src/slicot.cpp calls a few SLICOT and LAPACK routines from two threads at once (the
design's Riccati equations and zeros run side by side). Fortran 77 code may keep SAVE
variables or large local arrays in static storage, and the Debian libraries are stripped,
so this reads the machine code of the libraries the ncs executable loads:

- every function's direct calls, tail calls and the functions whose addresses it takes
  (procedure arguments such as DGGES's SELCTG) give the call graph;
- a function that stores to .data or .bss, takes the address of either, or goes through
  the GOT to a variable, keeps static state (thread-local sections are not counted).

It fails when a routine named on the command line reaches such a function, and also when
the analysis does not flag routines known to keep SAVE state (SLICOT's MB01PD, LAPACK's
DLACON): a check that could not see them would pass anything.

    fortran_reentrancy.py NCS_EXECUTABLE ROUTINE [ROUTINE...]
"""
import re
import subprocess
import sys

LIBRARY = re.compile(r"(slicot|lapack|blas)", re.IGNORECASE)
KNOWN_STATEFUL = ("mb01pd_", "dlacon_")
LABEL = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
INSN = re.compile(r"^\s*([0-9a-f]+):\s+(\S+)\s*(.*)$")
TARGET = re.compile(r"<([^>+@]+)(?:@plt)?(?:\+0x[0-9a-f]+)?>")
COMMENT_ADDRESS = re.compile(r"#\s*([0-9a-f]+)")
SECTION = re.compile(r"\]\s+(\S+)\s+\S+\s+([0-9a-f]+)\s+[0-9a-f]+\s+([0-9a-f]+)")


def run(*cmd):
    return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout


def libraries(executable):
    found = []
    for line in run("ldd", executable).splitlines():
        parts = line.split("=>")
        if len(parts) == 2 and LIBRARY.search(parts[0]):
            path = parts[1].split("(")[0].strip()
            if path and path != "not found":
                found.append(path)
    return found


def static_ranges(lib):
    ranges = []
    for line in run("readelf", "-SW", lib).splitlines():
        m = SECTION.search(line)
        if m and m.group(1) in (".data", ".bss"):
            start = int(m.group(2), 16)
            ranges.append((m.group(1), start, start + int(m.group(3), 16)))
    return ranges


def name_of(label):
    return label.split("@@")[0]


def analyse(lib, calls, stateful):
    """Adds lib's call edges to calls and its state-keeping functions to stateful."""
    writable = [(a, b) for _, a, b in static_ranges(lib)]
    current = None
    for line in run("objdump", "-d", "--no-show-raw-insn", lib).splitlines():
        m = LABEL.match(line)
        if m:
            # Local functions have no label: their code counts as the preceding symbol's,
            # which can only add edges and state, never hide them.
            current = name_of(m.group(2))
            calls.setdefault(current, set())
            continue
        m = INSN.match(line)
        if not m or current is None:
            continue
        op, args = m.group(2), m.group(3)
        operands = args.split("#")[0].strip()
        t = TARGET.search(args)
        if t and (op.startswith(("call", "jmp")) or op.startswith("lea")):
            calls[current].add(t.group(1))
        if "GOTPCREL" in args:
            stateful.setdefault(current, set()).add("GOT")
        a = COMMENT_ADDRESS.search(args)
        if not a:
            continue
        address = int(a.group(1), 16)
        if not any(lo <= address < hi for lo, hi in writable):
            continue
        destination = operands.split(",")[-1]
        reads_only = op.startswith(("cmp", "test", "ucomis", "comis", "push"))
        if op.startswith("lea") or ("(%rip)" in destination and not reads_only):
            stateful.setdefault(current, set()).add(op)


def reachable(root, calls):
    seen, todo = set(), [root]
    while todo:
        f = todo.pop()
        if f not in seen:
            seen.add(f)
            todo.extend(calls.get(f, ()))
    return seen


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    libs = libraries(sys.argv[1])
    if not any("slicot" in lib for lib in libs) or not any("lapack" in lib for lib in libs):
        sys.exit(f"FAIL: ldd {sys.argv[1]} names no SLICOT or LAPACK library: {libs}")
    calls, stateful = {}, {}
    for lib in libs:
        analyse(lib, calls, stateful)
    print("libraries:", " ".join(libs))
    failed = False
    present = [known for known in KNOWN_STATEFUL if known in calls]
    if not present:
        print(f"FAIL: none of {' '.join(KNOWN_STATEFUL)} is in the libraries to check against")
        failed = True
    for known in present:
        if known not in stateful:
            print(f"FAIL: {known} keeps SAVE variables, but the analysis does not see them")
            failed = True
    for routine in sys.argv[2:]:
        if routine not in calls:
            print(f"FAIL: {routine} is not in {libs}")
            failed = True
            continue
        tree = reachable(routine, calls)
        inside = sorted(f for f in tree if f in calls)
        outside = sorted(f for f in tree if f not in calls)
        bad = sorted(f for f in inside if f in stateful)
        print(f"{routine}: {len(inside)} routines in the libraries, "
              f"outside them: {' '.join(outside) or 'none'}")
        if bad:
            print(f"FAIL: {routine} reaches routines with static state: {' '.join(bad)}")
            failed = True
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
