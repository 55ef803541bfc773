#!/usr/bin/env bash
# One time-limited GPU call's worth of a sweep (experiments.sweep): continue the latest sweep of NAME
# asked with the same options under RUNS_DIR (or start one) within LIMIT_S seconds, then pack the whole
# sweep (every variant's run directory without Orbax checkpoints and TensorBoard files: config, metrics,
# policy export and, while the variant is unfinished, portable.npz; plus the sweep's summary) as one
# archive in 15 MiB parts, OUT/sweep_NAME.tgz.part00, part01, ..., and the log as OUT/sweep_NAME.log.
# A device call brings back at most 8 files of 16 MiB, 64 MiB in all. An unfinished variant's pack is
# about 7.4 MB (its portable state, about 6.7 MB, is the SMP actor's and two critics' parameters with
# Adam's two moments), so at most 8 unfinished variants come back whole; a finished one's is about 1 MB
# (evaluation reads its export, and experiments.sweep counts it finished by that), so a sweep sized to
# finish in its call may have several times more variants. Past the limit the script says so. Parts
# found in STATE_DIR are unpacked first, so a machine continues the sweep from what came back (and the
# compile cache, OUT/jax_cache.tgz when it fits 15 MiB, spares a fresh machine the compile); but the
# working tree that travels is 64 MiB with the wheels, the label bank and the clips (about 45 MB), so a
# fresh machine can be handed only two or three unfinished variants' states: size a call of a larger
# sweep to finish, or continue it on the same warm machine (its RUNS_DIR stays between calls).
# Training stops with a checkpoint before LIMIT_S (experiments.sweep --time-limit), but --evaluate runs
# after it unbounded; so experiments.sweep gets LIMIT_S + GRACE_S (default 45 s: the final saves) and is
# then stopped (TERM, its evaluations with it), and the pack is made from what it has written: a device
# call killed before the pack brings nothing back. Size the call's timeout to LIMIT_S + GRACE_S + about
# 30 s (install, pack).
#
# DRY_RUN=1 restores STATE_DIR's parts the same way and asks experiments.sweep --continue --dry-run
# instead: on the CPU before a call, it names the sweep the call would continue, where each variant
# stands, and refuses a saved config this code would refuse, so such a mismatch costs no device time.
#
#   experiments/jobs/sweep.sh LIMIT_S RUNS_DIR NAME [experiments.sweep options: --vary ... --num-envs ...]
#   (OUT=RUNS_DIR/packed, STATE_DIR unset, PYTHON=python3, GRACE_S=45, DRY_RUN unset)
set -u
limit=${1:?usage: sweep.sh LIMIT_S RUNS_DIR NAME [sweep options]}
runs=${2:?usage: sweep.sh LIMIT_S RUNS_DIR NAME [sweep options]}
name=${3:?usage: sweep.sh LIMIT_S RUNS_DIR NAME [sweep options]}
shift 3
out=${OUT:-$runs/packed}
python=${PYTHON:-python3}
export PYTHONUNBUFFERED=1
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
source "$(dirname "$0")/compile_cache.sh"
mkdir -p "$runs"
[ -n "${DRY_RUN:-}" ] || mkdir -p "$out"
parts=("${STATE_DIR:-/nonexistent}/sweep_$name.tgz.part"*)
if [ -f "${parts[0]}" ]; then
  cat "${parts[@]}" | tar xzf - -C "$runs" && echo "restored ${#parts[@]} part(s) of sweep_$name.tgz"
fi
[ -n "${DRY_RUN:-}" ] || restore_compile_cache "${STATE_DIR:-/nonexistent}"
if [ -n "${DRY_RUN:-}" ]; then
  exec "$python" -m experiments.sweep "$name" --runs-dir "$runs" --continue --dry-run "$@"
fi
log="$out/sweep_$name.log"
grace=${GRACE_S:-45}
timeout -s TERM -k 20 "$((limit + grace))" \
  "$python" -m experiments.sweep "$name" --runs-dir "$runs" --continue --time-limit "$limit" "$@" >"$log" 2>&1
status=$?
if [ "$status" -eq 124 ] || [ "$status" -eq 137 ]; then
  echo "sweep.sh: experiments.sweep stopped at LIMIT_S + GRACE_S = $((limit + grace)) s (status $status):" \
    "packing what it wrote; evaluations left undone run on the next --continue" >>"$log"
fi
echo "experiments.sweep exited $status" >>"$log"
grep -v ' it ' "$log" | tail -n 40
grep ' it ' "$log" | awk 'NR % 250 == 0' | tail -n 20
grep ' it ' "$log" | tail -n 8
sweep=$(ls -d "$runs/sweeps/$name"/*/ 2>/dev/null | sort | tail -n 1)
[ -n "$sweep" ] || exit 1
sweep=${sweep%/}
rel=${sweep#"$runs"/}
# Finished variants' portable states stay behind (exact names, so no wildcard after --no-wildcards).
left=$("$python" -m experiments.runs finished-states "$sweep" --relative-to "$runs")
kept_back=$(printf '%s' "$left" | grep -c .)
rm -f "$out/sweep_$name.tgz.part"*
tar czf - -C "$runs" --exclude='*/checkpoints' --exclude='*/tb' --no-wildcards -X <(printf '%s' "$left") "$rel" |
  split -b 15m -d -a 2 - "$out/sweep_$name.tgz.part"
packed=("$out/sweep_$name.tgz.part"*)
pack_compile_cache "$out"  # beside the pack, not in it
count=${#packed[@]}
size=$(stat -c %s "${packed[@]}" | awk '{ total += $1 } END { print total }')
echo "packed $rel: $((size / 1048576)) MiB in $count part(s) of at most 15 MiB;" \
  "($kept_back finished variant(s) packed without their portable state)"
if [ "$size" -gt $((62 * 1048576)) ] || [ "$count" -gt 7 ]; then
  echo "sweep.sh: the pack is over what a device call brings back (8 files, 64 MiB in all, the log one" \
    "of them): parts will be missing; train fewer variants per call (about 7.4 MB each unfinished)"
fi
ls -la "$out"
