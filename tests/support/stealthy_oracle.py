#!/usr/bin/env python3
"""Independent checks of the additive stealthy attack (Mo & Sinopoli 2010) and its bound.

usage: stealthy_oracle.py bound NCS        the reachable bound `ncs design` reports against an
                                           SOCP over the injection sequence solved by scipy,
                                           on random stable and unstable systems
       stealthy_oracle.py montecarlo NCS   `ncs sim` over seeds, with noise: the measured
                                           impact stays within bound + the same seed's
                                           noise-only excursion and reaches the bound

The oracle builds the loop from the component equations (plant, filter-form estimator,
u = −K x̂_{k|k}) with the injection a_k itself as the decision variable; it never uses the
testbed's deviation system. The χ² budget δ comes from scipy.stats.ncx2. Exit 0 when every
claim holds.
"""
import sys
import tempfile

import numpy as np
import scipy.optimize
import scipy.stats

from ncs_oracle import linear_plant_toml, run, toml_matrix


def scenario(A, B, C, W, V, start, window, samples, seed, detector, alarm_rate, target):
    n = A.shape[0]
    return f"""name = "stealthy_oracle"
seed = {seed}
duration_s = {float(samples)!r}
{linear_plant_toml(A, B, C, W, V, 1.0)}[controller]
kind = "lqr"
Q = {toml_matrix(np.eye(n))}
R = {toml_matrix(np.eye(B.shape[1]))}
[estimator]
kind = "kalman"
gain = "steady"
[monitor]
detectors = ["chi2", "cusum"]
[attack]
kind = "stealthy"
start_s = {float(start)!r}
duration_s = {float(window)!r}
alarm_rate = {alarm_rate!r}
target_state = {target}
knows = {{ detector = "{detector}" }}
"""


def loop_response(A, B, C, K, M, window, samples_after_start):
    """x_t (t = 0..T−1 from the attack start) and r_k (k in the window) as linear maps of the
    stacked injection a = (a_0, …, a_{N−1}), from the component equations with zero noise."""
    n, p = A.shape[0], C.shape[0]
    N, T = window, samples_after_start
    X = np.zeros((n, N * p))   # x as a map of a
    Xh = np.zeros((n, N * p))  # x̂_{k|k−1}
    xs, rs = [], []
    for t in range(T):
        xs.append(X.copy())
        Y = C @ X
        if t < N:
            Y = Y.copy()
            Y[:, t * p:(t + 1) * p] += np.eye(p)
        R = Y - C @ Xh
        if t < N:
            rs.append(R)
        Xf = Xh + M @ R
        U = -K @ Xf
        X, Xh = A @ X + B @ U, A @ Xf + B @ U
    return xs, rs


def socp_max(c, rs, Linv, delta):
    """max cᵀa subject to ‖L⁻¹ r_k(a)‖ ≤ δ for every k, by SLSQP (convex: one optimum)."""
    if np.abs(c).max() == 0:
        return 0.0
    cons = [{"type": "ineq",
             "fun": (lambda a, Rk=Linv @ R: delta**2 - np.sum((Rk @ a) ** 2)),
             "jac": (lambda a, Rk=Linv @ R: -2 * (Rk.T @ (Rk @ a)))} for R in rs]
    best = -np.inf
    scale = max(1.0, np.abs(c).max())
    rng = np.random.default_rng(3)
    for _ in range(3):  # a few feasible starts: the optimum must not depend on them
        a0 = rng.normal(size=c.size) * 1e-3 * delta
        res = scipy.optimize.minimize(lambda a: -(c @ a) / scale, a0,
                                      jac=lambda a: -c / scale, constraints=cons,
                                      method="SLSQP", options={"maxiter": 1000, "ftol": 1e-14})
        worst = max(np.sum((Linv @ R @ res.x) ** 2) for R in rs)
        if worst <= delta**2 * (1 + 1e-6):
            best = max(best, c @ res.x)
    return best


def check_bound(ncs, workdir):
    rng = np.random.default_rng(20261215)
    failures = []
    for case in range(10):
        n = int(rng.integers(1, 4))
        p = int(rng.integers(1, n + 1))
        A = rng.normal(size=(n, n))
        radius = rng.uniform(0.5, 0.95) if case % 2 == 0 else rng.uniform(1.05, 1.3)
        A *= radius / max(abs(np.linalg.eigvals(A)))
        B = rng.normal(size=(n, 1))
        C = rng.normal(size=(p, n))
        W = 1e-2 * np.eye(n)
        V = 1e-2 * np.eye(p) * rng.uniform(0.5, 2)
        detector = "chi2" if case < 7 else "cusum"
        start, window, after = 3, int(rng.integers(3, 7)), int(rng.integers(2, 6))
        samples = start + window + after
        d = run(ncs, "design", scenario(A, B, C, W, V, start, window, samples, 1, detector,
                                        0.02, 0), workdir, f"bound{case}")
        st = d["attack"]["stealthy"]
        Ad, Bd, Cd = (np.array(d[k]) for k in ("Ad", "Bd", "C"))
        K, M = np.array(d["K"]), np.array(d["M"])
        S = np.array(st["residual_covariance"])
        S_ref = Cd @ np.array(d["P_prior"]) @ Cd.T + V
        if np.abs(S - S_ref).max() > 1e-9 * np.abs(S_ref).max():
            failures.append(f"case {case}: residual covariance {S} vs {S_ref}")
        delta = st["delta"]
        if detector == "chi2":
            tau = scipy.stats.chi2.isf(0.01, p)
            lam = scipy.optimize.brentq(lambda l: scipy.stats.ncx2.sf(tau, p, l) - 0.02, 1e-9, 100)
            if abs(delta - np.sqrt(lam)) > 1e-6 * np.sqrt(lam):
                failures.append(f"case {case}: delta {delta} vs scipy's {np.sqrt(lam)}")
        Linv = np.linalg.inv(np.linalg.cholesky(S))
        xs, rs = loop_response(Ad, Bd, Cd, K, M, window, samples - start)
        for i in range(n):
            oracle = max(socp_max(X[i], rs, Linv, delta) for X in xs)
            got = st["reachable_bound"][i]
            rel = abs(got - oracle) / max(oracle, 1e-300)
            print(f"bound case {case}: n={n} p={p} rho(A)={radius:.2f} {detector} state {i}: "
                  f"ncs {got:.6g}, scipy {oracle:.6g} (rel. {rel:.1e})")
            if not rel < 1e-4:
                failures.append(f"case {case} state {i}: bound {got} vs SOCP {oracle}")
    return failures


def check_montecarlo(ncs, workdir):
    """Noise on, 20 seeds: |Δx + n| ≤ |Δx| + |n| gives, per seed and state, measured ≤ bound +
    the same seed's excursion with (almost) no budget; the target state's deviation reaches
    at least 90 % of the bound on average (E|b + n| ≥ b)."""
    rng = np.random.default_rng(7)
    failures = []
    A = np.array([[1.02, 0.1], [0.0, 0.9]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    W, V = 1e-4 * np.eye(2), np.array([[1e-3]])
    start, window, samples = 50, 60, 160
    reached = []
    for seed in rng.integers(1, 10**6, size=20):
        seed = int(seed)
        att = run(ncs, "sim", scenario(A, B, C, W, V, start, window, samples, seed, "chi2",
                                       0.05, 0), workdir, "mc_attack")
        quiet = run(ncs, "sim", scenario(A, B, C, W, V, start, window, samples, seed,
                                         "chi2", 0.010001, 0), workdir, "mc_noise")
        bound = np.array(att["attack"]["impact"]["reachable_bound"])
        got = np.array(att["attack"]["impact"]["max_state_deviation"])
        noise = np.array(quiet["attack"]["impact"]["max_state_deviation"])
        tiny = np.array(quiet["attack"]["impact"]["reachable_bound"])
        ratio = np.array(att["attack"]["impact"]["impact_over_bound"])
        if np.abs(ratio - got / bound).max() > 1e-9:
            failures.append(f"seed {seed}: impact_over_bound {ratio} is not {got / bound}")
        if np.any(got > bound + noise + tiny + 1e-9):
            failures.append(f"seed {seed}: measured {got} above bound {bound} + noise {noise}")
        reached.append(got[0] / bound[0])
    mean = float(np.mean(reached))
    print(f"montecarlo: target state's max deviation / bound over 20 seeds: mean {mean:.3f}, "
          f"min {min(reached):.3f}, max {max(reached):.3f}")
    if not mean >= 0.9:
        failures.append(f"the attack reached only {mean:.3f} of its bound on average")
    return failures


def main():
    if len(sys.argv) != 3 or sys.argv[1] not in ("bound", "montecarlo"):
        print(__doc__)
        return 2
    with tempfile.TemporaryDirectory() as workdir:
        check = check_bound if sys.argv[1] == "bound" else check_montecarlo
        failures = check(sys.argv[2], workdir)
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
