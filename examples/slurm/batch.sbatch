#!/bin/bash
# A futurist batch as a Slurm job array: each array task runs its shard of the
# job file (`--shard auto` reads SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and
# SLURM_ARRAY_TASK_COUNT), over storage every node shares. No coordinator:
# a task that fails or is preempted is simply run again (`--resume` skips what
# is done), and any number of tasks may be given (`--array=0-63`).
#
#   sbatch --array=0-15 examples/slurm/batch.sbatch jobs.toml
#   # afterwards (or chained: sbatch --dependency=afterany:JOBID ...):
#   futurist batch jobs.toml --collect
#
# Run it from the folder that holds the job file (the shared storage). With
# the container image instead of an installed binary:
#   FUTURIST="apptainer exec docker://futurist futurist" sbatch ...
#
#SBATCH --job-name=futurist-batch
#SBATCH --array=0-15
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=04:00:00
#SBATCH --output=futurist-%A_%a.out

set -euo pipefail
jobs_file=${1:?usage: sbatch --array=0-N examples/slurm/batch.sbatch JOBS.toml}
# Word splitting is wanted: FUTURIST may be a command with arguments.
# shellcheck disable=SC2086
exec ${FUTURIST:-futurist} batch "$jobs_file" --resume --shard auto
