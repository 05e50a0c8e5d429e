#!/usr/bin/env bash
# Render a manifest with a Slurm job array: every array task runs one shard.
#
#   sbatch --array=0-15 deploy/slurm/illume-batch.sbatch jobs.jsonl renders/
#
# Task i of an array of N runs `illume batch` on the jobs k with k mod N = i;
# illume reads SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (or the array's
# MIN/MAX/STEP) itself, so the array size is set in one place: --array.
# Use a range (0-15, or 1-32:2), not a list of unrelated ids.
#
# The manifest's folder and the output folder must be on a file system every
# node sees. Outputs are written atomically and existing ones are skipped, so
# a failed or pre-empted task can simply be resubmitted (sbatch --array=3 …),
# or the whole array run again: the result is the images of one run.
# Each task appends a line per job to renders/report.jsonl.
#
#SBATCH --job-name=illume-batch
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
# Slurm's own log of each task, beside the job's working directory.
#SBATCH --output=illume-batch-%A_%a.log

set -euo pipefail

manifest=${1:?usage: sbatch --array=0-(N-1) illume-batch.sbatch MANIFEST.jsonl [OUT_DIR]}
out=${2:-$(dirname "$manifest")}

# The illume binary: $ILLUME if set (sbatch passes the submitting shell's
# environment on), else the one on PATH.
illume=${ILLUME:-illume}

# Let illume use the CPUs Slurm gave this task, no more.
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}

# Exit status: 0 all jobs ok or skipped, 1 some failed (see report.jsonl),
# 2 the manifest is malformed. Slurm records it as the task's exit code.
exec "$illume" batch "$manifest" --out "$out"
