#!/usr/bin/env python3
"""The delayed zero-order hold of the testbed against an independent oracle.

usage: delay_oracle.py DUMP        DUMP: the delayed_zoh_dump executable

For systems generated here at random (fixed numpy seed: fast and slow modes, unstable ones,
several inputs and outputs, continuous and discrete), delays of a fraction of a period, of
whole periods and of both, the testbed's Φ, Γ₀, Γ₁ (Åström & Wittenmark, Computer-Controlled
Systems, ch. 2) are compared with
  - Φ = scipy.linalg.expm(A Ts),
  - Γ₀ = ∫₀^{Ts−τ} e^{As} ds B and Γ₁ = e^{A(Ts−τ)} ∫₀^τ e^{As} ds B by adaptive quadrature
    (scipy.integrate.quad_vec), and Γ₀ + Γ₁ with scipy.signal.cont2discrete,
and its augmented system (state x_k and the past inputs) is run beside the continuous plant
integrated by scipy.integrate.solve_ivp with each command switched in at its landing instant.
Nothing here calls the testbed's numerics except through DUMP. Exit 0 when every case agrees.
"""
import json
import math
import subprocess
import sys

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.signal

SEED = 20261215
CASES = 40


def random_case(rng, index):
    n = int(rng.integers(1, 6))
    m = int(rng.integers(1, 4))
    p = int(rng.integers(1, 3))
    Ts = float(rng.choice([0.01, 0.05, 0.1, 1.0]))
    # Modes of |λ| Ts between 0.1 and 3, real parts at most 0.3 / Ts: fast and slow modes,
    # some unstable, none so unstable that 12 periods overflow the comparison.
    A = rng.normal(size=(n, n)) * float(rng.uniform(0.1, 3.0)) / (Ts * math.sqrt(n))
    shift = max(0.0, float(np.max(np.linalg.eigvals(A).real)) - 0.3 / Ts)
    A -= shift * np.eye(n)
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(p, n))
    D = rng.normal(size=(p, m)) if index % 5 == 0 else np.zeros((p, m))
    kind = index % 4
    frac = float(rng.uniform(0.02, 0.98))
    if index % 13 == 3:
        frac = 1e-6  # a switch just after the sample instant
    if index % 13 == 7:
        frac = 0.999  # and just before the next
    whole = int(rng.integers(1, 4))
    delay = {0: frac * Ts, 1: (whole + frac) * Ts, 2: whole * Ts, 3: 0.0}[kind]
    return {"A": A, "B": B, "C": C, "D": D, "Ts": Ts, "delay_s": delay, "discrete": False}


def fast_mode_case():
    """The plant of issue 12: A = [[0, 1], [0, −20]], Ts = 0.05, 15 ms and 25 ms."""
    A = np.array([[0.0, 1.0], [0.0, -20.0]])
    B = np.array([[0.0], [20.0]])
    C = np.array([[1.0, 0.0]])
    D = np.zeros((1, 1))
    return [{"A": A, "B": B, "C": C, "D": D, "Ts": 0.05, "delay_s": d, "discrete": False}
            for d in (0.015, 0.025, 0.065)]


def discrete_case(rng, whole):
    n, m = 3, 2
    A = rng.normal(size=(n, n)) / math.sqrt(n)
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(1, n))
    D = np.zeros((1, m))
    # A fraction is ignored by a discrete model: its step takes the input in effect then.
    return {"A": A, "B": B, "C": C, "D": D, "Ts": 0.1, "delay_s": (whole + 0.4) * 0.1,
            "discrete": True}


def integral(A, B, t):
    """∫₀ᵗ e^{As} ds B by adaptive quadrature."""
    if t == 0.0:
        return np.zeros_like(B)
    val, _err = scipy.integrate.quad_vec(lambda s: scipy.linalg.expm(A * s) @ B, 0.0, t,
                                         epsabs=1e-14, epsrel=1e-12)
    return val


def close(name, got, want, tol, failures, label):
    got = np.asarray(got, dtype=float)
    want = np.asarray(want, dtype=float)
    if got.shape != want.shape:
        failures.append(f"{label}: {name} is {got.shape}, expected {want.shape}")
        return
    err = float(np.max(np.abs(got - want))) if got.size else 0.0
    scale = 1.0 + (float(np.max(np.abs(want))) if want.size else 0.0)
    if not err <= tol * scale:
        failures.append(f"{label}: {name} off by {err:.3g} (scale {scale:.3g}, tol {tol:g})")


def split(case):
    period_ns = round(case["Ts"] * 1e9)
    delay_ns = round(case["delay_s"] * 1e9)
    return delay_ns // period_ns, (delay_ns % period_ns) * 1e-9


def simulate_continuous(case, inputs, periods):
    """x(t_k), k = 0..periods, and u(t_k⁻), of the continuous plant from x = 0 with command j
    landing at t_j + delay (a zero input before the first lands), by solve_ivp."""
    A, B, Ts, delay = case["A"], case["B"], case["Ts"], case["delay_s"]
    whole, frac = split(case)
    land = [(j + whole) * Ts + frac for j in range(len(inputs))]

    def u_at(t):  # the input in effect just after t
        u = np.zeros(B.shape[1])
        for j, tl in enumerate(land):
            if tl <= t + 1e-15:
                u = inputs[j]
        return u

    x = np.zeros(A.shape[0])
    states, before = [x.copy()], [np.zeros(B.shape[1])]
    for k in range(periods):
        t0, t1 = k * Ts, (k + 1) * Ts
        cuts = sorted({t0, t1, *[tl for tl in land if t0 < tl < t1]})
        for a, b in zip(cuts[:-1], cuts[1:]):
            u = u_at(a)
            sol = scipy.integrate.solve_ivp(lambda _t, xx: A @ xx + B @ u, (a, b), x,
                                            method="DOP853", rtol=1e-12, atol=1e-13)
            x = sol.y[:, -1]
        states.append(x.copy())
        before.append(u_at(cuts[-2]))
    return states, before


def check_augmented(case, got, rng, failures, label):
    m = case["B"].shape[1]
    periods = 12
    inputs = [rng.normal(size=m) for _ in range(periods)]
    F, G = np.array(got["F"]), np.array(got["G"])
    Ca, Da = np.array(got["C_aug"]), np.array(got["D_aug"])
    n = case["A"].shape[0]
    z = np.zeros(F.shape[0])
    if case["discrete"]:
        whole, _ = split(case)
        x = np.zeros(n)
        for k in range(periods):
            # The discrete plant steps with the input in effect at t_{k+1}: command k − whole.
            u = inputs[k - whole] if k - whole >= 0 else np.zeros(m)
            x = case["A"] @ x + case["B"] @ u
            z = F @ z + G @ inputs[k]
            close(f"x_{k + 1}", z[:n], x, 1e-9, failures, label)
        return
    states, before = simulate_continuous(case, inputs, periods)
    if np.any(case["D"]) and np.any(Da):
        failures.append(f"{label}: a feedthrough D must read the input in effect at t_k, a "
                        "past-input slot, not the command being sent")
    for k in range(periods):
        z_next = F @ z + G @ inputs[k]
        y_true = case["C"] @ states[k + 1] + case["D"] @ before[k + 1]
        close(f"x_{k + 1}", z_next[:n], states[k + 1], 1e-8, failures, label)
        close(f"y_{k + 1}", Ca @ z_next, y_true, 1e-8, failures, label)
        z = z_next


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    rng = np.random.default_rng(SEED)
    cases = [random_case(rng, i) for i in range(CASES)] + fast_mode_case()
    cases += [discrete_case(rng, w) for w in (0, 2)]
    payload = json.dumps([{k: (v.tolist() if isinstance(v, np.ndarray) else v)
                           for k, v in c.items()} for c in cases])
    res = subprocess.run([sys.argv[1]], input=payload, capture_output=True, text=True,
                         check=False)
    if res.returncode != 0:
        print(f"delayed_zoh_dump failed ({res.returncode}): {res.stderr}", file=sys.stderr)
        return 1
    answers = json.loads(res.stdout)
    # zip stops at the shorter list: a dump that answered fewer systems would check fewer.
    assert len(answers) == len(cases), f"{len(answers)} answers for {len(cases)} systems"
    failures = []
    failed_cases = 0
    for i, (case, got) in enumerate(zip(cases, answers)):
        label = (f"case {i} (n={case['A'].shape[0]}, m={case['B'].shape[1]}, Ts={case['Ts']}, "
                 f"delay={case['delay_s']:.6g}{', discrete' if case['discrete'] else ''})")
        before = len(failures)
        A, B, Ts = case["A"], case["B"], case["Ts"]
        whole, frac = split(case)
        if got["whole_periods"] != whole:
            failures.append(f"{label}: {got['whole_periods']} whole periods, expected {whole}")
        if case["discrete"]:
            close("Phi", got["Phi"], A, 0.0, failures, label)
            close("Gamma0", got["Gamma0"], B, 0.0, failures, label)
            close("Gamma1", got["Gamma1"], np.zeros_like(B), 0.0, failures, label)
        else:
            if abs(got["fraction_s"] - frac) > 1e-12:
                failures.append(f"{label}: fraction {got['fraction_s']}, expected {frac}")
            close("Phi", got["Phi"], scipy.linalg.expm(A * Ts), 1e-10, failures, label)
            g0 = integral(A, B, Ts - frac)
            g1 = scipy.linalg.expm(A * (Ts - frac)) @ integral(A, B, frac)
            close("Gamma0", got["Gamma0"], g0, 1e-10, failures, label)
            close("Gamma1", got["Gamma1"], g1, 1e-10, failures, label)
            Bd = scipy.signal.cont2discrete((A, B, case["C"], case["D"]), Ts, method="zoh")[1]
            close("Gamma0 + Gamma1", np.array(got["Gamma0"]) + np.array(got["Gamma1"]), Bd,
                  1e-10, failures, label)
        check_augmented(case, got, rng, failures, label)
        failed_cases += 1 if len(failures) > before else 0
    print(f"delay_oracle: {len(cases)} systems ({CASES} random, 3 of issue 12's fast-mode plant, "
          f"2 discrete) against scipy: {len(failures)} disagreement(s)")
    for f in failures[:20]:
        print("  " + f)
    print(f"{len(cases) - failed_cases} passed, {failed_cases} failed")
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
