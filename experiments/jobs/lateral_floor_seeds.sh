#!/usr/bin/env bash
# Issue #43, after both gates (artifacts/diagnostics/lateral/floor_pair/v1_both_gates and _seed1, one H100,
# 2026-12-24; the README's newest section). Decay 0.99 + floor 0.3 + DOCE's expansion gate 0.6 + the
# guidance's command gate 1 steps sideways in every gait (qualitative 8/8, Grid-9^3 0.204 and 0.212 on
# seeds 0 and 1, trot's forward v_y / c_y 1.09 and 1.10 at 1 m/s), but pronk loses the floor's hop (height
# correlation +0.12 / +0.43 and -0.18 / -0.12 against the floor's +0.74 / +0.84) and its fidelity (pronk
# q / h 0.213 / 0.062 and 0.256 / 0.077 against the floor's 0.140 / 0.037), so seed 1 misses #43's h and
# x_ee bars (all-gait 0.038 / 0.060 against 0.036 / 0.057; seed 0 meets every bar). With the command gate
# the guidance torque is d_t g_cmd: the floor now acts only where the command is the clip's own (g_cmd near
# 1), which is where the reference protocol measures fidelity; a higher floor strengthens the prior there
# and leaves the far commands, which the gate already frees, alone. One change against both gates: the
# floor 0.3 -> 0.5, on seeds 0 and 1 as one program (2 x 4,096 envs, about 0.33 s an iteration on one
# H100: about 13 min for 2,400 iterations, a 545-s call and about 5 min on the warm machine after it, or
# a fresh one from the call's parts and compile cache), then followup.sh on the CPU for both.
# The rule, fixed before the result: if both seeds meet #43's bars (pair_rule.py's "#43's bars", with the
# fine grid's estimate fine_sample), this is the default (PAPER_DEPARTURES). If both stay at >= 7 of 8
# qualitative commands but a seed still misses q, h or x_ee through pronk, the prior on the clip's own
# commands does not carry pronk's style, and the next lever is on the reward side. If a seed falls below
# 7 of 8, a floor of 0.5 pulls toward the clips even through the gate's small g_cmd, and the default
# stays to be chosen between floor 0.3 with both gates (seed 0 meets every bar) and more seeds of it.
#
#   experiments/jobs/lateral_floor_seeds.sh LIMIT_S RUNS_DIR [more experiments.sweep options]
#   (what sweep.sh takes: OUT, STATE_DIR, PYTHON, GRACE_S, DRY_RUN)
set -u
limit=${1:?usage: lateral_floor_seeds.sh LIMIT_S RUNS_DIR}
runs=${2:?usage: lateral_floor_seeds.sh LIMIT_S RUNS_DIR}
shift 2
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" trot_pace_canter_pronk --num-envs 4096 --iterations 2400 \
  --set env.guidance.decay_base=0.99 --set env.command.expansion_gate=0.6 \
  --set env.guidance.command_gate=1.0 --set policy_history_every=400 --set checkpoint_every=200 \
  --vary 'env.guidance.decay_floor=0.5' --seeds 2 "$@"
