#!/usr/bin/env bash
# Issue #43, the K = 2 program after the full-budget pair (lateral_full_budget.sh: decay 0.99 with a
# two-scale lin-vel kernel, v0, and with a floor under the prior's decay, v1; seed 0 each). The rule,
# fixed before that pair's result (artifacts/diagnostics/lateral/README.md, "Pronk's two gaps"): a variant
# keeps its gain if at 2,400 the forward pronk follows >= 0.5 of a 1 m/s lateral command (v0) or pronk's
# hop period is the clip's within 0.01 s with a height correlation >= +0.5 on both clips (v1); a setting
# becomes the default when it meets #43's bars and a second seed keeps Grid-9^3 <= 0.288 and 8/8. PLAN
# names the branch the pair's result chose:
#   wide    v0 met the bars, or only v0 kept its gain: v0's seed 1, beside both changes together (seed 0)
#   floor   the same for v1: v1's seed 1, beside both changes together (seed 0)
#   both    neither met the bars and both kept their gain: both changes together, seeds 0 and 1
# (neither kept its gain: no script; the pair's policy_history exports choose the next hypotheses).
# Every variant is the decay-0.99 run (the full method with env.guidance.decay_base=0.99) at the paper's
# envs, I_c and budget, keeping its export every 400 iterations; 2 x 4,096 envs as one program, about
# 0.33 s an iteration on one H100 (the pair's median), so 2,400 iterations take two chained calls.
#
#   experiments/jobs/lateral_next_pair.sh LIMIT_S RUNS_DIR PLAN [more experiments.sweep options]
set -u
limit=${1:?usage: lateral_next_pair.sh LIMIT_S RUNS_DIR wide|floor|both}
runs=${2:?usage: lateral_next_pair.sh LIMIT_S RUNS_DIR wide|floor|both}
plan=${3:?usage: lateral_next_pair.sh LIMIT_S RUNS_DIR wide|floor|both}
shift 3
case "$plan" in
  wide) vary=(--vary 'env.sigmas.lin_vel_tracking_wide=1.0,1.0' --vary 'env.guidance.decay_floor=0.0,0.3'
    --vary 'seed=1,0') ;;
  floor) vary=(--vary 'env.sigmas.lin_vel_tracking_wide=0.0,1.0' --vary 'env.guidance.decay_floor=0.3,0.3'
    --vary 'seed=1,0') ;;
  both) vary=(--set 'env.sigmas.lin_vel_tracking_wide=1.0' --set 'env.guidance.decay_floor=0.3'
    --vary 'seed=0,1') ;;
  *)
    echo "lateral_next_pair.sh: PLAN must be wide, floor or both (the branches of the pair's rule), not '$plan'" >&2
    exit 2
    ;;
esac
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" trot_pace_canter_pronk --num-envs 4096 --iterations 2400 \
  --set env.guidance.decay_base=0.99 --set policy_history_every=400 --set checkpoint_every=200 "${vary[@]}" "$@"
