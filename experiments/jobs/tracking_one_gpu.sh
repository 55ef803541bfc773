#!/usr/bin/env bash
# The four tracking_<gait> runs side by side on one GPU as one time-limited job (#8's tracked labels).
# Each resumes its latest run under RUNS_DIR or starts one (experiments.train --continue) and stops
# with a checkpoint before LIMIT seconds; a run that has ended says so and trains nothing. Repeat the
# same command until all four have finished, then record their seeds (see README.md).
#
#   experiments/jobs/tracking_one_gpu.sh [LIMIT_S=540] [RUNS_DIR=runs]      logs: RUNS_DIR/logs/
#   (PYTHON=python3 and MEM_FRACTION=0.24 by default; TRAIN_ARGS are added to each train command,
#   e.g. TRAIN_ARGS="--num-envs 8 --iterations 1" for a CPU smoke run)
set -u
limit=${1:-540}
runs=${2:-runs}
python=${PYTHON:-python3}
# Four processes share the card: none preallocates, each may take a quarter of its memory.
export XLA_PYTHON_CLIENT_PREALLOCATE=false XLA_PYTHON_CLIENT_MEM_FRACTION=${MEM_FRACTION:-0.24}
mkdir -p "$runs/logs"
gaits=(trot pace canter pronk)
pids=()
for gait in "${gaits[@]}"; do
  # The time limit is checked between iterations; the kill 60 s later only guards against a hang.
  timeout -s TERM $((limit + 60)) "$python" -m experiments.train "tracking_$gait" --runs-dir "$runs" \
    --continue --time-limit "$limit" ${TRAIN_ARGS:-} >>"$runs/logs/tracking_$gait.log" 2>&1 &
  pids+=($!)
done
status=0
for i in "${!gaits[@]}"; do
  wait "${pids[$i]}" || { rc=$?; status=1; echo "tracking_${gaits[$i]}: exit status $rc (see its log)"; }
done
for gait in "${gaits[@]}"; do
  echo "tracking_$gait: $(grep -E '^it |has finished|time limit' "$runs/logs/tracking_$gait.log" | tail -n 1 | cut -c1-120)"
done
exit $status
