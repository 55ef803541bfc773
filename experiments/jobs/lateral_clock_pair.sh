#!/usr/bin/env bash
# Issue #43, after the cadence pair (artifacts/diagnostics/lateral/cadence_pair/, one H200, 2026-12-24;
# the README's newest section). The command gate steps sideways in every gait (both gates: Grid-9^3 0.204
# / 0.212 on two seeds; floor 0.5 with it: 0.183, qualitative 8/8, pronk's hop on the clip's 0.50 s), but
# the fidelity bars are missed or met by less than one export's spread (q / x_ee at iterations 2,400 and
# 2,000: floor 0.5 0.263 / 0.061 and 0.271 / 0.063; both gates seed 0 0.240 / 0.054 and 0.277 / 0.063;
# bars 0.263 / 0.057). phase_probe.py (artifacts/diagnostics/lateral/phase_probe.json) says why: about
# half of every policy's q and x_ee RMSE is phase, not motion (window by window at its best offset within
# half a stride, q 0.12-0.17 and x_ee 0.024-0.036 in every policy since the shipped one). Two causes, both
# out of reach of an actor that observes no phase: trot runs off the clip's clock in every policy (stride
# 0.52-0.60 s against 0.50, mean |lag| 0.10-0.12 s, as good as random), and the evaluation env loops each
# clip, whose own cycle progress jumps at the seam (canter by -5.5 of its 16 steps, pronk -7.1 of 25), so
# a policy on the clock before it is off it after (the gated arm's forward canter: q 0.148 before the seam,
# 0.473 after).
# The lever: the actor's clip clock (env.actor_clip_clock, experiment trot_pace_canter_pronk_clock: the
# reference's cycle progress as (sin, cos), a departure; at deployment it runs at each gait's stride
# period), on both command-gate settings, seed 0, as one K = 2 program (about 0.32 s an iteration on one
# H200: a 545-s call and about 5 min on the warm machine after it), then followup.sh and phase_probe.py on
# the CPU for both:
#   0 decay_floor 0.3   both gates + the clock
#   1 decay_floor 0.5   the cadence pair's v1 + the clock
# From standing (grid9, fine, qualitative, sim2sim) the clock runs free at the clip's stride, as deployed
# (env.clip_clock_free_running, 367178d). A risk to read off the result: training episodes end at the
# clip's last frame, so the clock never jumps in training, while the reference protocol loops the clip and
# its clock jumps with the seam (phase_probe's after_wrap errors and alive fraction say what that costs).
# The rule, fixed before the result: a variant is a candidate if its reference protocol meets q / h / x_ee
# <= 0.263 / 0.036 / 0.057 on both its iteration-2,000 and -2,400 exports, with Grid-9^3 <= 0.288,
# qualitative 8/8 and trot's forward v_y / c_y >= 0.8 at 1 m/s; the candidate with the lower q + 4 x_ee
# (both exports' mean) gets seed 1 next and is the default if seed 1 meets #43's bars too. If neither is a
# candidate but the clock locks trot's phase (phase_probe's mean |lag| <= 0.05 s on both trot clips) the
# clock stays and the next lever is the motion itself (the aligned errors); if it does not lock, the clock
# is dropped and the fallback is both gates at floor 0.3 with more seeds.
# Finished 2026-12-24 (one H200; stopped once at 1,472 and continued from a committed state, which was
# removed once the pair had finished): neither variant is a candidate, since the forward clips lose their
# sideways steps (Grid-9^3 0.548 / 0.451), though the clock locks trot's phase; the lateral README's
# newest section has the result, and lateral_imitation_gate_pair.sh is the job after it. `--seed 1` after
# the options starts a seed-1 pair as a new sweep (give it its own OUT folder: the packs share a name).
#
#   experiments/jobs/lateral_clock_pair.sh LIMIT_S RUNS_DIR [more experiments.sweep options]
#   (what sweep.sh takes: OUT, STATE_DIR, PYTHON, GRACE_S, DRY_RUN)
# Its base is paper_literal (the paper's settings, which trot_pace_canter_pronk was when this ran, with
# the clock: trot_pace_canter_pronk_clock), so the record repeats what ran whatever PAPER_DEPARTURES
# (experiments/configs.py) makes the default.
set -u
limit=${1:?usage: lateral_clock_pair.sh LIMIT_S RUNS_DIR}
runs=${2:?usage: lateral_clock_pair.sh LIMIT_S RUNS_DIR}
shift 2
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" paper_literal --num-envs 4096 --set env.actor_clip_clock=true \
  --iterations 2400 --set env.guidance.decay_base=0.99 --set env.command.expansion_gate=0.6 \
  --set env.guidance.command_gate=1.0 --set policy_history_every=400 --set checkpoint_every=200 \
  --vary 'env.guidance.decay_floor=0.3,0.5' "$@"
