#!/bin/sh
# kskel-array.sh - one Slurm array task of a kskel job list: runs line
# $SLURM_ARRAY_TASK_ID (1-based) of the job file given as $1.
#
#   n=$(wc -l < stage1.jobs)
#   sbatch --wait --array=1-$n experiments/kskel-array.sh stage1.jobs
#
# The job list's commands use paths relative to the submission directory,
# which Slurm makes the task's working directory; all hosts must share it.
#SBATCH --job-name=kskel-grid
#SBATCH --cpus-per-task=2
#SBATCH --output=kskel-%A_%a.log
set -eu
: "${SLURM_ARRAY_TASK_ID:?run this through sbatch --array}"
line=$(sed -n "${SLURM_ARRAY_TASK_ID}p" "$1")
[ -n "$line" ] || { echo "kskel-array: $1 has no line $SLURM_ARRAY_TASK_ID" >&2; exit 1; }
exec sh -ec "$line"
