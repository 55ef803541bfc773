#!/usr/bin/env bash
# The tree that travels to a GPU machine is limited to 64 MiB with what is carried; the wheels, the label
# bank and the clips take about 20 MB, the committed tree about 34 MB, of which artifacts/ is 32 MB that
# no device job reads (results, exports, plots). `out` moves artifacts/ into the ignored .aside/ of the
# checkout, so that a call can carry a sweep's states (15 MiB a part); `back` restores it. Run `back` after
# every call: until then git status shows artifacts/ as deleted (nothing is lost: it is in .aside/).
# `out` refuses while a process of this checkout names artifacts/ (a CPU job writing there).
#
#   experiments/jobs/aside.sh out|back
set -eu
cd "$(dirname "$0")/../.."
case "${1:-}" in
  out)
    [ -d artifacts ] || { echo "aside.sh: artifacts/ is not here (already aside in .aside/?)" >&2; exit 1; }
    [ ! -e .aside/artifacts ] || { echo "aside.sh: .aside/artifacts exists; run 'aside.sh back' first" >&2; exit 1; }
    # A CPU job writing into artifacts/ (followup.sh, evaluate) would fail while it is away (stop 68 lost a
    # followup's last steps so): refuse while a process of this checkout (its working directory in it, or
    # its command line naming this artifacts/ by its full path) names artifacts/, unless ASIDE_FORCE=1.
    root=$(pwd -P)
    busy=$(for c in /proc/[0-9]*/cmdline; do
      pid=${c#/proc/}; pid=${pid%/cmdline}
      [ "$pid" != $$ ] || continue
      cmd=$(tr '\0' ' ' <"$c" 2>/dev/null) || continue
      cwd=$(readlink "/proc/$pid/cwd" 2>/dev/null) || cwd=
      case "$cmd" in *"$root/artifacts"*) echo "$pid"; continue ;; esac
      case "$cwd/" in "$root"/*) case "$cmd" in *artifacts/*) echo "$pid" ;; esac ;; esac
    done | tr '\n' ' ')
    if [ -n "$busy" ] && [ -z "${ASIDE_FORCE:-}" ]; then
      echo "aside.sh: process(es) ${busy% } of this checkout name artifacts/; wait for them (or ASIDE_FORCE=1)" >&2
      exit 1
    fi
    mkdir -p .aside && mv artifacts .aside/artifacts && echo "artifacts/ -> .aside/artifacts (run 'aside.sh back' after the call)"
    ;;
  back)
    [ -d .aside/artifacts ] || { echo "aside.sh: nothing in .aside/artifacts to bring back" >&2; exit 1; }
    [ ! -e artifacts ] || { echo "aside.sh: artifacts/ exists; move one of the two by hand" >&2; exit 1; }
    mv .aside/artifacts artifacts; rmdir .aside 2>/dev/null || true; echo "artifacts/ restored"
    ;;
  *) echo "usage: aside.sh out|back" >&2; exit 2 ;;
esac
