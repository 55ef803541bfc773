#!/usr/bin/env bash
# Several named experiments trained at once on one GPU, one process each (for runs that cannot share
# one program: they differ in more than their tables), each resuming its latest run under RUNS_DIR or
# starting one, within LIMIT_S seconds. The processes split the GPU's memory (XLA_PYTHON_CLIENT_MEM_FRACTION
# = 0.9 / count) and their XLA compiles overlap. Each run is packed as OUT/<name>.tgz after its process
# ends (config, metrics, sessions, policy export and portable.npz, no Orbax checkpoints); packs found in
# STATE_DIR are unpacked first, so a fresh machine continues where the last call stopped.
#
#   experiments/jobs/concurrent.sh LIMIT_S RUNS_DIR NAME [NAME ...]
#   (OUT=RUNS_DIR/packed, STATE_DIR unset, PYTHON=python3; TRAIN_ARGS are added to every train command)
set -u
limit=${1:?usage: concurrent.sh LIMIT_S RUNS_DIR NAME [NAME ...]}
runs=${2:?usage: concurrent.sh LIMIT_S RUNS_DIR NAME [NAME ...]}
shift 2
[ $# -gt 0 ] || { echo "concurrent.sh: no experiment NAME given" >&2; exit 2; }
out=${OUT:-$runs/packed}
python=${PYTHON:-python3}
export PYTHONUNBUFFERED=1
export XLA_PYTHON_CLIENT_MEM_FRACTION=${XLA_PYTHON_CLIENT_MEM_FRACTION:-$(awk -v n=$# 'BEGIN { printf "%.2f", 0.9 / n }')}
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
mkdir -p "$runs/logs" "$out"
for pack in "${STATE_DIR:-/nonexistent}"/*.tgz; do
  [ -f "$pack" ] || continue
  name=$(basename "$pack" .tgz)
  [ -d "$runs/$name" ] || { tar xzf "$pack" -C "$runs"; echo "restored $name from $pack"; }
done
for name in "$@"; do
  (
    "$python" -m experiments.train "$name" --runs-dir "$runs" --continue --time-limit "$limit" ${TRAIN_ARGS:-} \
      >>"$runs/logs/$name.log" 2>&1
    echo "$name: train exited $?" >>"$runs/logs/$name.log"
    tar czf "$out/$name.tgz" -C "$runs" --exclude='*/checkpoints' --exclude='*/tb' "$name" "logs/$name.log"
  ) &
done
wait
for name in "$@"; do
  echo "== $name"
  grep -v '^it ' "$runs/logs/$name.log" | tail -n 8
  grep '^it ' "$runs/logs/$name.log" | awk 'NR % 200 == 0' | tail -n 12
  grep '^it ' "$runs/logs/$name.log" | tail -n 1
done
