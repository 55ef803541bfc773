#!/usr/bin/env bash
# One time-limited machine call's worth of the GPU queue: the four tracking policies (#8) until they have
# finished, then each experiment of $EXPERIMENTS in turn (#7: train, then evaluate), all within BUDGET_S
# seconds. Every step resumes where the last call stopped; after each step its runs are packed as
# OUT/<name>.tgz (config, metrics, sessions, policy export and, until the run has finished, portable.npz:
# no Orbax checkpoints, so a pack stays under 16 MB and continues on another machine; a finished run's
# export is all that its evaluation and commit need, 0.7 MB instead of 7.4). Packs found in STATE_DIR are
# unpacked first, so a fresh machine picks up where a lost one stopped.
#
#   experiments/jobs/gpu_queue.sh BUDGET_S [RUNS_DIR=runs]
#   (OUT=RUNS_DIR/packed, STATE_DIR unset, EXPERIMENTS="apex_baseline" (an entry NAME+NAME, e.g.
#   data_r1+data_r2+ablation_c, trains experiments that differ only in their banks or numeric
#   settings as one program, packed one by one), TRACKING=the four tracking_<gait>,
#   PYTHON=python3; TRAIN_ARGS are added to every train command, e.g. TRAIN_ARGS="--num-envs 8
#   --iterations 2" for a CPU smoke run; PROTOCOLS="grid9 reference" are evaluated after training, and
#   PROTOCOLS="" trains only, keeping no time for an evaluation: evaluate the packs' exports on the CPU)
#
# On the device machine (wheels from ../shared/tools/device-wheels.sh, carried as .whl/, with the label
# bank and the clips in motion_bank/): install the wheels into /tmp/site, export
# PYTHONPATH=/tmp/site:$PWD OMNIMIMIC_COMMIT=<commit> (no .git travels), then run this script with the
# call's $OUT: a device call brings back at most 8 files of 16 MB, so keep to the four tracking packs and
# at most four experiments per call, and carry the packs back as STATE_DIR if the machine was lost.
set -u
t0=$(date +%s)
budget=${1:?usage: gpu_queue.sh BUDGET_S [RUNS_DIR]}
runs=${2:-runs}
out=${OUT:-$runs/packed}
python=${PYTHON:-python3}
export PYTHON=$python PYTHONUNBUFFERED=1 NCCL_NVLS_ENABLE=${NCCL_NVLS_ENABLE:-0}
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}  # a warm machine's resumes skip the compile
jobs=$(dirname "$0")
left() { echo $((budget - ($(date +%s) - t0))); }
log() { echo "[$(date -u +%H:%M:%S) +$(($(date +%s) - t0)) s] $*"; }
source "$jobs/compile_cache.sh"
mkdir -p "$runs/logs" "$out"
restore_compile_cache "${STATE_DIR:-/nonexistent}"
trap 'pack_compile_cache "$out"' EXIT  # whichever step the call stops at
# A run's pack, then its metrics pack where pack() split one off (NAME.metrics.tgz), for the runs this
# call restored (a warm machine's own runs are newer than any pack).
restored=" "
for pack in "${STATE_DIR:-/nonexistent}"/*.tgz; do
  [ -f "$pack" ] || continue
  name=$(basename "$pack" .tgz)
  case "$name" in jax_cache | *.metrics) continue ;; esac  # the compile cache, restored above; below
  [ -d "$runs/$name" ] || { tar xzf "$pack" -C "$runs"; restored="$restored$name "; log "restored $name from $pack"; }
done
for pack in "${STATE_DIR:-/nonexistent}"/*.metrics.tgz; do
  [ -f "$pack" ] || continue
  name=$(basename "$pack" .metrics.tgz)
  case "$restored" in *" $name "*) tar xzf "$pack" -C "$runs" && log "restored $name's metrics from $pack" ;; esac
done
# finished NAME...: exit status 0 when the latest run of every NAME has reached its config's iterations.
finished() { "$python" -m experiments.runs finished "$runs" "$@"; }
# pack LOG NAME...: each run NAME as OUT/NAME.tgz, with RUNS/logs/LOG.log, without the portable state of
# its finished runs (exact names after --no-wildcards; if the question fails, the states are packed). A
# pack over PACK_SPLIT_BYTES (15 MiB: a call brings back files of at most 16 MiB) is split in two, the
# metrics and the log as OUT/NAME.metrics.tgz: a long run's metrics grow past what its portable state
# leaves (amp_baseline's state is 14.8 MB, its 10,000 iterations' metrics about 6 MB compressed).
split_bytes=${PACK_SPLIT_BYTES:-15728640}
# pack_tar FILE STATES EXCLUDE... -- PATH...: PATHs of RUNS as FILE, without checkpoints, TensorBoard files,
# the EXCLUDE patterns and the exact paths listed in STATES.
pack_tar() {
  local file=$1 states=$2
  shift 2
  local excludes=()
  while [ "$1" != -- ]; do excludes+=("--exclude=$1"); shift; done
  shift
  tar czf "$file" -C "$runs" --exclude='*/checkpoints' --exclude='*/tb' "${excludes[@]}" --no-wildcards \
    -X <([ -z "$states" ] || printf '%s\n' "$states") "$@" 2>/dev/null
}
pack() {
  local log=$1 name states
  shift
  for name in "$@"; do
    rm -f "$out/$name.metrics.tgz"
    states=$("$python" -m experiments.runs finished-states "$runs/$name" --relative-to "$runs") || states=
    pack_tar "$out/$name.tgz" "$states" -- "$name" "logs/$log.log"
    [ "$(stat -c %s "$out/$name.tgz")" -gt "$split_bytes" ] || continue
    pack_tar "$out/$name.tgz" "$states" metrics.jsonl -- "$name"
    (cd "$runs" && find "$name" -name metrics.jsonl -not -path '*/checkpoints/*' -print0 |
      tar czf "$out/$name.metrics.tgz" --null -T - "logs/$log.log")
    log "packed $name in two: $name.tgz $(stat -c %s "$out/$name.tgz") bytes, $name.metrics.tgz $(stat -c %s "$out/$name.metrics.tgz")"
  done
}
log "budget $budget s, runs in $runs, packs in $out, commit ${OMNIMIMIC_COMMIT:-(from git)}"
# TRACKING="" skips them (a fresh machine without their packs, once they have been trained elsewhere).
tracking=${TRACKING-tracking_trot tracking_pace tracking_canter tracking_pronk}
if [ -n "$tracking" ] && ! finished $tracking; then
  # 75 s: the last iteration, the final checkpoint and the pack.
  log "tracking_one_gpu.sh $(($(left) - 75))"
  "$jobs/tracking_one_gpu.sh" "$(($(left) - 75))" "$runs"
  pack tracking $tracking
  finished $tracking || { log "tracking not finished: call again"; exit 0; }
  log "tracking finished"
fi
export PROTOCOLS=${PROTOCOLS-grid9 reference}
# 170 s per experiment: its evaluation (Grid-9^3 and the reference protocol, with their compiles) after
# the training; 30 s without one: the last iteration, the final checkpoint and the pack.
reserve=$([ -n "$PROTOCOLS" ] && echo 170 || echo 30)
# evaluated NAME...: every NAME has a run with an evaluation (or none is asked for).
evaluated() {
  [ -z "$PROTOCOLS" ] && return 0
  local name
  for name in "$@"; do ls "$runs/$name"/*/evaluation/results.json >/dev/null 2>&1 || return 1; done
}
# An entry NAME+NAME... (data_r1+data_r2) trains its experiments together as one program.
for group in ${EXPERIMENTS-apex_baseline}; do
  read -r -a names <<< "${group//+/ }"
  if finished "${names[@]}" && evaluated "${names[@]}"; then
    continue  # trained (and evaluated) by an earlier call
  fi
  # 90 s: the start (about 20 s) and the compile (about 70 s, seconds from a warm cache) before training.
  if [ "$(left)" -lt $((reserve * ${#names[@]} + 90)) ]; then
    log "$(left) s left: $group waits for the next call"
    exit 0
  fi
  limit=$(($(left) - reserve * ${#names[@]}))
  log "train_and_evaluate.sh $group $limit"
  "$jobs/train_and_evaluate.sh" "$group" "$limit" "$runs" 2>&1 | tee -a "$runs/logs/$group.log" |
    awk '!/^it / || NR % 100 == 0' | tail -n 40
  pack "$group" "${names[@]}"
  finished "${names[@]}" || { log "$group not finished: call again"; exit 0; }
done
log "queue done"
