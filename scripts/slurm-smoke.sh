#!/usr/bin/env bash
# Slurm smoke test of the README's array recipe on a real (single-node) Slurm cluster started on
# this machine: installs Debian's slurm-wlm and munge, starts munged, slurmctld and slurmd,
# submits a 3-task array job with a 1-minute time limit (so that Slurm stops the tasks still
# running with SIGTERM at their limit), submits the same array again (running into the same --out
# resumes each stopped shard), merges the shards and checks runs.csv and runs.parquet are the bytes
# of a local, unsharded run.
#
# Usage: scripts/slurm-smoke.sh [QUADCTL]   (default target/release/quadctl; run as root)
# Environment: SMOKE_RUNS (default: calibrated on this machine so that each task, started 55 s
# into its allocation, is still running well past its 1-minute limit and Slurm's 30-s granularity
# in enforcing it; a fixed count made the test depend on the machine's speed), SMOKE_DIR (default
# /tmp/quadctl-slurm-smoke).
#
# Time: the first submission's tasks wait 55 s before they start (SMOKE_DELAY, exported to that
# submission only), so that a task needs less work to be still running when Slurm stops it; the
# local reference run uses the cores meanwhile. The whole check takes about 2 minutes here.
#
# Exit codes: 0 passed; 1 failed (outputs differ, a job failed, no task hit its time limit);
# 77 Slurm cannot run here (packages cannot be installed, or a daemon does not start in this
# sandbox) — the message says which.
set -euo pipefail

QUADCTL=$(readlink -f "${1:-target/release/quadctl}")
RUNS=${SMOKE_RUNS:-}
DIR=${SMOKE_DIR:-/tmp/quadctl-slurm-smoke}
SKIP=77
unset SMOKE_DELAY # set for the first submission only (below)

say() { printf 'slurm-smoke: %s\n' "$*" >&2; }
cannot() { say "Slurm cannot run in this environment: $*"; exit "$SKIP"; }
fail() { say "FAILED: $*"; exit 1; }

[ -x "$QUADCTL" ] || fail "no quadctl at $QUADCTL (cargo build --release first)"
[ "$(id -u)" = 0 ] || cannot "needs root (to install packages and start the daemons)"

# 1. Packages.
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends slurm-wlm munge \
        >/dev/null 2>&1 || {
        apt-get update >/dev/null 2>&1 || true
        DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends slurm-wlm munge \
            >/dev/null 2>&1 || cannot "apt-get install slurm-wlm munge failed"
    }
fi

rm -rf "$DIR"
mkdir -p "$DIR"/{etc,spool/ctld,spool/d,log,run}
HOST=$(hostname -s)
CPUS=$(nproc)
PIDS=()
cleanup() {
    for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
}
trap cleanup EXIT

# 2. munge: a fresh key, the daemon on its own socket.
mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
[ -s /etc/munge/munge.key ] || dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 2>/dev/null
chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge 2>/dev/null || true
chmod 0700 /etc/munge && chmod 0400 /etc/munge/munge.key
if ! munge -n >/dev/null 2>&1; then
    if id munge >/dev/null 2>&1; then
        su -s /bin/sh munge -c "munged" || munged --force || cannot "munged does not start"
    else
        munged --force || cannot "munged does not start"
    fi
    for _ in $(seq 50); do munge -n >/dev/null 2>&1 && break; sleep 0.1; done
fi
munge -n | unmunge >/dev/null 2>&1 || cannot "munge does not authenticate"

# 3. A single-node cluster: this machine, every core (3 CPUs declared at least, so that the three
# array tasks run at once even on a 2-core machine).
NCPU=$(( CPUS < 3 ? 3 : CPUS ))
CONF="$DIR/etc/slurm.conf"
cat >"$CONF" <<EOF
ClusterName=smoke
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$DIR/spool/ctld
SlurmdSpoolDir=$DIR/spool/d
SlurmctldPidFile=$DIR/run/slurmctld.pid
SlurmdPidFile=$DIR/run/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
MpiDefault=none
ReturnToService=2
KillWait=30
MinJobAge=600
InactiveLimit=0
NodeName=$HOST CPUs=$NCPU State=UNKNOWN
PartitionName=smoke Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$CONF"
slurmctld -D -f "$CONF" >"$DIR/log/slurmctld.out" 2>&1 &
PIDS+=($!)
slurmd -D -f "$CONF" >"$DIR/log/slurmd.out" 2>&1 &
PIDS+=($!)
up=
for _ in $(seq 60); do
    if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then up=1; break; fi
    sleep 1
done
[ -n "$up" ] || {
    tail -n 20 "$DIR/log/slurmctld.out" "$DIR/log/slurmd.out" "$DIR/log/"*.log >&2 2>/dev/null || true
    cannot "slurmctld/slurmd did not bring the node up within 60 s (logs above)"
}
say "cluster up: $(sinfo -h -o '%N %c CPUs %T')"

# 4. The README's array recipe; run into the same --out again and it resumes. Unless SMOKE_RUNS
# is set, the campaign is sized from this machine's single-thread speed. The tasks wait DELAY =
# 55 s into their 60-s limit before they start; the local reference run (the same campaign,
# unsharded, on every core) flies in that wait, sized to end just before it (W = 0.95 × cores ×
# DELAY core-seconds), so the tasks then have the cores to themselves: each of the 3, on
# min(1, cores/3) of a core, needs W/3 of them and would end ~2 × DELAY = 110 s into its
# allocation. Slurm enforces the limit up to ~30 s late (tasks were seen stopped at 87 s; sized
# to end at ~85 s, a task could finish just as its SIGTERM came, and no shard was interrupted: a
# CI failure, 2026-12-22); one that gets its SIGTERM at 60 s has started its campaign 5 s
# before, which installs its signal handler before it writes anything. An integrated run of
# robustness-paper averages ~14,000 of its 20,000 nominal steps (a third is rejected before
# t = 0, some end early): measured 303e6 steps over 21,600 runs. (It sized each task to ~117 s
# with the reference sharing the cores throughout, and took 174 s here; this takes ~120 s.)
DELAY=55
if [ -z "$RUNS" ]; then
    rate=$("$QUADCTL" campaign robustness-paper --runs 128 --threads 1 --out "$DIR/calibrate" 2>&1 |
        grep -o '[0-9.e+]* drone-steps/s' | awk '{print $1}')
    [ -n "$rate" ] || fail "could not measure the campaign speed"
    # A multiple of 96 runs.
    RUNS=$(awk -v r="$rate" -v c="$CPUS" -v d="$DELAY" 'BEGIN {
        n = 0.95 * c * d * r / 14000; n = int(n / 96 + 1) * 96; print n }')
    say "calibrated: $rate drone-steps/s on one thread -> $RUNS runs"
fi
JOB="$DIR/array.sbatch"
cat >"$JOB" <<EOF
#!/bin/bash
#SBATCH --array=1-3
#SBATCH --cpus-per-task=1
#SBATCH --output=$DIR/task-%a-%j.out
#SBATCH --open-mode=append
cd "$DIR"
# The first submission starts its campaigns late (see above); the resubmission at once.
[ -z "\${SMOKE_DELAY:-}" ] || sleep "\$SMOKE_DELAY"
exec "$QUADCTL" campaign robustness-paper --runs $RUNS --threads 1 \\
    --shard \${SLURM_ARRAY_TASK_ID}/\${SLURM_ARRAY_TASK_COUNT} --out shard-\${SLURM_ARRAY_TASK_ID}
EOF

wait_job() { # waits until no task of job $1 is pending or running (at most 20 min)
    local deadline=$((SECONDS + 1200))
    while squeue -h -j "$1" 2>/dev/null | grep -q .; do
        [ "$SECONDS" -lt "$deadline" ] || { scancel "$1" 2>/dev/null || true; fail "job $1 still queued or running after 20 min: $(states "$1")"; }
        sleep 2
    done
}
states() { scontrol -o show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | sort | uniq -c | tr '\n' ' '; }

J1=$(sbatch --parsable --time=1 --export="ALL,SMOKE_DELAY=$DELAY" "$JOB") || fail "sbatch failed"
say "submitted array $J1 (3 tasks, time limit 1 min, each starting its campaign after $DELAY s, $RUNS runs)"
# The reference: the same campaign, unsharded, on this machine (in the meantime).
"$QUADCTL" campaign robustness-paper --runs "$RUNS" --out "$DIR/local" >"$DIR/local.log" 2>&1 &
LOCAL=$!; PIDS+=("$LOCAL")
wait_job "$J1"
say "first submission: $(states "$J1")"
scontrol -o show job "$J1" | grep -q 'JobState=TIMEOUT' ||
    fail "no task hit its time limit (raise SMOKE_RUNS): $(states "$J1")"
stopped=0
for k in 1 2 3; do
    if grep -q '"interrupted": true' "$DIR/shard-$k/summary.json" 2>/dev/null; then
        stopped=$((stopped + 1))
    fi
done
[ "$stopped" -ge 1 ] || fail "no shard was stopped gracefully by its SIGTERM (no interrupted summary.json)"
say "$stopped shard(s) stopped by SIGTERM at the time limit, outputs written; submitting again to resume"

J2=$(sbatch --parsable --time=30 "$JOB") || fail "sbatch failed"
wait_job "$J2"
say "second submission: $(states "$J2")"
scontrol -o show job "$J2" | grep -o 'JobState=[A-Z_]*' | grep -vq COMPLETED &&
    fail "a resumed task did not complete: $(states "$J2"); see $DIR/task-*.out"

# 5. Merge, and compare with the local unsharded run.
"$QUADCTL" campaign merge "$DIR"/shard-1 "$DIR"/shard-2 "$DIR"/shard-3 --out "$DIR/merged" >&2
wait "$LOCAL" || { cat "$DIR/local.log" >&2; fail "the local reference run failed"; }
tail -n 1 "$DIR/local.log" >&2
for f in runs.csv runs.parquet; do
    cmp "$DIR/merged/$f" "$DIR/local/$f" || fail "$f of the Slurm run differs from the local run"
done
say "PASSED: merged Slurm shards (one or more stopped at the time limit, then resumed) are byte-identical to the local run ($RUNS runs)"
