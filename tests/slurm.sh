#!/usr/bin/env bash
# A Monte Carlo campaign on a real cluster engine: starts a single-node Slurm on localhost
# (slurmctld and slurmd from Debian's slurm-wlm, no munge: AuthType=auth/none), state and logs
# in a temporary folder, submits a small `gen montecarlo` campaign as a job array with
# gen/slurm/montecarlo.sbatch, merges the shards in a dependent job, and checks that the merged
# campaign is byte-identical to the same campaign flown on this machine. Needs root (slurmd
# starts the jobs) and the release programs (tests/run.sh builds them).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
gen=$root/target/release/gen
vehicle=$root/examples/launcher/kestrel2.toml
wind=$root/examples/wind/design-wind.toml
runs=4
shards=2

fail() { echo "slurm.sh: $*" >&2; exit 1; }
[ "$(id -u)" = 0 ] || fail "needs root: slurmd runs the jobs as their user and this test submits as root"
command -v slurmctld >/dev/null && command -v slurmd >/dev/null || fail "needs Debian's slurm-wlm (tests/run.sh installs it)"
[ -x "$gen" ] || fail "$gen is missing: cargo build --release --bins"

dir=$(mktemp -d /tmp/gen-slurm.XXXXXX)
export SLURM_CONF=$dir/slurm.conf
stop() {
  scontrol shutdown >/dev/null 2>&1 || true
  for daemon in slurmctld slurmd; do
    pid=$(cat "$dir/$daemon.pid" 2>/dev/null || true)
    for _ in $(seq 50); do [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    [ -n "$pid" ] && kill -9 "$pid" 2>/dev/null || true
  done
  rm -rf "$dir"
}
trap stop EXIT

# Two free ports of this run (a second run beside it picks others).
port() { for p in $(shuf -i 20000-60000 -n 50); do ss -ltn "sport = :$p" | grep -q ":$p" || { echo "$p"; return; }; done; }
ctld_port=$(port)
slurmd_port=$(port)
node=$(hostname -s)
mkdir -p "$dir/state" "$dir/spool" "$dir/out"
cat >"$SLURM_CONF" <<CONF
ClusterName=gen-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/none
CredType=cred/none
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -f "$SLURM_CONF" || fail "slurmctld did not start: $(tail -3 "$dir/slurmctld.log" 2>/dev/null)"
slurmd -f "$SLURM_CONF" -N "$node" || fail "slurmd did not start: $(tail -3 "$dir/slurmd.log" 2>/dev/null)"
for _ in $(seq 60); do
  [ "$(sinfo -h -o %T 2>/dev/null)" = idle ] && break
  sleep 0.5
done
[ "$(sinfo -h -o %T)" = idle ] || fail "the node is not idle after 30 s: $(sinfo -h 2>&1) $(tail -3 "$dir/slurmd.log")"
echo "ok: single-node Slurm $(sinfo -V | awk '{print $2}') on localhost ($(nproc) CPUs)"

# The tables: the cross-build's design when it is there, else a design of our own.
tables=$root/target/cross/design/tables.bin
if [ ! -f "$tables" ]; then
  "$gen" design "$vehicle" -o "$dir/design" --allow-violations --draws 0 >"$dir/design.log"
  tables=$dir/design/tables.bin
fi

export GEN=$gen
array=$(sbatch --parsable --array=1-$shards --output="$dir/out/%A_%a.out" gen/slurm/montecarlo.sbatch \
  "$vehicle" "$tables" "$runs" "$dir/mc" --wind "$wind")
merge=$(sbatch --parsable --dependency=afterok:"$array" --kill-on-invalid-dep=yes --output="$dir/out/merge.out" \
  --wrap "$gen montecarlo-merge $dir/mc/shard-* -o $dir/mc/campaign")
for _ in $(seq 600); do
  [ -z "$(squeue -h -j "$array,$merge" 2>/dev/null)" ] && break
  sleep 0.5
done
[ -z "$(squeue -h -j "$array,$merge" 2>/dev/null)" ] || fail "the campaign did not finish in 300 s: $(squeue 2>&1)"
[ -f "$dir/mc/campaign/results.csv" ] ||
  fail "no merged campaign: $(cat "$dir"/out/*.out 2>/dev/null | tail -5) $(tail -3 "$dir/slurmctld.log")"
echo "ok: a $runs-run campaign as a $shards-task job array (job $array) and its merge (job $merge)"

"$gen" montecarlo "$vehicle" --tables "$tables" --runs "$runs" --wind "$wind" -o "$dir/local" --allow-failures >/dev/null
for f in campaign.json results.csv results.parquet envelopes.csv summary.json; do
  cmp -s "$dir/local/$f" "$dir/mc/campaign/$f" || fail "$f: the cluster's merged campaign differs from the local run"
done
echo "ok: the merged campaign is byte-identical to the local run (campaign.json, results.csv, results.parquet, envelopes.csv, summary.json)"
