#!/usr/bin/env bash
# Issue #43, after the clock pair (artifacts/diagnostics/lateral/clock_pair/, one H200, 2026-12-24; the
# lateral README's newest section). The actor's clip clock locks every gait on its clip's clock and gives
# the best fidelity yet (q / x_ee 0.14-0.15 / 0.03 at 2,400), but it loses the sideways steps that the
# same settings without it keep: Grid-9^3 0.548 / 0.451 (floor 0.3 / 0.5) against 0.204 / 0.183,
# qualitative 0/8 and 4/8. advantage_probe.py over the kept exports says how: in every run, with the clock
# or without, the joint and feet imitation terms are what penalize a sideways step (normalized slope about
# -1.9 in forward trot at 1,200-2,000, orientation and physics about 0). The clock run rises more slowly
# (forward trot v_y 0.62 against 0.79 at 1,200) and then slides (0.43, 0.20, 0.14 at 1,600-2,400, its own
# range held at p 0.68 by the expansion gate), while the lin-vel kernel (sigma 0.25) loses its pull there
# (+6.96 -> +1.20). The clock-less twin stays at v_y 0.8-0.85, where the kernel still outweighs the same
# penalty. The guidance's command gate left the torque off for the commands a clip cannot serve; nothing
# gates the imitation reward.
# The lever: env.imitation_command_gate (the imitation terms x (1 - k (1 - g_cmd)), g_cmd of Eq. 2's gate;
# a departure), on the clock pair's v1 (decay 0.99, floor 0.5, expansion gate 0.6, command gate 1, the
# clock), seed 0, as one K = 2 program (about 0.34 s an iteration on one H200: 2,400 iterations in about
# 14 min plus each call's minute of start):
#   0 imitation_command_gate 0.5   half the imitation weight is kept on the commands the clip cannot serve
#   1 imitation_command_gate 1.0   the imitation terms scale with g_cmd itself
# (At the screening's budget and without the clock or the guidance's gate, k = 1 left almost no style
# reward and the gait went; the clock, the orientation term and the guided clip commands may keep it now.)
# The rule, fixed before the result (pair_rule.py's clock rule, the same as the clock pair's): a variant is
# a candidate if its reference protocol meets q / h / x_ee <= 0.263 / 0.036 / 0.057 on both its
# iteration-2,000 and -2,400 exports, with Grid-9^3 <= 0.288, qualitative 8/8 and trot's forward v_y / c_y
# >= 0.8 at 1 m/s; the candidate with the lower q + 4 x_ee (both exports' mean) gets seed 1 next and is the
# default if seed 1 meets #43's bars too. If neither is a candidate, the clock leaves the default (it stays
# the named experiment trot_pace_canter_pronk_clock), and the default is settled among the clock-less
# command-gate settings (both gates seed 0 met every bar, seed 1 missed h / x_ee through pronk) with more
# seeds.
# Finished on one H100 at 0a9c16e (2026-12-25): both variants are candidates, v0 ranks first (q + 4 x_ee
# 0.314 against 0.412); results in artifacts/diagnostics/lateral/imitation_gate_pair/, next
# lateral_imitation_gate_seeds.sh.
#
#   experiments/jobs/lateral_imitation_gate_pair.sh LIMIT_S RUNS_DIR [more experiments.sweep options]
#   (what sweep.sh takes: OUT, STATE_DIR, PYTHON, GRACE_S, DRY_RUN)
# Its base is paper_literal (the paper's settings, which trot_pace_canter_pronk was when this ran, with
# the clock: trot_pace_canter_pronk_clock), so the record repeats what ran whatever PAPER_DEPARTURES
# (experiments/configs.py) makes the default.
set -u
limit=${1:?usage: lateral_imitation_gate_pair.sh LIMIT_S RUNS_DIR}
runs=${2:?usage: lateral_imitation_gate_pair.sh LIMIT_S RUNS_DIR}
shift 2
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" paper_literal --num-envs 4096 --set env.actor_clip_clock=true \
  --iterations 2400 --set env.guidance.decay_base=0.99 --set env.guidance.decay_floor=0.5 \
  --set env.command.expansion_gate=0.6 --set env.guidance.command_gate=1.0 --set policy_history_every=400 \
  --set checkpoint_every=200 --vary 'env.imitation_command_gate=0.5,1.0' "$@"
