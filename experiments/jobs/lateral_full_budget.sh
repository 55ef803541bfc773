#!/usr/bin/env bash
# Issue #43, after the full-budget decay-0.99 run (artifacts/diagnostics/lateral/full_budget_decay_099/,
# H100, e49292c): trot, pace and canter follow the whole box (fine-grid agreement 89-96 % on every axis,
# qualitative 8/8, Grid-9^3 0.13-0.15 a gait); pronk is the gap that is left. Its forward clip never
# steps sideways (v_y / c_y 0.03 at every magnitude: the flat tail of the sigma 0.25 lin-vel kernel, where
# a case at v_y = 0 gets no gradient), and it hops 4 % faster than the clip (0.48 s against 0.50 s), so
# the reference protocol's time-aligned q / h / x_ee double (pronk_height_probe.json: same height and
# amplitude, correlation with the clip -0.13 to -0.31 against the shipped policy's +0.57 to +0.79, whose
# prior, 0.32 at the end, never left). Two variants of the decay-0.99 run, one change each, seed 0 as
# that run, as one program at the paper's envs, I_c and budget:
#   0 lin_vel_tracking_wide 1.0   two-scale task kernel: a 1 m/s error keeps a gradient (exp(-1) = 0.37)
#   1 decay_floor 0.3             the prior falls as fast but stays at 0.3 (the paper's end value)
# 2 x 4,096 envs cost 1.71 x one run (0.361 s an iteration on one H100, benchmarks/RESULTS.md): 2,400
# iterations in about 14.5 min plus compile, so two chained calls of the same command (each resumes the
# sweep it finds, `--continue`; a fresh machine needs STATE_DIR with the first call's parts), the last
# with `--evaluate grid9`, then each variant's reference, qualitative and fine protocols.
# Judge against the decay-0.99 run: pronk's forward lateral response (lateral_magnitude_probe.py), its
# hop period and h (pronk_height_probe.py), Grid-9^3 and vy agreement (paper 0.288, 86.2 %), q / h / x_ee
# against the paper's, and that trot, pace and canter keep what they have. Each variant keeps its export
# every 400 iterations (policy_history/; added at iteration 1,173, so from 1,200), to find when a gait
# loses its lateral response (decay 0.99's forward pronk had it at 600 and not at 2,400).
#
# The calls that finish it from the committed state, each on the machine the one before left warm (30 s
# idle). The first call's 520 s bought 1,173 iterations: 20.5 s to be ready, a 58.5 s compile, 387 s of
# iterations (median 0.330 s) and 54 s outside them, the checkpoints (12, about 4.5 s each, both
# variants); so the 1,227 left take about 25 + 58.5 + 405 s and, at checkpoint_every 200 (a setting of
# what a run keeps, which --continue may change), about 30 s of saves: 520 s, inside one call of 545.
#   0  on the CPU first: DRY_RUN=1 STATE_DIR=.device_carry/state lateral_full_budget.sh 545 /tmp/check
#      (the sweep it would continue, each variant's iteration, its config checked against this code's)
#   1  STATE_DIR=.device_carry/state OUT=$OUT lateral_full_budget.sh 545 runs
#      (no evaluation: the call's 600 s hold the wheels' install, 545 s and the pack, not a grid9 too)
#   2  GRACE_S=120 OUT=$OUT lateral_full_budget.sh 60 runs --evaluate grid9;
#      OUT=$OUT experiments/jobs/sweep_fine.sh 380 runs trot_pace_canter_pronk
#      (what training call 1 left, if any, from the warm compile cache; grid9 for both, about 45 s each;
#      then the fine grid for the variant with the lower Grid-9^3: at most 180 + 380 s and two packs)
#   Since 8ef8c78 the CPU estimates the fine grid (evaluate --protocols fine_sample: 2,048 of its commands,
#   +-0.3 points, about 15 min; followup.sh runs it where no fine grid came back), so a short second call
#   may rather go to #44's K = 4 benchmark (about 220 s) than to sweep_fine.sh; the shipped policy still
#   gets the whole fine grid on a GPU.
#   If the machine is lost after call 1 (or the budget left cannot start a second), call 1's pack is
#   enough: artifacts/diagnostics/lateral/followup.sh runs grid9 on the CPU with the other protocols
#   (about 10 min a variant), and the fine grid goes to a later call on any machine, carrying only the
#   variant's directory with the CPU's evaluation/ (config, policy export, results: about 1 MB):
#   python3 -m experiments.evaluate .device_carry/V --protocols fine (about 334 s; merged into V's
#   results.json), then tar czf $OUT/fine_V.tgz -C .device_carry/V --exclude=evaluation/chunks evaluation.
#   Stop 64 (2026-12-24) got no machine in 13 tries, and each refusal cost 15-180 s of the session's 1800.
#
#   experiments/jobs/lateral_full_budget.sh LIMIT_S RUNS_DIR [more experiments.sweep options]
# Its base is paper_literal (the paper's settings, which trot_pace_canter_pronk was when this ran), so
# the record repeats what ran whatever PAPER_DEPARTURES (experiments/configs.py) makes the default.
set -u
limit=${1:?usage: lateral_full_budget.sh LIMIT_S RUNS_DIR}
runs=${2:?usage: lateral_full_budget.sh LIMIT_S RUNS_DIR}
shift 2
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" paper_literal --num-envs 4096 --iterations 2400 \
  --set env.guidance.decay_base=0.99 --set policy_history_every=400 --set checkpoint_every=200 \
  --vary 'env.sigmas.lin_vel_tracking_wide=1.0,0.0' \
  --vary 'env.guidance.decay_floor=0.0,0.3' \
  "$@"
