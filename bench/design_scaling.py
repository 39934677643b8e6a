#!/usr/bin/env python3
"""`ncs design` against scipy's solve_discrete_are at growing state dimension (issue 14).

For each n a random discrete plant (m = p = max(1, n // 10), a few unstable modes, full
rank B and C) is written as a linear scenario with an LQR controller and a Kalman filter.
The same run times, alternately, the whole `ncs design --json` process (structure, two
DAREs, zeros, the stationary covariance of the joint loop) and scipy's DAREs of the same
plant, the controller's alone and with the filter's, and prints the medians and the median of
each round's ratio. Not a pass/fail test: a timing on a shared machine.

    python3 bench/design_scaling.py --ncs build/bin/ncs [--sizes 50,100,200] [--repeats 3]
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy.linalg

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests",
                                "support"))
from ncs_oracle import toml_matrix  # noqa: E402


def rounded(M):
    """Six significant digits: the n = 200 scenario stays under the 1 MiB scenario cap, and
    scipy solves the very matrices `ncs design` reads."""
    return np.vectorize(lambda v: float(f"{v:.6g}"))(M)


def plant(n, rng):
    k = max(1, n // 10)
    # Orthogonal similarity of a block diagonal with moduli in [0.5, 1.05]: conditioned like
    # a sampled physical plant, with a few unstable modes for the controller to move.
    radii = np.linspace(0.5, 1.05, n)
    D = np.diag(radii)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    A = Q @ D @ Q.T + 0.05 * np.triu(rng.standard_normal((n, n)), 1) / np.sqrt(n)
    B = rng.standard_normal((n, k))
    C = rng.standard_normal((k, n))
    return rounded(A), rounded(B), rounded(C)


def scenario(A, B, C):
    n, p = A.shape[0], C.shape[0]
    return f"""name = "design_scaling"
seed = 1
duration_s = 1.0
[plant]
model = "linear"
discrete = true
Ts = 0.01
A = {toml_matrix(A).replace(", ", ",")}
B = {toml_matrix(B).replace(", ", ",")}
C = {toml_matrix(C).replace(", ", ",")}
W = [{", ".join(["1e-4"] * n)}]
V = [{", ".join(["1e-3"] * p)}]
[controller]
kind = "lqr"  # Q = I, R = I
[estimator]
kind = "kalman"
[monitor]
detectors = ["chi2"]
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ncs", default="build/bin/ncs")
    ap.add_argument("--sizes", default="50,100,200")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error("--repeats must be at least 1")
    rng = np.random.default_rng(14)
    # One DARE is the yardstick; the design itself solves two (LQR and Kalman).
    print(f"{'n':>5} {'ncs design s':>13} {'scipy DARE s':>13} {'ratio':>7}"
          f" {'scipy 2 DAREs':>14} {'ratio':>7}")
    with tempfile.TemporaryDirectory() as work:
        for n in (int(v) for v in args.sizes.split(",")):
            A, B, C = plant(n, rng)
            path = os.path.join(work, f"n{n}.toml")
            with open(path, "w", encoding="utf-8") as f:
                f.write(scenario(A, B, C))
            ours, theirs, both = [], [], []
            p = C.shape[0]
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                res = subprocess.run([args.ncs, "design", "--json", path], capture_output=True,
                                     text=True, check=False)
                ours.append(time.perf_counter() - t0)
                if res.returncode not in (0, 4):
                    sys.exit(f"ncs design failed at n = {n} ({res.returncode}): {res.stderr}")
                t0 = time.perf_counter()
                scipy.linalg.solve_discrete_are(A, B, np.eye(n), np.eye(B.shape[1]))
                t1 = time.perf_counter()
                scipy.linalg.solve_discrete_are(A.T, C.T, 1e-4 * np.eye(n), 1e-3 * np.eye(p))
                theirs.append(t1 - t0)
                both.append(time.perf_counter() - t0)
            a, b, c = (statistics.median(v) for v in (ours, theirs, both))
            # Ratios of each round's adjacent timings, then their median: this machine's speed
            # drifts by tens of percent over seconds, which a ratio of medians carries along.
            r1 = statistics.median(o / t for o, t in zip(ours, theirs))
            r2 = statistics.median(o / t for o, t in zip(ours, both))
            print(f"{n:>5} {a:>13.3f} {b:>13.3f} {r1:>7.2f} {c:>14.3f} {r2:>7.2f}", flush=True)


if __name__ == "__main__":
    main()
