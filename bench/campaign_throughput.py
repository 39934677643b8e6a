#!/usr/bin/env python3
"""A Monte Carlo campaign at scale (issue 13): `ncs sweep` of the quadruple tank (P−) with
chi2 and cusum, 10⁵ runs of 10³ samples by default, every sample's statistics recorded
(the ROC histograms), on the given threads. Prints wall and CPU time, the rates, the peak
memory and the output size, and checks the campaign holds what was asked: every run, and
each detector's null histogram counting every sample. Not a pass/fail test: a timing on a
shared machine (the goal, 120 s on 2 cores, is reported as met or not).

    python3 bench/campaign_throughput.py --ncs build/bin/ncs [--runs 100000] [--jobs 2]
"""
import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
GOAL_S = 120.0


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ncs", default=os.path.join(HERE, "..", "build", "bin", "ncs"))
    ap.add_argument("--scenario", default=os.path.join(HERE, "..", "scenarios",
                                                       "quadruple_tank_pminus.toml"))
    ap.add_argument("--runs", type=int, default=100000)
    ap.add_argument("--samples", type=int, default=1000, help="per run (the scenario's Ts is 1 s)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--keep", help="leave the campaign in this directory")
    args = ap.parse_args(argv)
    if args.runs < 1 or args.samples < 1:
        ap.error("--runs and --samples must be at least 1")

    work = tempfile.mkdtemp(prefix="ncs-campaign-bench-")
    out = args.keep or os.path.join(work, "campaign")
    cmd = [args.ncs, "sweep", args.scenario, "--seeds", str(args.runs), "--set",
           f"duration_s={args.samples}", "--out", out, "-q", "-j", str(args.jobs)]
    try:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.monotonic()
        done = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        wall = time.monotonic() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if done.returncode != 0:
            print(f"campaign_throughput: ncs sweep failed ({done.returncode}): {done.stderr}",
                  file=sys.stderr)
            return 1
        with open(os.path.join(out, "cells.json"), encoding="utf-8") as f:
            cell = json.load(f)["cells"][0]
        problems = []
        if cell["runs"] != args.runs:
            problems.append(f"{cell['runs']} runs in cells.json, asked {args.runs}")
        names = [d["name"] for d in cell["detectors"]]
        if names != ["chi2", "cusum"]:
            problems.append(f"detectors {names}, expected chi2 and cusum")
        # Every sample's statistic is in its run's histograms (a nominal campaign has no
        # attack window, so no ROC: the null histograms are what it records).
        with open(os.path.join(out, "runs.jsonl"), encoding="utf-8") as f:
            first = json.loads(f.readline())
        for d in first["detectors"]:
            counted = sum(n for _, n in d["null_statistics"]["bins"])
            if counted != args.samples:
                problems.append(f"{d['name']}: {counted} statistics recorded in run 0, "
                                f"expected {args.samples}")
        rows_bytes = os.path.getsize(os.path.join(out, "runs.jsonl"))
    finally:
        shutil.rmtree(work, ignore_errors=True)

    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    samples = args.runs * args.samples
    print(f"campaign: {args.runs} runs x {args.samples} samples of {os.path.basename(args.scenario)} "
          f"(chi2, cusum; statistics recorded), {args.jobs} threads")
    print(f"wall {wall:.1f} s, CPU {cpu:.1f} s ({cpu / wall:.2f} cores busy), "
          f"peak memory {after.ru_maxrss / 1024:.0f} MiB")
    print(f"{args.runs / wall:.0f} runs/s, {samples / wall / 1e6:.2f} M samples/s "
          f"({samples / cpu / 1e3:.0f} k samples/s per CPU second); runs.jsonl "
          f"{rows_bytes / 2**20:.0f} MiB")
    if args.runs == 100000 and args.samples == 1000 and args.jobs == 2:
        print(f"goal: 10^5 x 10^3 on 2 cores in <= {GOAL_S:.0f} s: "
              f"{'met' if wall <= GOAL_S else 'NOT met'} ({wall:.1f} s)")
    for p in problems:
        print(f"campaign_throughput: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
