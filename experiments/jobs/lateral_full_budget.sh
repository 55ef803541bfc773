#!/usr/bin/env bash
# Issue #43: the lead check's winner at the paper's full budget. At 600 of 2,400 iterations (p = 0.30,
# artifacts/diagnostics/lateral/lead_check/) the paper's setting stepped sideways in part (0.33 m/s for
# +-1 m/s lateral commands) and lost it by iteration 2,400 (the shipped policy); APEX's prior decay 0.99
# kept the most (5 of 8 qualitative, 0.56 m/s). Does it keep stepping sideways while DOCE's box grows to
# p = 1? Two variants as one program, the paper's envs, I_c and budget:
#   0 decay_0.99   the lead
#   1 decay_0.98   the trend one step further (0.998 > 0.995 > 0.99 held at p = 0.30)
# 2 x 4,096 envs cost 1.71 x one run (0.361 s an iteration on one H100, benchmarks/RESULTS.md): 2,400
# iterations in about 14.5 min plus compile, so two or three chained calls of the same command (each
# resumes the sweep it finds, `--continue`); the last with `--evaluate grid9`. The paper's setting at
# this budget is the shipped run (artifacts/trot_pace_canter_pronk, same config but the decay).
# Judge: qualitative lateral response and successes, Grid-9^3 and its vy agreement (paper 0.288, 86.2 %),
# q / h / x_ee against the paper's; the training error against the never-sideways line (curriculum_curve.py).
#
#   experiments/jobs/lateral_full_budget.sh LIMIT_S RUNS_DIR [more experiments.sweep options]
set -u
limit=${1:?usage: lateral_full_budget.sh LIMIT_S RUNS_DIR}
runs=${2:?usage: lateral_full_budget.sh LIMIT_S RUNS_DIR}
shift 2
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" trot_pace_canter_pronk --num-envs 4096 --iterations 2400 \
  --vary 'env.guidance.decay_base=0.99,0.98' \
  "$@"
