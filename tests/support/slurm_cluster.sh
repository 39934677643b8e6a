#!/usr/bin/env bash
# Start a throw-away single-node Slurm cluster (munged + slurmctld + slurmd),
# run COMMAND against it, tear it down and exit with COMMAND's exit code.
#
#   slurm_cluster.sh WORKDIR -- COMMAND [ARGS...]
#
# Everything (key, sockets, state, spool, logs, slurm.conf) lives under
# WORKDIR/{state,spool,run,log} (wiped at start, kept after), except munge's key and
# socket, which live in a directory of their own under /tmp, removed at the end.
# The cluster runs in private net+mount+pid namespaces: no traffic can leave
# loopback, fixed ports cannot clash with anything else, and every daemon or
# job process left over dies with the namespace.
# Exit 77 (ctest SKIP_RETURN_CODE) if Slurm/munge/unshare are unavailable.
# SLURM_CLUSTER_TIMEOUT (seconds, default 60) bounds each startup wait.
set -euo pipefail
export PATH="$PATH:/usr/sbin:/sbin"

skip() { echo "slurm_cluster.sh: SKIP: $*" >&2; exit 77; }
die()  { echo "slurm_cluster.sh: ERROR: $*" >&2; exit 1; }

[[ $# -ge 3 && $2 == -- ]] || die "usage: $0 WORKDIR -- COMMAND [ARGS...]"

if [[ -z ${_SLURM_CLUSTER_INNER:-} ]]; then
    for b in munged munge unmunge slurmctld slurmd sbatch scontrol sinfo unshare ip; do
        command -v "$b" >/dev/null || skip "'$b' not found (apt-get install slurm-wlm munge)"
    done
    unshare --net --mount --pid --fork --mount-proc true 2>/dev/null ||
        skip "cannot create private network/pid namespace (needs root/CAP_SYS_ADMIN)"
    # --kill-child: when unshare dies the namespace's init (and so every process
    # in the namespace) gets SIGKILL. unshare itself ignores SIGTERM/SIGINT, so
    # we stay around to turn those into SIGKILL.
    _SLURM_CLUSTER_INNER=1 unshare --net --mount --pid --kill-child --mount-proc \
        bash "$0" "$@" &
    ns=$!
    trap 'kill -KILL "$ns"; wait "$ns" || :; exit 143' TERM INT HUP
    rc=0; wait "$ns" || rc=$?
    exit "$rc"
fi

# ---- inside the namespaces (we are PID 1 here) ----
T0=${EPOCHREALTIME/./}
ip link set lo up
# Slurm resolves with AF_INET+AI_ADDRCONFIG, which glibc rejects when 127.0.0.1
# is the only IPv4 address; a second loopback address satisfies it.
ip addr add 127.0.0.2/8 dev lo
mkdir -p "$1"
W=$(cd "$1" && pwd)
shift 2
rm -rf "$W"/{munge,state,spool,run,log}
mkdir -p "$W"/{state,spool,run,log}
# munged insists every directory above its socket is o+x, which a WORKDIR under a 0700
# mktemp directory is not: its key and socket live in their own directory under /tmp.
MUNGE_DIR=$(mktemp -d /tmp/ncs-munge.XXXXXX)
chmod 711 "$MUNGE_DIR"
TIMEOUT=${SLURM_CLUSTER_TIMEOUT:-60}
SOCK=$MUNGE_DIR/munge.socket
export SLURM_CONF=$W/slurm.conf
PIDS=()

dump_logs() {
    for f in "$W"/log/*; do
        echo "===== $f (last 40 lines) =====" >&2
        tail -n 40 "$f" >&2 || true
    done
}
cleanup() {
    local rc=$? p i
    for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
    for p in "${PIDS[@]}"; do      # give each daemon 10 s, then SIGKILL
        for ((i = 0; i < 100; i++)); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$p" 2>/dev/null || true
        wait "$p" 2>/dev/null || true
    done
    rm -rf "$MUNGE_DIR"
    [[ $rc -eq 0 ]] || dump_logs
    exit "$rc"
}
trap cleanup EXIT

# wait_for DESCRIPTION CMD...: poll CMD until it succeeds; fail if a daemon
# died or TIMEOUT passed.
wait_for() {
    local what=$1 p; shift
    local end=$((SECONDS + TIMEOUT))
    until "$@" >/dev/null 2>&1; do
        for p in "${PIDS[@]}"; do
            kill -0 "$p" 2>/dev/null || die "daemon pid $p exited while waiting for $what"
        done
        ((SECONDS < end)) || die "timed out after ${TIMEOUT}s waiting for $what"
        sleep 0.1
    done
}

# munge: own key, socket, pid/seed/log files (munged's defaults are in /run, /etc, /var).
head -c 1024 /dev/urandom >"$MUNGE_DIR/munge.key"
chmod 400 "$MUNGE_DIR/munge.key"
munged --foreground --socket="$SOCK" --key-file="$MUNGE_DIR/munge.key" \
    --pid-file="$MUNGE_DIR/munged.pid" --seed-file="$MUNGE_DIR/munged.seed" \
    --log-file="$W/log/munged.log" 2>>"$W/log/munged.log" &
PIDS=($!)
wait_for "munged" bash -c "munge -n -S '$SOCK' | unmunge -S '$SOCK'"

# AuthInfo=socket= is how both auth/munge and cred/munge (daemons and clients) find munged.
cat >"$SLURM_CONF" <<EOF
ClusterName=testcluster
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=6817
SlurmdPort=6818
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCK
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/run/slurmctld.pid
SlurmdPidFile=$W/run/slurmd.pid
SlurmctldLogFile=$W/log/slurmctld.log
SlurmdLogFile=$W/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
ReturnToService=2
MailProg=/bin/true
NodeName=node1 NodeHostname=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=256 State=UNKNOWN
PartitionName=debug Nodes=node1 Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -D -c -f "$SLURM_CONF" >>"$W/log/slurmctld.out" 2>&1 &
PIDS=("$!" "${PIDS[@]}")   # stop in reverse start order
wait_for "slurmctld (scontrol ping)" bash -c 'scontrol ping | grep -q UP'
slurmd -D -N node1 -f "$SLURM_CONF" >>"$W/log/slurmd.out" 2>&1 &
PIDS=("$!" "${PIDS[@]}")
wait_for "node1 to become idle" bash -c '[[ $(sinfo -h -n node1 -o %t) == idle ]]'
echo "slurm_cluster.sh: cluster up after $(((${EPOCHREALTIME/./} - T0) / 1000)) ms (SLURM_CONF=$SLURM_CONF)" >&2

set +e
"$@"
rc=$?
set -e
[[ $rc -eq 0 ]] || echo "slurm_cluster.sh: command exited with $rc" >&2
exit "$rc"
