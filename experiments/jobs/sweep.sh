#!/usr/bin/env bash
# One time-limited GPU call's worth of a sweep (experiments.sweep): continue the latest sweep of NAME
# asked with the same options under RUNS_DIR (or start one) within LIMIT_S seconds, then pack every
# variant as OUT/<variant>.tgz (its run directory without Orbax checkpoints and TensorBoard files, plus
# the sweep's summary), and the log as OUT/sweep_NAME.log. Packs found in STATE_DIR are unpacked first,
# so a fresh machine continues the sweep from the portable states of the last call.
#
#   experiments/jobs/sweep.sh LIMIT_S RUNS_DIR NAME [experiments.sweep options: --vary ... --num-envs ...]
#   (OUT=RUNS_DIR/packed, STATE_DIR unset, PYTHON=python3)
set -u
limit=${1:?usage: sweep.sh LIMIT_S RUNS_DIR NAME [sweep options]}
runs=${2:?usage: sweep.sh LIMIT_S RUNS_DIR NAME [sweep options]}
name=${3:?usage: sweep.sh LIMIT_S RUNS_DIR NAME [sweep options]}
shift 3
out=${OUT:-$runs/packed}
python=${PYTHON:-python3}
export PYTHONUNBUFFERED=1
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
mkdir -p "$runs" "$out"
for pack in "${STATE_DIR:-/nonexistent}"/*.tgz; do
  [ -f "$pack" ] && tar xzf "$pack" -C "$runs" && echo "restored $pack"
done
log="$out/sweep_$name.log"
"$python" -m experiments.sweep "$name" --runs-dir "$runs" --continue --time-limit "$limit" "$@" >"$log" 2>&1
echo "experiments.sweep exited $?" >>"$log"
grep -v ' it ' "$log" | tail -n 40
grep ' it ' "$log" | awk 'NR % 250 == 0' | tail -n 20
grep ' it ' "$log" | tail -n 8
sweep=$(ls -d "$runs/sweeps/$name"/*/ 2>/dev/null | sort | tail -n 1)
[ -n "$sweep" ] || exit 1
sweep=${sweep%/}
rel=${sweep#"$runs"/}
for run in "$sweep"/*/; do
  label=$(basename "$run")
  tar czf "$out/$label.tgz" -C "$runs" --exclude='*/checkpoints' --exclude='*/tb' \
    "$rel/$label" "$rel/sweep.json" "$rel/sweep.md"
done
ls -la "$out"
