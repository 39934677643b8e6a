#!/usr/bin/env python3
"""`ncs report` of a campaign writes runs.parquet where pyarrow is importable: one row per
run with the same values as runs.jsonl.

usage: parquet_check.py REPORT_SCRIPT NCS WORKDIR SCENARIO (run by a python with pyarrow)"""

import json
import os
import shutil
import subprocess
import sys

import pyarrow.parquet


def main(script, ncs, work, scenario):
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    camp = os.path.join(work, "campaign")
    subprocess.run([ncs, "sweep", scenario, "--seeds", "7", "--set", "attack.scale=0.5,1",
                    "--out", camp, "-q", "-j", "2"], check=True, capture_output=True)
    subprocess.run([sys.executable, script, camp, "--ncs", ncs], check=True, capture_output=True)
    table = pyarrow.parquet.read_table(os.path.join(camp, "runs.parquet")).to_pydict()
    with open(os.path.join(camp, "runs.jsonl"), encoding="utf-8") as f:
        rows = [json.loads(line) for line in f]
    if len(table["run"]) != len(rows) or len(rows) != 14:
        sys.exit(f"FAIL: {len(table['run'])} parquet rows, {len(rows)} rows in runs.jsonl")
    for i, row in enumerate(rows):
        scale = "0.5" if row["cell"] == 0 else "1"
        if table["attack.scale"][i] != scale or table["seed"][i] != row["seed"]:
            sys.exit(f"FAIL: row {i}: cell keys or seed differ")
        if table["cost"][i] != row["cost"]:
            sys.exit(f"FAIL: row {i}: cost {table['cost'][i]} != {row['cost']}")
        for d in row["detectors"]:
            for field in ("detected", "delay_s", "alarms", "pre_attack_monitored"):
                got = table[f"{d['name']}.{field}"][i]
                if got != d[field]:
                    sys.exit(f"FAIL: row {i} {d['name']}.{field}: {got} != {d[field]}")
    print(f"ok: {len(rows)} runs in runs.parquet, equal to runs.jsonl")


if __name__ == "__main__":
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    main(*sys.argv[1:])
