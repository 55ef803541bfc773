#!/usr/bin/env bash
# Issue #43, after the imitation-gate pair (artifacts/diagnostics/lateral/imitation_gate_pair/, one H100,
# 0a9c16e, 2026-12-25; the lateral README's newest section). Its v0, the clock pair's v1 (decay 0.99,
# floor 0.5, expansion gate 0.6, command gate 1, the clip clock) with env.imitation_command_gate 0.5, is
# the pair's candidate: Grid-9^3 0.177 (vx / vy / wz 90.4 / 91.2 / 87.8 %), qualitative 8/8, and q / h /
# x_ee 0.166 / 0.023 / 0.035 at 2,400, the bars being 0.288, 8/8 and 0.263 / 0.036 / 0.057. The pair's rule
# (fixed in lateral_imitation_gate_pair.sh before its result): the candidate gets seed 1 next and is the
# default if seed 1 meets #43's bars too. Seed 2 trains beside it in the same program (K = 2, about 0.35 s
# an iteration on one H100: 2,400 iterations in about 14 min plus each call's minute of start) because a
# seed of both gates once missed what seed 0 met; it is reported beside seed 1 and does not change the
# rule: the default follows seed 1, and a miss of seed 2 is stated with it.
#   0 seed 1
#   1 seed 2
# Finished on one H100 at 7a49ac9 (2026-12-25): seed 1 meets every #43 bar (Grid-9^3 0.177, fine-grid
# estimate vy 92.1 %, q / h / x_ee 0.178 / 0.024 / 0.038, qualitative 8/8, no fall in native MuJoCo), so
# the setting is the full method's default (PAPER_DEPARTURES); seed 2 gives Grid-9^3 0.170. Results in
# artifacts/diagnostics/lateral/imitation_gate_seeds/.
#
#   experiments/jobs/lateral_imitation_gate_seeds.sh LIMIT_S RUNS_DIR [more experiments.sweep options]
#   (what sweep.sh takes: OUT, STATE_DIR, PYTHON, GRACE_S, DRY_RUN)
# Its base is paper_literal (the paper's settings, which trot_pace_canter_pronk was when this ran, with
# the clock: trot_pace_canter_pronk_clock), so the record repeats what ran whatever PAPER_DEPARTURES
# (experiments/configs.py) makes the default.
set -u
limit=${1:?usage: lateral_imitation_gate_seeds.sh LIMIT_S RUNS_DIR}
runs=${2:?usage: lateral_imitation_gate_seeds.sh LIMIT_S RUNS_DIR}
shift 2
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" paper_literal --num-envs 4096 --set env.actor_clip_clock=true \
  --iterations 2400 --set env.guidance.decay_base=0.99 --set env.guidance.decay_floor=0.5 \
  --set env.command.expansion_gate=0.6 --set env.guidance.command_gate=1.0 --set policy_history_every=400 \
  --set checkpoint_every=200 --set env.imitation_command_gate=0.5 --vary 'seed=1,2' "$@"
