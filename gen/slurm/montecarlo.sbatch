#!/usr/bin/env bash
# One shard of a `gen montecarlo` campaign per Slurm array task (docs/montecarlo.md).
#
#   jid=$(sbatch --parsable --array=1-M gen/slurm/montecarlo.sbatch VEHICLE TABLES RUNS OUTDIR [options])
#   sbatch --dependency=afterok:$jid --wrap "gen montecarlo-merge OUTDIR/shard-* -o OUTDIR/campaign"
#
# Task K of M flies the runs i with i mod M = K - 1 into OUTDIR/shard-K, on the task's CPUs; the
# merge gives exactly the table one machine writes. The array must be numbered 1 to M. Options
# after OUTDIR go to `gen montecarlo` (e.g. --wind FILE, --seed S). GEN names the program when it
# is not on PATH. Failing runs do not fail the task: the merged summary lists them.
#SBATCH --job-name=gen-montecarlo
#SBATCH --output=gen-montecarlo-%A_%a.out
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?submit as an array: sbatch --array=1-M}"
: "${SLURM_ARRAY_TASK_COUNT:?submit as an array: sbatch --array=1-M}"
if [ $# -lt 4 ]; then
  echo "usage: sbatch --array=1-M $0 VEHICLE TABLES RUNS OUTDIR [gen montecarlo options]" >&2
  exit 2
fi
vehicle=$1 tables=$2 runs=$3 out=$4
shift 4
k=$SLURM_ARRAY_TASK_ID
m=$SLURM_ARRAY_TASK_COUNT
exec "${GEN:-gen}" montecarlo "$vehicle" --tables "$tables" --runs "$runs" --shard "$k/$m" \
  -o "$out/shard-$k" --threads "${SLURM_CPUS_PER_TASK:-1}" --allow-failures "$@"
