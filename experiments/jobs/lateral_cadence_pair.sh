#!/usr/bin/env bash
# Issue #43, after both gates (artifacts/diagnostics/lateral/floor_pair/v1_both_gates and _seed1, one H100,
# 2026-12-24; the README's newest section). Decay 0.99 + floor 0.3 + DOCE's expansion gate 0.6 + the
# guidance's command gate 1 steps sideways in every gait (qualitative 8/8, Grid-9^3 0.204 and 0.212 on
# seeds 0 and 1, trot's forward v_y / c_y 1.09 and 1.10 at 1 m/s), but pronk loses the floor's hop and its
# fidelity (pronk q / h 0.213 / 0.062 and 0.256 / 0.077 against the floor's 0.140 / 0.037), so seed 1
# misses #43's h and x_ee bars (0.038 / 0.060 against 0.036 / 0.057; seed 0 meets every bar).
# The mechanism, read off pronk_height_probe.py: the hop's amplitude is the clip's (std 0.045-0.050 m
# against 0.055) but its period is 0.48 s against the clip's 0.50, so it drifts off the clip's clock
# (correlation +0.12 / -0.18); the actor observes no phase, so its own cadence is all that keeps it on
# the clip. With the prior held at d_t = 0.3 (--prior 0.3, as training applies it on the clip's own
# commands) the same policies hop on the clock (+0.81 / +0.89 seed 0, +0.77 seed 1 forward). Under the
# command gate the guidance is d_t g_cmd, so the far commands (most of the box once p = 1) train pronk
# unguided, and the cadence they teach is what evaluation, unguided, sees; the floor alone (guided
# everywhere) kept 0.50 s. Two levers, one change each against both gates, seed 0, as one K = 2 program
# (2 x 4,096 envs, about 0.33 s an iteration on one H100: a 545-s call and about 5 min on the warm machine
# after it, or a fresh one from the call's parts and compile cache), then followup.sh on the CPU for both:
#   0 command_gate 0.5   the far commands keep half the gate's share of the prior (1 - 0.5 (1 - g_cmd)):
#                        pronk's cadence is trained everywhere, at a cost to the lateral steps to measure
#   1 decay_floor 0.5    a stronger prior where g_cmd is near 1 (the clip's own commands), the far
#                        commands left as free as with both gates
# The rule, fixed before the result: a variant keeps the hop if pronk's hop period is the clip's within
# 0.01 s with a height correlation >= +0.5 on both clips (pair_rule.py's floor test), while it stays at
# >= 7 of 8 qualitative commands with trot's forward v_y / c_y >= 0.8 at 1 m/s; such a variant (the lower
# Grid-9^3 of two) gets seed 1 next, and is the default if both seeds meet #43's bars. If neither keeps the
# hop so, the prior's strength does not set the unguided cadence, and the next lever is the actor's
# clock (a phase observation, a departure) or a cadence term in the style reward.
# What it gave (one H200, commit 0eeefe7, 2026-12-24; artifacts/diagnostics/lateral/cadence_pair/): v0
# fails the rule (4/8, forward trot 0.11, hop correlation +0.48 / +0.45). v1 meets it (8/8, Grid-9^3
# 0.183, forward trot 1.11, pronk's hop 0.50 s at +0.57 / +0.73) but misses #43's q and x_ee on both
# kept exports (0.263 / 0.061 at 2,400, 0.271 / 0.063 at 2,000), so no seed 1 could make it the default;
# phase_probe.py put about half of every policy's q and x_ee on phase: next, lateral_clock_pair.sh.
#
#   experiments/jobs/lateral_cadence_pair.sh LIMIT_S RUNS_DIR [more experiments.sweep options]
#   (what sweep.sh takes: OUT, STATE_DIR, PYTHON, GRACE_S, DRY_RUN)
# Its base is paper_literal (the paper's settings, which trot_pace_canter_pronk was when this ran), so
# the record repeats what ran whatever PAPER_DEPARTURES (experiments/configs.py) makes the default.
set -u
limit=${1:?usage: lateral_cadence_pair.sh LIMIT_S RUNS_DIR}
runs=${2:?usage: lateral_cadence_pair.sh LIMIT_S RUNS_DIR}
shift 2
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" paper_literal --num-envs 4096 --iterations 2400 \
  --set env.guidance.decay_base=0.99 --set env.command.expansion_gate=0.6 --set policy_history_every=400 \
  --set checkpoint_every=200 --vary 'env.guidance.command_gate=0.5,1.0' \
  --vary 'env.guidance.decay_floor=0.3,0.5' "$@"
