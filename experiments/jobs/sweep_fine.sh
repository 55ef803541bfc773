#!/usr/bin/env bash
# The fine grid (experiments.evaluate --protocols fine, about 334 s on one H100) for the best variant of
# NAME's latest sweep under RUNS_DIR, on the warm machine that trained and grid9-evaluated it: the variant
# with the lowest Grid-9^3 (`experiments.runs best`), or VARIANT when given (a name in the sweep's folder).
# A machine stays warm about 30 s between calls, too short to read a summary and choose, so the choice is
# made here. The evaluation runs at most LIMIT_S; its finished chunks stay in the variant's
# evaluation/chunks/, so the same command on the same machine continues where it stopped. What comes
# back is one file, OUT/fine_VARIANT.tgz: the variant's evaluation/ without the chunks (results.json
# merged with what it held, table.md, radar.png, marginals.png); untar it over the variant's directory
# of `experiments.runs unpack-sweep` (tar xzf OUT/fine_VARIANT.tgz -C DEST/VARIANT).
#
#   experiments/jobs/sweep_fine.sh LIMIT_S RUNS_DIR NAME [VARIANT]   (OUT=RUNS_DIR/packed, PYTHON=python3)
set -u
limit=${1:?usage: sweep_fine.sh LIMIT_S RUNS_DIR NAME [VARIANT]}
runs=${2:?usage: sweep_fine.sh LIMIT_S RUNS_DIR NAME [VARIANT]}
name=${3:?usage: sweep_fine.sh LIMIT_S RUNS_DIR NAME [VARIANT]}
out=${OUT:-$runs/packed}
python=${PYTHON:-python3}
export PYTHONUNBUFFERED=1
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
sweep=$(ls -d "$runs/sweeps/$name"/*/ 2>/dev/null | sort | tail -n 1)
if [ -z "$sweep" ]; then
  echo "sweep_fine.sh: no sweep of $name under $runs/sweeps/$name" >&2
  exit 1
fi
sweep=${sweep%/}
if [ -n "${4:-}" ]; then
  run="$sweep/$4"
  [ -f "$run/config.json" ] || { echo "sweep_fine.sh: $run: no such variant (no config.json)" >&2; exit 1; }
else
  run=$("$python" -m experiments.runs best "$sweep") || exit 1
fi
label=$(basename "$run")
echo "sweep_fine.sh: fine grid for $label (of $sweep), at most $limit s"
mkdir -p "$out"
timeout -s TERM -k 20 "$limit" "$python" -m experiments.evaluate "$run" --protocols fine --out "$run/evaluation"
status=$?
if [ "$status" -eq 124 ] || [ "$status" -eq 137 ]; then
  echo "sweep_fine.sh: stopped at $limit s; its chunks stay in $run/evaluation/chunks: the same command" \
    "on this machine continues"
fi
tar czf "$out/fine_$label.tgz" -C "$run" --exclude='evaluation/chunks' evaluation
echo "sweep_fine.sh: evaluation exited $status; packed $out/fine_$label.tgz ($(stat -c %s "$out/fine_$label.tgz") bytes)"
exit "$status"
