#!/usr/bin/env python3
"""Independent checks of the stability basis and of intermittent-observation estimation.

usage: estimation_oracle.py lyapunov NCS          stationary covariance of `ncs design` vs scipy
       estimation_oracle.py sinopoli NCS          Sinopoli et al. 2004's critical arrival rate,
                                                  through `ncs sim` runs over seeds (a test)
       estimation_oracle.py markdown NCS          the same, as docs/estimation.md's tables
       estimation_oracle.py hold NCS              the hold-last-input loop around its
                                                  mean-square critical rate (prints a table)
       estimation_oracle.py schenato NCS          Schenato et al. 2007's TCP-like critical
                                                  rates for the closed loop with sensor and
                                                  actuation loss, zero or hold on a lost
                                                  command (a test; --markdown for the doc)

Everything theoretical here is computed with numpy/scipy from the papers' equations, never
from the testbed's own code: the testbed only runs (`ncs design --json`, `ncs sim`).
Exit 0 when every claim holds.
"""
import json
import math
import sys
import tempfile

import numpy as np
import scipy.linalg

from ncs_oracle import linear_plant_toml, lqg_gains, toml_matrix
import ncs_oracle

TS = 0.01


def scenario(A, B, C, W, V, arrival, samples, seed, detectors='["chi2"]', hold=False,
             deadbeat=False):
    """A discrete linear plant with an LQR loop, a time-varying Kalman filter fed the applied
    input (TCP-like) and Bernoulli loss 1 − arrival on the sensor link. A lost sample brings
    no command: with hold the plant keeps the last one, otherwise it holds it one period and
    then applies zero (its safe input after a 1.5·Ts timeout), so the loop does not run away
    through the held command and the state stays finite (tr P depends on the arrivals only)."""
    timeout = "" if hold else f"actuation_timeout_s = {1.5 * TS!r}\n"
    n = A.shape[0]
    if deadbeat:  # cheap control with B = I: K → A, one command undoes what x̂ knows
        controller = (f'kind = "lqr"\nQ = {toml_matrix(np.eye(n))}\n'
                      f'R = {toml_matrix(1e-8 * np.eye(B.shape[1]))}')
    else:
        controller = f'kind = "lqr"\nQ = {toml_matrix(np.eye(n))}\nR = {toml_matrix(np.eye(B.shape[1]))}'
    return f"""name = "oracle"
seed = {seed}
duration_s = {samples * TS!r}
{linear_plant_toml(A, B, C, W, V, TS, timeout)}[controller]
{controller}
[estimator]
kind = "kalman"
gain = "time_varying"
input = "applied"
[monitor]
detectors = {detectors}
[links.sensor.impair]
loss = {1.0 - arrival!r}
"""


def run(ncs, mode, text, workdir, name):
    """ncs_oracle.run, where a sim must also pass its scenario's own claims (exit 0)."""
    return ncs_oracle.run(ncs, mode, text, workdir, name, sim_returncodes=(0,))


def jump_matrices(A, B, C, K, M, gamma):
    """The joint loop in (x, e = x − x̂_{k|k−1}, u_{k−1}), from the component equations. On
    arrival x̂_{k|k} = x̂_{k|k−1} + M (y − C x̂_{k|k−1}) and u = −K x̂_{k|k}; on loss no
    command is sent, the plant holds u_{k−1} and the estimator predicts with it."""
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    I, Z = np.eye(n), np.zeros
    if gamma:
        IMC = I - M @ C
        F = np.block([[A - B @ K, B @ K @ IMC, Z((n, m))], [Z((n, n)), A @ IMC, Z((n, m))],
                      [-K, K @ IMC, Z((m, m))]])
        G = np.block([[I, -B @ K @ M], [I, -A @ M], [Z((m, n)), -K @ M]])
    else:
        F = np.block([[A, Z((n, n)), B], [Z((n, n)), A, Z((n, m))],
                      [Z((m, n)), Z((m, n)), np.eye(m)]])
        G = np.block([[I, Z((n, p))], [I, Z((n, p))], [Z((m, n + p))]])
    return F, G


# ---------------------------------------------------------------------------------------
# lyapunov: the stationary covariance `ncs design` reports, against scipy and Monte Carlo


def check_lyapunov(ncs, workdir):
    rng = np.random.default_rng(20261215)
    failures = []
    for case in range(8):
        n = int(rng.integers(1, 4))
        p = int(rng.integers(1, n + 1))
        A = rng.normal(size=(n, n))
        A *= rng.uniform(0.6, 1.15) / max(abs(np.linalg.eigvals(A)))
        B = rng.normal(size=(n, 1))
        C = rng.normal(size=(p, n))
        L = rng.normal(size=(n, n))
        W = 1e-3 * (L @ L.T + 0.1 * np.eye(n))
        W = 0.5 * (W + W.T)
        V = 1e-3 * np.eye(p) * rng.uniform(0.5, 2)
        arrival = float(rng.uniform(0.7, 1.0))
        d = run(ncs, "design", scenario(A, B, C, W, V, arrival, 100, 1), workdir,
                f"lyap{case}")
        Ad, Bd, Cd = (np.array(d[k]) for k in ("Ad", "Bd", "C"))
        K, M = np.array(d["K"]), np.array(d["M"])
        N = scipy.linalg.block_diag(W, V)
        # Every sample: scipy's discrete Lyapunov solver.
        F1, G1 = jump_matrices(Ad, Bd, Cd, K, M, 1.0)
        nominal = d["stationary_covariance"]["nominal"]
        if max(abs(np.linalg.eigvals(F1))) < 1:
            ref = scipy.linalg.solve_discrete_lyapunov(F1, G1 @ N @ G1.T)
            got = np.array(nominal["joint"])
            err = np.abs(got - ref).max() / np.abs(ref).max()
            print(f"lyapunov case {case}: n={n} p={p} every sample: rel. error {err:.2e}")
            if not err < 1e-8:
                failures.append(f"case {case}: nominal covariance off by {err:.2e}")
        elif nominal["mean_square_stable"]:
            failures.append(f"case {case}: an unstable loop reported mean-square stable")
        # With loss: a Monte Carlo of the jump system, written here, against the design.
        lossy = d["stationary_covariance"]["lossy"]
        F0, G0 = jump_matrices(Ad, Bd, Cd, K, M, 0.0)
        rho = max(abs(np.linalg.eigvals(arrival * np.kron(F1, F1) + (1 - arrival) * np.kron(F0, F0))))
        if abs(rho - lossy["mean_square_radius"]) > 1e-9 * max(1, rho):
            failures.append(f"case {case}: mean-square radius {lossy['mean_square_radius']} vs {rho}")
        if not lossy["mean_square_stable"] or rho > 0.95:
            continue
        paths, steps = 4000, 400
        z = np.zeros((paths, F1.shape[0]))
        Lw = np.linalg.cholesky(N)
        for _ in range(steps):
            g = rng.random(paths) < arrival
            nu = rng.normal(size=(paths, n + p)) @ Lw.T
            z = np.where(g[:, None], z @ F1.T + nu @ G1.T, z @ F0.T + nu @ G0.T)
        mc = z.T @ z / paths
        got = np.array(lossy["joint"])
        # Each entry's Monte Carlo standard error from the paths' spread.
        se = np.sqrt(np.var(z[:, :, None] * z[:, None, :], axis=0) / paths)
        worst = np.max(np.abs(got - mc) / (se + 1e-300))
        print(f"lyapunov case {case}: arrival {arrival:.3f}: worst |design - MC| = {worst:.2f} SE")
        if not worst < 4.5:
            failures.append(f"case {case}: lossy covariance {worst:.1f} standard errors from MC")
    return failures


# ---------------------------------------------------------------------------------------
# sinopoli: the critical arrival rate of Kalman filtering with intermittent observations


def sinopoli_bounds(A, C, W, V):
    """λ_min = 1 − 1/ρ(A)² (Sinopoli et al. 2004, Thm 3: the lower bound S̄ exists iff λ > it)
    and λ_max, the smallest λ for which the modified Riccati iteration
    P⁺ = A P Aᵀ + W − λ A P Cᵀ (C P Cᵀ + V)⁻¹ C P Aᵀ converges (the upper bound V̄ exists)."""
    rho = max(abs(np.linalg.eigvals(A)))
    lam_min = 1 - 1 / rho**2

    def converges(lam):
        return mare(A, C, W, V, lam, iterations=5000) is not None

    lo, hi = 0.0, 1.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if converges(mid) else (mid, hi)
    return lam_min, hi


def mare(A, C, W, V, lam, iterations=100000):
    P = W.copy()
    for _ in range(iterations):
        S = C @ P @ C.T + V
        Pn = A @ P @ A.T + W - lam * A @ P @ C.T @ np.linalg.solve(S, C @ P @ A.T)
        if not np.trace(Pn) < 1e12:
            return None
        if np.abs(Pn - P).max() <= 1e-13 * np.abs(P).max():
            return Pn
        P = Pn
    return None  # still moving: at best critical


def lower_bound(A, W, lam):
    """S̄ = (1 − λ) A S̄ Aᵀ + W: lim E[P] ≥ S̄ (Sinopoli 2004, Thm 4)."""
    return scipy.linalg.solve_discrete_lyapunov(math.sqrt(1 - lam) * A, W)


PLANTS = {
    "scalar": (np.array([[1.2]]), np.array([[1.0]]), np.array([[1.0]])),
    "two-state": (np.array([[1.2, 1.0], [0.0, 1.1]]), np.eye(2),
                  np.array([[1.0, 0.0]])),
}
SHORT, LONG, SEEDS = 100, 800, 20


def mean_trace(ncs, workdir, A, B, C, lam, samples, seed):
    n, p = A.shape[0], C.shape[0]
    # The plant holds its last command over lost samples, as the estimator assumes when it
    # bridges them; below the critical rate that loop itself runs away (the state grows
    # about ×1.3 a sample), so the runs stay short enough for it to stay finite: a run
    # that overflows reports no statistic, though tr P depends on the arrivals only.
    s = run(ncs, "sim", scenario(A, B, C, np.eye(n), np.eye(p), lam, samples, seed, hold=True),
            workdir, "sinopoli")
    e = s["estimation"]
    if e["mean_trace_P_prior"] is None:
        raise RuntimeError("a run reported no mean trace P: " + json.dumps(e))
    return e["mean_trace_P_prior"]


def sweep(ncs, workdir, A, B, C, lam):
    short = [mean_trace(ncs, workdir, A, B, C, lam, SHORT, seed) for seed in range(1, SEEDS + 1)]
    long = [mean_trace(ncs, workdir, A, B, C, lam, LONG, seed) for seed in range(101, 101 + SEEDS)]
    return np.array(short), np.array(long)


def check_sinopoli(ncs, workdir, rows=None):
    """Generated cases: for each plant, arrival rates drawn below the lower bound λ_min and
    above the upper bound λ_max (and above 1 − 1/ρ⁴, where P has a finite variance, so a
    mean over seeds has a confidence interval). Below: the median over seeds of the run's
    mean tr P grows with the run length (×8 samples: the tail index predicts ≥ ×3 at
    λ_c − 0.1, ≥ ×30 at λ = 0.05). Above: it does not grow (< ×1.4), and the long runs' mean
    lies within Sinopoli's bracket tr S̄ ≤ lim E[P] ≤ tr V̄, at 99 %."""
    rng = np.random.default_rng(2004)
    failures = []
    for name, (A, B, C) in PLANTS.items():
        n, p = A.shape[0], C.shape[0]
        lam_min, lam_max = sinopoli_bounds(A, C, np.eye(n), np.eye(p))
        rho = max(abs(np.linalg.eigvals(A)))
        print(f"{name}: lambda_min = {lam_min:.4f}, lambda_max = {lam_max:.4f}")
        below = [float(rng.uniform(0.05, lam_min - 0.1))]
        above = [float(rng.uniform(max(lam_max, 1 - rho**-4) + 0.05, 0.95))]
        for lam in below + above:
            short, long = sweep(ncs, workdir, A, B, C, lam)
            growth = np.median(long) / np.median(short)
            line = (f"{name}: lambda = {lam:.3f}: median mean tr P {np.median(short):.4g} "
                    f"({SHORT} samples) -> {np.median(long):.4g} ({LONG}), growth x{growth:.3g}")
            if lam in below:
                print(line)
                if not growth > 2.0:
                    failures.append(f"{line}: expected growth > 2 below lambda_min")
                continue
            S = np.trace(lower_bound(A, np.eye(n), lam))
            Vb = np.trace(mare(A, C, np.eye(n), np.eye(p), lam))
            mean, se = long.mean(), long.std(ddof=1) / math.sqrt(SEEDS)
            z = 2.861  # t(19) at 99.5 %
            print(f"{line}; mean {mean:.4g} +- {z * se:.3g} (99 %), bracket [{S:.4g}, {Vb:.4g}]")
            if rows is not None:
                rows.append((name, lam, mean, z * se, S, Vb))
            if not growth < 1.4:
                failures.append(f"{line}: expected no growth above lambda_max")
            if not (mean + z * se >= S and mean - z * se <= Vb):
                failures.append(f"{line}: mean outside Sinopoli's bracket [{S:.4g}, {Vb:.4g}]")
    return failures


def markdown(ncs, workdir):
    """docs/estimation.md's measured tables: a sweep of λ for each plant."""
    out = []
    for name, (A, B, C) in PLANTS.items():
        n, p = A.shape[0], C.shape[0]
        lam_min, lam_max = sinopoli_bounds(A, C, np.eye(n), np.eye(p))
        out.append(f"\n### {name}: A = {A.tolist()}, C = {C.tolist()}, W = I, V = I\n")
        out.append(f"Paper (Sinopoli et al. 2004): λ_min = 1 − 1/ρ(A)² = {lam_min:.3f}; "
                   f"upper bound λ_max (modified Riccati iteration converges) = {lam_max:.3f}.\n")
        out.append(f"| λ (arrival) | median mean tr P, {SHORT} samples | median, {LONG} samples "
                   f"| growth | mean ± 99 % CI ({LONG}) | Sinopoli bracket [tr S̄, tr V̄] |")
        out.append("|---|---|---|---|---|---|")
        for lam in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9):
            short, long = sweep(ncs, workdir, A, B, C, lam)
            growth = np.median(long) / np.median(short)
            mean, ci = long.mean(), 2.861 * long.std(ddof=1) / math.sqrt(SEEDS)
            if lam > lam_min:
                S = np.trace(lower_bound(A, np.eye(n), lam))
                Vm = mare(A, C, np.eye(n), np.eye(p), lam)
                bracket = f"[{S:.4g}, {np.trace(Vm):.4g}]" if Vm is not None else f"[{S:.4g}, ∞)"
            else:
                bracket = "unbounded (λ ≤ λ_min)"
            out.append(f"| {lam:.1f} | {np.median(short):.4g} | {np.median(long):.4g} | "
                       f"×{growth:.3g} | {mean:.4g} ± {ci:.3g} | {bracket} |")
    print("\n".join(out))
    return []


def hold_loop(ncs, workdir):
    """The scalar loop when the plant holds its last command over lost samples (steady
    gain, the design's fixed M): the mean-square critical arrival rate from the jump
    system `ncs design` solves (bisection on its mean-square radius), then the stability
    verdict over 20 seeds of 3000 samples around it. Prints; claims nothing."""
    A, B, C = PLANTS["scalar"]

    def text(lam, samples, seed):
        return scenario(A, B, C, np.eye(1), np.eye(1), lam, samples, seed, hold=True).replace(
            'gain = "time_varying"', 'gain = "steady"')

    def radius(lam):
        d = run(ncs, "design", text(lam, 100, 1), workdir, "hold")
        return d["stationary_covariance"]["lossy"]["mean_square_radius"]

    lo, hi = 0.0, 1.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if radius(mid) < 1 else (mid, hi)
    print(f"| mean-square critical arrival rate of the hold loop | {hi:.3f} |")
    print("\n| λ (arrival) | runs called unstable (of 20) | median cost |\n|---|---|---|")
    for lam in (hi - 0.15, hi - 0.05, hi + 0.05, hi + 0.15, hi + 0.25):
        runs = [run(ncs, "sim", text(lam, 3000, seed), workdir, "hold") for seed in range(1, 21)]
        unstable = sum(1 for r in runs if not r["stable"])
        costs = [r["cost"] for r in runs if r["cost"] is not None]
        median = f"{np.median(costs):.4g}" if costs else "null (overflow)"
        print(f"| {lam:.3f} | {unstable} | {median} |")
    return []


# ---------------------------------------------------------------------------------------
# schenato: the closed loop over a lossy sensor link and a lossy actuation link


def loop_scenario(A, B, C, W, V, sensor, command, missing, samples, seed, R=1e-8):
    """The TCP-like loop: the estimator hears the actuation channel as the plant does and
    predicts with the applied input. No actuation timeout, so `missing` alone says what a
    period without its command gets: "zero" (Schenato's u = 0) or "hold"."""
    n, m = A.shape[0], B.shape[1]
    plant_extra = f'actuation_timeout_s = 0\nmissing_command = "{missing}"\n'
    return f"""name = "schenato"
seed = {seed}
duration_s = {samples * TS!r}
{linear_plant_toml(A, B, C, W, V, TS, plant_extra)}[controller]
kind = "lqr"
Q = {toml_matrix(np.eye(n))}
R = {toml_matrix(R * np.eye(m))}
[estimator]
kind = "kalman"
gain = "steady"
input = "applied"
[monitor]
detectors = ["chi2"]
[links.sensor.impair]
loss = {1.0 - sensor!r}
[links.actuation.impair]
loss = {1.0 - command!r}
"""


def loop_modes(A, B, C, K, M, hold):
    """The three modes of the loop per sample, in z = (x, x̂_{k−1|k−1}, u_{k−1}), written from
    the component equations (deliberately not in the design's coordinates): both arrived,
    measurement arrived but its command lost, measurement lost (no command). Returns
    [(F, G)] with z⁺ = F z + G [w; v]."""
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    I, Z = np.eye(n), np.zeros
    h = 1.0 if hold else 0.0
    # Estimator: x̂⁻ = A x̂ + B u_{k−1} (the applied input); on arrival x̂ = x̂⁻ + M (C x + v − C x̂⁻).
    upd_x, upd_xh, upd_u = M @ C, (I - M @ C) @ A, (I - M @ C) @ B  # x̂_{k|k} in (x, x̂, u)
    upd_v = M
    modes = []
    for arrived, delivered in ((True, True), (True, False), (False, False)):
        if arrived:
            xh = np.hstack([upd_x, upd_xh, upd_u])
            xh_v = upd_v
        else:
            xh = np.hstack([Z((n, n)), A, B])
            xh_v = Z((n, p))
        if delivered:
            u = -K @ xh
            u_v = -K @ xh_v
        else:
            u = np.hstack([Z((m, n)), Z((m, n)), h * np.eye(m)])
            u_v = Z((m, p))
        # Plant over period k: x⁺ = A x + B u_k + w; the z⁺ = (x_{k+1}, x̂_{k|k}, u_k).
        F = np.vstack([np.hstack([A, Z((n, n)), Z((n, m))]) + B @ u, xh, u])
        G = np.vstack([np.hstack([I, B @ u_v]), np.hstack([Z((n, n)), xh_v]),
                       np.hstack([Z((m, n)), u_v])])
        modes.append((F, G))
    return modes


def ms_radius(modes, sensor, command):
    pr = (sensor * command, sensor * (1 - command), 1 - sensor)
    FF = sum(p * np.kron(F, F) for p, (F, _) in zip(pr, modes))
    return max(abs(np.linalg.eigvals(FF)))


def critical(radius_of, lo=0.0, hi=1.0, steps=40):
    """The arrival rate at which the mean-square radius crosses 1 (bisection)."""
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if radius_of(mid) < 1 else (mid, hi)
    return hi


SCHENATO = dict(A=np.array([[1.2]]), B=np.array([[1.0]]), C=np.array([[1.0]]),
                W=np.array([[1.0]]), V=np.array([[1e-4]]))
SCHENATO_SEEDS, SCHENATO_SHORT, SCHENATO_LONG = 20, 250, 16000


def design_radius(ncs, workdir, sensor, command, missing):
    """The mean-square radius `ncs design --json` reports for SCHENATO's loop."""
    P = SCHENATO
    text = loop_scenario(P["A"], P["B"], P["C"], P["W"], P["V"], sensor, command, missing, 100, 1)
    return run(ncs, "design", text, workdir, "schenato_design")["stationary_covariance"][
        "lossy"]["mean_square_radius"]


def loop_runs(ncs, workdir, sensor, command, missing, samples, seeds):
    P = SCHENATO
    out = []
    for seed in seeds:
        text = loop_scenario(P["A"], P["B"], P["C"], P["W"], P["V"], sensor, command, missing,
                             samples, seed)
        out.append(run(ncs, "sim", text, workdir, "schenato"))
    return out


def loop_point(ncs, workdir, sensor, command, missing):
    """20 seeds at two run lengths: how many runs were called unstable (long runs), and the
    growth of the median cost from the short runs to the long ones (∞ when most overflow)."""
    seeds = range(1, SCHENATO_SEEDS + 1)
    short = loop_runs(ncs, workdir, sensor, command, missing, SCHENATO_SHORT, seeds)
    long = loop_runs(ncs, workdir, sensor, command, missing, SCHENATO_LONG, seeds)

    def median_cost(runs):
        costs = [r["cost"] if r["cost"] is not None else math.inf for r in runs]
        return float(np.median(costs))

    unstable = sum(1 for r in long if not r["stable"])
    growth = median_cost(long) / median_cost(short)
    return unstable, growth, median_cost(long)


def check_design_radius(ncs, workdir, failures):
    """`ncs design`'s lossy jump system against the one written here, on generated systems,
    both missing-command rules and random arrival rates."""
    rng = np.random.default_rng(2007)
    for case in range(10):
        n = int(rng.integers(1, 4))
        p = int(rng.integers(1, n + 1))
        A = rng.normal(size=(n, n))
        A *= rng.uniform(0.6, 1.3) / max(abs(np.linalg.eigvals(A)))
        B, C = rng.normal(size=(n, 1)), rng.normal(size=(p, n))
        W, V = 1e-2 * np.eye(n), 1e-2 * np.eye(p)
        sensor, command = (float(rng.uniform(0.6, 1.0)) for _ in range(2))
        missing = ("zero", "hold")[case % 2]
        d = run(ncs, "design",
                loop_scenario(A, B, C, W, V, sensor, command, missing, 100, 1, R=1.0), workdir,
                f"radius{case}")
        K, M = np.array(d["K"]), np.array(d["M"])
        Ks, Ms = lqg_gains(np.array(d["Ad"]), np.array(d["Bd"]), C, W, V, 1.0)
        if not (np.allclose(K, Ks, rtol=1e-7, atol=1e-9) and np.allclose(M, Ms, rtol=1e-7, atol=1e-9)):
            failures.append(f"radius case {case}: the design's K or M differs from scipy's")
            continue
        ours = ms_radius(loop_modes(A, B, C, Ks, Ms, missing == "hold"), sensor, command)
        lossy = d["stationary_covariance"]["lossy"]
        err = abs(ours - lossy["mean_square_radius"]) / max(1.0, ours)
        print(f"radius case {case}: n={n} p={p} {missing} sensor {sensor:.3f} command "
              f"{command:.3f}: radius {ours:.6f}, design off by {err:.1e}")
        if not err < 1e-8:
            failures.append(f"radius case {case}: design radius {lossy['mean_square_radius']} vs {ours}")
        if lossy["command_arrival"] != command or lossy["missing_command"] != missing:
            failures.append(f"radius case {case}: the design read the links as {lossy}")


def schenato(ncs, workdir, doc=False):
    """Schenato et al. 2007, TCP-like: bounded cost needs the measurement and the command to
    arrive with probability above 1 − 1/a² each (scalar plant). Here the estimator and the
    plant are the testbed's; only deadbeat control (R → 0) is the paper's limit. Claims:
    along each axis the loop's mean-square critical rate (this file's jump system, with
    scipy's gains) lies within 0.01 of 1 − 1/a² for zero on a lost command, and so does
    the testbed's own (bisected on the radius `ncs design --json` reports), within 10⁻⁶ of
    this file's. 0.1 below it
    ≥ 19 of 20 runs are called unstable and the median over seeds of the run's cost grows
    > ×3 from 250 to 16000 samples. Above a mean-square-unstable loop's second moment grows
    without bound, but a typical path does not: its largest excursion in N samples grows like
    N^β with β = 2 ln a / −ln(1 − ν) for deadbeat control (β > 1 exactly when (1 − ν) a² > 1),
    so the time-averaged cost grows like N^(β−1): ×11 predicted at ν = 0.206 in the limit.
    0.1 above the critical rate the cost grows < ×1.5 and ≤ 2 of 20 runs are called unstable
    (the verdict's own false-alarm bound is 1 % per run). The hold rule's critical rate
    likewise."""
    failures = []
    check_design_radius(ncs, workdir, failures)
    P = SCHENATO
    a = float(P["A"][0, 0])
    paper = 1 - 1 / a**2
    K, M = lqg_gains(P["A"], P["B"], P["C"], P["W"], P["V"], 1e-8)
    rows, rates = [], []
    for missing in ("zero", "hold"):
        modes = loop_modes(P["A"], P["B"], P["C"], K, M, missing == "hold")
        nu_c = critical(lambda nu: ms_radius(modes, 1.0, nu))
        lam_c = critical(lambda lam: ms_radius(modes, lam, 1.0))
        print(f"{missing}: critical command arrival {nu_c:.4f} (sensor 1), critical sensor "
              f"arrival {lam_c:.4f} (commands 1); paper 1 - 1/a^2 = {paper:.4f}")
        # The testbed's own: the same bisection on the radius `ncs design` reports (2⁻²⁵).
        nu_t = critical(lambda nu: design_radius(ncs, workdir, 1.0, nu, missing), steps=25)
        lam_t = critical(lambda lam: design_radius(ncs, workdir, lam, 1.0, missing), steps=25)
        print(f"{missing}: ncs design: critical command arrival {nu_t:.4f} (minus the oracle's: "
              f"{nu_t - nu_c:+.1e}), critical sensor arrival {lam_t:.4f} ({lam_t - lam_c:+.1e})")
        rates.append((missing, "command", "λ = 1", nu_c, nu_t))
        rates.append((missing, "sensor", "ν = 1", lam_c, lam_t))
        if missing == "zero":
            for what, c, t in (("command", nu_c, nu_t), ("sensor", lam_c, lam_t)):
                if not abs(c - paper) < 0.01:
                    failures.append(f"zero: critical {what} arrival {c:.4f}, paper {paper:.4f}")
                if not abs(t - paper) < 0.01:
                    failures.append(f"zero: ncs design's critical {what} arrival {t:.4f}, "
                                    f"paper {paper:.4f}")
                if not abs(t - c) < 1e-6:
                    failures.append(f"zero: ncs design's critical {what} arrival {t:.7f}, "
                                    f"oracle's {c:.7f}")
        points = [("command", nu_c - 0.1, 1.0, nu_c - 0.1), ("command", nu_c + 0.1, 1.0, nu_c + 0.1),
                  ("sensor", lam_c - 0.1, lam_c - 0.1, 1.0), ("sensor", lam_c + 0.1, lam_c + 0.1, 1.0)]
        if missing == "zero":  # inside Schenato's rectangle, outside λν > 1 − 1/a²
            points.append(("both", 0.5, 0.5, 0.5))
        for axis, rate, sensor, command in points:
            if not 0 < rate <= 1:
                continue
            predicted = ms_radius(modes, sensor, command)
            unstable, growth, cost = loop_point(ncs, workdir, sensor, command, missing)
            line = (f"{missing}: sensor {sensor:.3f}, command {command:.3f}: radius {predicted:.3f}, "
                    f"{unstable}/20 called unstable, median cost {cost:.4g}, growth x{growth:.3g}")
            print(line)
            rows.append((missing, sensor, command, predicted, unstable, cost, growth))
            if predicted > 1:
                if not (unstable >= 19 and growth > 3):
                    failures.append(line + ": expected divergence")
            elif not (unstable <= 2 and growth < 1.5):
                failures.append(line + ": expected a bounded loop")
    if doc:
        print("\n| critical rate | paper | oracle | ncs design |\n|---|---|---|---|")
        for missing, what, other, c, t in rates:
            p = f"1 − 1/a² = {paper:.4f}" if missing == "zero" else "—"
            print(f"| {what} arrival ({other}), {missing} on a lost command | {p} | {c:.4f} | "
                  f"{t:.4f} |")
        print("\n| rule on a lost command | sensor arrival λ | command arrival ν | mean-square "
              "radius (oracle) | runs called unstable (of 20) | median cost, "
              f"{SCHENATO_LONG} samples | growth from {SCHENATO_SHORT} |\n|---|---|---|---|---|---|---|")
        for missing, sensor, command, predicted, unstable, cost, growth in rows:
            c = "∞ (overflow)" if math.isinf(cost) else f"{cost:.4g}"
            g = "∞" if math.isinf(growth) or math.isnan(growth) else f"×{growth:.3g}"
            print(f"| {missing} | {sensor:.3f} | {command:.3f} | {predicted:.3f} | {unstable} | {c} | {g} |")
    return failures


def main(argv):
    doc = "--markdown" in argv
    argv = [a for a in argv if a != "--markdown"]
    if len(argv) != 3 or argv[1] not in ("lyapunov", "sinopoli", "markdown", "hold", "schenato"):
        print(__doc__, file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="ncs-oracle-") as workdir:
        failures = {"lyapunov": check_lyapunov, "sinopoli": check_sinopoli,
                    "markdown": markdown, "hold": hold_loop,
                    "schenato": lambda n, w: schenato(n, w, doc)}[argv[1]](argv[2], workdir)
    for f in failures:
        print("FAILED: " + f, file=sys.stderr)
    if argv[1] not in ("markdown", "hold"):
        print(f"{argv[1]}: {'FAILED' if failures else 'passed'}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
