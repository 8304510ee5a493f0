#!/bin/bash
# The paper's 300 000-sphere hopper (cases/hopper_300k.toml) under Slurm: fill by simulation,
# then discharge, on 48 ranks with dynamic planes, images rendered in situ. Resubmitting the same
# script continues from the newest checkpoint in the output directory, so a run longer than the
# queue's limit goes on job after job. docs/cluster.md says what to adapt.
#
#   sbatch cases/slurm/hopper_300k.sbatch                      # from the source directory
#   OUT=/scratch/$USER/h300k sbatch cases/slurm/hopper_300k.sbatch
#
#SBATCH --job-name=hopper_300k
#SBATCH --ntasks=48
#SBATCH --cpus-per-task=1
#SBATCH --time=12:00:00
#SBATCH --output=hopper_300k_%j.log
# Two minutes before the limit Slurm sends SIGUSR1 to this script, which passes it on: every
# rank ends at the same step with a checkpoint (exit 0), and the next job continues from it.
#SBATCH --signal=B:USR1@120
set -euo pipefail

grainflow=${GRAINFLOW:-$PWD/build/insitu/grainflow}
case_file=${CASE:-$PWD/cases/hopper_300k.toml}
out=${OUT:-$PWD/out/hopper_300k}
mkdir -p "$out"

args=(run "$case_file" --output "$out")
# A checkpoint left by an earlier job: continue from the newest readable one in the directory.
if compgen -G "$out/*.h5" >/dev/null; then args+=(--restart "$out"); fi

# Nodes without a display: grainflow starts an Xvfb of its own on each node (Xvfb on PATH), or
# renders with no X server at all when ParaView is an OSMesa or EGL build (docs/insitu.md).
unset PYTHONHOME PYTHONPATH  # ParaView's Python is the system one

srun --kill-on-bad-exit=1 "$grainflow" "${args[@]}" &
run=$!
interrupted=0
trap 'interrupted=1; kill -USR1 "$run"' USR1  # srun forwards SIGUSR1 to every task
status=0
wait "$run" || status=$?
# wait returns as soon as the trap has run; the ranks are still writing their checkpoint.
if ((interrupted)); then
  status=0
  wait "$run" || status=$?
fi
exit "$status"
