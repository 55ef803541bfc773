#!/usr/bin/env bash
# What the dev CPU does with a named experiment's finished run once its pack is unpacked into RUNS_DIR
# (tar xzf NAME.tgz -C RUNS_DIR): copy it into DEST/NAME (experiments.runs collect, with the log of the
# group it trained in), evaluate its export there (the reference protocol, about 2 min on two cores, then
# Grid-9^3 in one chunk, 11-15 min, then Fig. 7's qualitative protocol with its filmstrips, under a
# minute), write its learning report and drop the grid's per-chunk rollouts
# (results.json holds their scores). Each step is skipped where its result is already there, so a
# stopped call continues where it stopped; an unfinished run is refused by collect, by name.
#
#   experiments/jobs/cpu_results.sh RUNS_DIR NAME [NAME ...]
#   (DEST=artifacts, PYTHON=python3; the group log is RUNS_DIR/logs/GROUP.log whose GROUP names NAME,
#   alone or in a stacked A+B+C, and train.log.gz is left out where there is none)
set -eu
runs=${1:?usage: cpu_results.sh RUNS_DIR NAME [NAME ...]}
shift
[ $# -gt 0 ] || { echo "usage: cpu_results.sh RUNS_DIR NAME [NAME ...]" >&2; exit 2; }
dest_root=${DEST:-artifacts}
python=${PYTHON:-python3}
# has RESULTS KEY: exit 0 when the JSON object in RESULTS has the field KEY.
has() { [ -f "$1" ] && "$python" -c 'import json, sys; sys.exit(sys.argv[2] not in json.load(open(sys.argv[1])))' "$1" "$2"; }
for name in "$@"; do
  dest=$dest_root/$name
  if [ ! -d "$dest" ]; then
    run=$("$python" -m experiments.runs latest "$runs" "$name")
    log=
    for candidate in "$runs"/logs/*.log; do
      group=$(basename "$candidate" .log)
      case "+$group+" in *"+$name+"*) log=$candidate ;; esac
    done
    "$python" -m experiments.runs collect "$run" "$dest" ${log:+--log "$log"}
  fi
  for protocol in reference grid9 qualitative; do
    chunk=
    [ "$protocol" = grid9 ] && chunk="--chunk 729"
    has "$dest/evaluation/results.json" "$protocol" && { echo "$dest: $protocol already evaluated"; continue; }
    "$python" -m experiments.evaluate "$dest/policy" --protocols "$protocol" $chunk --out "$dest/evaluation"
  done
  [ -f "$dest/learning_report.json" ] || "$python" -m experiments.learning_report "$dest"
  rm -rf "$dest/evaluation/chunks"
  echo "$dest: collected, evaluated (reference, grid9, qualitative) and reported"
done
