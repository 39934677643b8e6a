#!/usr/bin/env bash
# `ncs sweep --slurm` on a real single-node Slurm cluster (slurm_cluster.sh) equals the
# same campaign run locally: runs.jsonl and cells.csv byte for byte, cells.json's cells
# value for value. usage: slurm_sweep_check.sh NCS WORKDIR SCENARIO
set -euo pipefail
ncs=$1 work=$2 scenario=$3
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
rm -rf "$work"
mkdir -p "$work"
# The campaign: 2 attack sizes x 6 seeds, in 3 array tasks.
args=(sweep "$scenario" --seeds 6 --set attack.scale=0.5,1 --quiet)
exec "$here/slurm_cluster.sh" "$work/cluster" -- bash -c '
  set -euo pipefail
  ncs=$1 work=$2; shift 2
  "$ncs" "$@" --out "$work/local" --jobs 2
  "$ncs" "$@" --out "$work/slurm" --slurm --slurm-tasks 3
  ls "$work/slurm/shards"
  cmp "$work/local/runs.jsonl" "$work/slurm/runs.jsonl"
  cmp "$work/local/cells.csv" "$work/slurm/cells.csv"
  /usr/bin/python3 - "$work" <<PY
import json, sys
w = sys.argv[1]
a = json.load(open(w + "/local/cells.json"))["cells"]
b = json.load(open(w + "/slurm/cells.json"))["cells"]
assert len(a) == 2 and a == b, "cells differ"
assert all(c["runs"] == 6 for c in b)
print("PASS: the Slurm campaign equals the local one,", len(b), "cells of", b[0]["runs"], "runs")
PY
' check "$ncs" "$work" "${args[@]}"
