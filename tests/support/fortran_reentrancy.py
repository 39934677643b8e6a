#!/usr/bin/env python3
"""Checks that Fortran routines ncs calls without its lock keep no static state.

core/src/slicot.cpp calls a few SLICOT and LAPACK routines from two threads at once (the
design's Riccati equations and zeros run side by side). Fortran 77 code may keep SAVE
variables or large local arrays in static storage, and the Debian libraries are stripped,
so this reads the machine code of the libraries the ncs executable loads (objdump,
readelf):

- the call graph: direct calls and jumps resolved by address (to a PLT stub's symbol or
  to the function holding the target), functions whose address is taken (lea, or a load
  from a GOT slot of a function symbol: procedure arguments such as DGGES's SELCTG), and
  indirect calls, which fail the check outside the LAPACK drivers that call a procedure
  argument;
- static state: a store to a writable section (not the GOT, not thread-local), taking the
  address of one, or loading a GOT slot of anything but a function.

It fails when a routine named on the command line reaches state, a call it cannot resolve
or a function outside the libraries that is not libc, libm or libgfortran. It also fails
when the analysis misses what must be there: MB01PD and DLACON keep SAVE variables, AB01ND
calls MB01PD, SB02OD calls DGGES and passes it SB02OV, DGGEV calls DHGEQZ. A blind check
would pass anything.

    fortran_reentrancy.py NCS_EXECUTABLE ROUTINE [ROUTINE...]
"""
import bisect
import re
import subprocess
import sys

LIBRARY = re.compile(r"(slicot|lapack|blas)", re.IGNORECASE)
KNOWN_STATEFUL = ("mb01pd_", "dlacon_")
KNOWN_EDGES = (("ab01nd_", "mb01pd_"), ("sb02od_", "dgges_"), ("sb02od_", "sb02ov_"),
               ("dggev_", "dhgeqz_"))
# LAPACK drivers that call their SELCTG / SELECT procedure argument.
CALLS_PROCEDURE_ARGUMENT = {p + d for p in "sdcz" for d in ("gges_", "ggesx_", "gees_",
                                                             "geesx_", "gges3_")}
# Reached only when an argument is illegal: they print the routine's name and stop the
# process (reference XERBLA), reading the CBLAS globals on the way. Not followed.
ERROR_PATH = {"xerbla_", "cblas_xerbla", "xerbla_array_"}
# Outside the libraries: libc, libm, libgcc's and libgfortran's runtime.
OUTSIDE_ALLOWED = re.compile(
    r"^(_gfortran_\w+|__\w+_chk|__stack_chk_fail|__ctype_\w+|__powi[sdx]f2|__mul[sdx]c3|"
    r"__div[sdx]c3|exit|abort|mem(cpy|set|move|cmp|chr)|str\w+|c?(log|log10|exp|pow|sqrt|"
    r"fabs|abs|hypot|sin|cos|tan|atan|atan2|sinh|cosh|tanh|asin|acos|l?l?round|floor|ceil|"
    r"fmod|copysign|frexp|ldexp|cbrt)[fl]?|xerbla_|cblas_xerbla|xerbla_array_)$")
PREFIXES = {"bnd", "notrack", "lock", "rep", "repz", "repnz", "repe", "repne", "data16",
            "cs", "ds", "addr32"}
READS_ONLY = re.compile(r"^(cmp[bwlq]?|test[bwlq]?|v?u?comis[sd]|push[wlq]?)$")
LABEL = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
INSN = re.compile(r"^\s*([0-9a-f]+):\s+(.*)$")
COMMENT_ADDRESS = re.compile(r"#\s*([0-9a-f]+)")
SECTION = re.compile(r"\]\s+(\S+)\s+\S+\s+([0-9a-f]+)\s+[0-9a-f]+\s+([0-9a-f]+)\s+\S+\s+(\S*)")
NOT_STATE = {".got", ".got.plt", ".tdata", ".tbss", ".init_array", ".fini_array", ".dynamic",
             ".data.rel.ro"}


def run(*cmd):
    return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout


def bare(name):
    return name.split("@")[0]


def libraries(executable):
    found = []
    for line in run("ldd", executable).splitlines():
        parts = line.split("=>")
        if len(parts) == 2 and LIBRARY.search(parts[0]):
            path = parts[1].split("(")[0].strip()
            if path and path != "not found":
                found.append(path)
    return found


class Library:
    def __init__(self, path):
        self.sections = []  # (name, start, end, flags)
        for line in run("readelf", "-SW", path).splitlines():
            m = SECTION.search(line)
            if m:
                start = int(m.group(2), 16)
                self.sections.append((m.group(1), start, start + int(m.group(3), 16),
                                      m.group(4)))
        self.got_slots = {}  # address of a GOT slot -> symbol
        for line in run("readelf", "-rW", path).splitlines():
            f = line.split()
            if len(f) >= 5 and ("GLOB_DAT" in f[2] or "JUMP_SLO" in f[2]):
                self.got_slots[int(f[0], 16)] = bare(f[4])
        self.functions = set()
        for line in run("readelf", "--dyn-syms", "-W", path).splitlines():
            f = line.split()
            if len(f) >= 8 and f[3] in ("FUNC", "IFUNC"):
                self.functions.add(bare(f[7]))

    def section_of(self, address):
        for name, start, end, flags in self.sections:
            if start <= address < end:
                return name, flags
        return None, ""


def analyse(path, calls, state, problems):
    """Adds the library's call edges to calls, its state-keeping functions to state and
    the calls it cannot follow to problems (function -> reasons)."""
    lib = Library(path)
    labels = []  # (address, name) of every label objdump prints, in address order
    body = []  # (function label, op, operands, comment address or None)
    with subprocess.Popen(["objdump", "-d", "--no-show-raw-insn", path], stdout=subprocess.PIPE,
                          text=True) as proc:
        current = None
        for line in proc.stdout:
            line = line.rstrip("\n")
            m = LABEL.match(line)
            if m:
                current = m.group(2)
                labels.append((int(m.group(1), 16), current))
                continue
            m = INSN.match(line)
            if not m or current is None:
                continue
            words = m.group(2).split(None, 1)
            while words and words[0] in PREFIXES:
                words = words[1].split(None, 1) if len(words) > 1 else []
            if not words:
                continue
            op, rest = words[0], words[1] if len(words) > 1 else ""
            operands = rest.split("#")[0].strip()
            c = COMMENT_ADDRESS.search(rest)
            body.append((current, op, operands, int(c.group(1), 16) if c else None))
    if proc.returncode != 0:
        sys.exit(f"FAIL: objdump -d {path} exited with {proc.returncode}")
    starts = [a for a, _ in labels]

    def function_at(address):
        # Code without a label of its own is the preceding label's: an unresolvable name
        # (one outside the dynamic symbols) fails the check when reached.
        i = bisect.bisect_right(starts, address) - 1
        return labels[i][1] if i >= 0 else None

    def node(label):
        if label.endswith("@plt"):
            return bare(label)  # a PLT stub stands for the symbol it binds
        name = bare(label)
        offset = "+" in label or "-" in label  # objdump's name for unlabelled code
        return name if name in lib.functions and not offset else f"?{label}"

    for label, op, operands, address in body:
        if "@plt" in label or label.startswith("."):
            continue  # PLT stubs and sections without symbols: the dynamic linker's
        me = node(label)
        edges = calls.setdefault(me, set())
        branch = op.startswith(("call", "jmp", "j"))
        if branch and operands.startswith("*"):
            if address is not None and address in lib.got_slots:
                edges.add(lib.got_slots[address])  # call *slot(%rip): -fno-plt
            elif op.startswith("call") and me not in CALLS_PROCEDURE_ARGUMENT:
                problems.setdefault(me, set()).add(f"indirect call {op} {operands}")
            continue
        if branch:
            target = re.match(r"^([0-9a-f]+)\b", operands)
            if target:
                t = int(target.group(1), 16)
                section, _ = lib.section_of(t)
                callee = function_at(t)
                if callee is None or section is None:
                    problems.setdefault(me, set()).add(f"branch to {t:#x} outside any section")
                elif node(callee) != me:
                    edges.add(node(callee))
            continue
        if address is None:
            continue
        section, flags = lib.section_of(address)
        if section in (".got", ".got.plt"):
            symbol = lib.got_slots.get(address)
            if symbol is not None and symbol in lib.functions:
                edges.add(symbol)  # a function's address, passed as a procedure argument
            else:
                state.setdefault(me, set()).add(f"GOT slot of {symbol}")
        elif section is not None and "W" in flags and section not in NOT_STATE:
            destination = operands.split(",")[-1]
            if op.startswith("lea") or ("(%rip)" in destination and not READS_ONLY.match(op)):
                state.setdefault(me, set()).add(f"{op} {section}")
        elif section is not None and "X" in flags and op.startswith("lea"):
            edges.add(node(function_at(address)))  # a function's address taken


def reachable(root, calls):
    seen, todo = set(), [root]
    while todo:
        f = todo.pop()
        if f not in seen:
            seen.add(f)
            if f not in ERROR_PATH:
                todo.extend(calls.get(f, ()))
    return seen


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    libs = libraries(sys.argv[1])
    if not any("slicot" in lib for lib in libs) or not any("lapack" in lib for lib in libs):
        sys.exit(f"FAIL: ldd {sys.argv[1]} names no SLICOT or LAPACK library: {libs}")
    calls, state, problems = {}, {}, {}
    for lib in libs:
        analyse(lib, calls, state, problems)
    print("libraries:", " ".join(libs))
    failed = False

    def fail(message):
        nonlocal failed
        print("FAIL:", message)
        failed = True

    for known in KNOWN_STATEFUL:
        if known not in calls:
            fail(f"{known} is not in the libraries: the self-check has nothing to check")
        elif known not in state:
            fail(f"{known} keeps SAVE variables, but the analysis does not see them")
    for caller, callee in KNOWN_EDGES:
        if callee not in reachable(caller, calls):
            fail(f"{caller} calls {callee}, but the call graph does not have it")
    for routine in sys.argv[2:]:
        if routine not in calls:
            fail(f"{routine} is not in {libs}")
            continue
        tree = reachable(routine, calls)
        inside = sorted(f for f in tree if f in calls and f not in ERROR_PATH)
        outside = sorted(f for f in tree if f not in calls or f in ERROR_PATH)
        print(f"{routine}: {len(inside)} functions in the libraries, "
              f"outside them: {' '.join(outside) or 'none'}")
        for f in inside:
            if f in state:
                fail(f"{routine} reaches {f}, which keeps static state ({', '.join(state[f])})")
            if f in problems:
                fail(f"{routine} reaches {f}, which the check cannot follow "
                     f"({'; '.join(sorted(problems[f]))})")
            if f.startswith("?"):
                fail(f"{routine} reaches code with no dynamic symbol: {f}")
        for f in outside:
            if not OUTSIDE_ALLOWED.match(f):
                fail(f"{routine} reaches {f}, outside the libraries checked")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
