"""What the scipy oracles (estimation_oracle.py, stealthy_oracle.py) share: scenario text for a
discrete linear plant, scipy's LQG gains, and running `ncs design --json` or `ncs sim` on a
scenario written to a temporary directory.

Nothing here computes a testbed number: the oracles' theory stays in their own files.
"""
import json
import os
import subprocess

import numpy as np
import scipy.linalg


def toml_matrix(M):
    return "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in M) + "]"


def linear_plant_toml(A, B, C, W, V, Ts, extra=""):
    """The [plant] table of a discrete linear plant x⁺ = A x + B u + w, y = C x + v with
    w ~ N(0, W), v ~ N(0, V). `extra` (whole lines, each ending in a newline) goes after Ts."""
    return (f'[plant]\nmodel = "linear"\ndiscrete = true\nTs = {float(Ts)!r}\n{extra}'
            f"A = {toml_matrix(A)}\nB = {toml_matrix(B)}\nC = {toml_matrix(C)}\n"
            f"W = {toml_matrix(W)}\nV = {toml_matrix(V)}\n")


def lqg_gains(A, B, C, W, V, R):
    """K (LQR, Q = I, R = R·I) and the filter gain M = P Cᵀ (C P Cᵀ + V)⁻¹ from scipy's DARE."""
    n, m = A.shape[0], B.shape[1]
    X = scipy.linalg.solve_discrete_are(A, B, np.eye(n), R * np.eye(m))
    K = np.linalg.solve(R * np.eye(m) + B.T @ X @ B, B.T @ X @ A)
    P = scipy.linalg.solve_discrete_are(A.T, C.T, W, V)
    M = P @ C.T @ np.linalg.inv(C @ P @ C.T + V)
    return K, M


def run(ncs, mode, text, workdir, name, sim_returncodes=(0, 1)):
    """Writes `text` to WORKDIR/NAME.toml and runs it. mode "design": `ncs design --json`,
    which must exit 0 or 4; returns the parsed JSON. mode "sim": `ncs sim` into WORKDIR/NAME,
    which must exit with one of `sim_returncodes` (1: the scenario's [expect] claims failed)
    and write summary.json; returns the summary."""
    path = os.path.join(workdir, name + ".toml")
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    if mode == "design":
        res = subprocess.run([ncs, "design", "--json", path], capture_output=True, text=True,
                             check=False)
        if res.returncode not in (0, 4):
            raise RuntimeError(f"ncs design failed ({res.returncode}): {res.stderr}")
        return json.loads(res.stdout)
    if mode != "sim":
        raise ValueError(f"unknown ncs mode {mode!r}")
    out = os.path.join(workdir, name)
    res = subprocess.run([ncs, "sim", path, "--out", out, "--force", "-q"],
                         capture_output=True, text=True, check=False)
    summary = os.path.join(out, "summary.json")
    if res.returncode not in sim_returncodes or not os.path.exists(summary):
        raise RuntimeError(f"ncs sim failed ({res.returncode}): {res.stderr}")
    with open(summary, encoding="utf-8") as f:
        return json.load(f)
