#!/usr/bin/env bash
# Issue #43, after the full-budget pair (lateral_full_budget.sh; artifacts/diagnostics/lateral/
# full_budget_pair/, H100, 2026-12-24). The pair's rule, fixed before its result, gave: the wide lin-vel
# kernel (v0) did not keep its gain (forward pronk v_y / c_y 0.42-0.48 at iteration 1,600, 0.06 at 2,400;
# Grid-9^3 0.310 against decay 0.99's 0.258), the decay floor 0.3 (v1) did (pronk hops at the clip's
# 0.50 s with a height correlation of +0.74 / +0.84; pronk q / h 0.140 / 0.037, the paper's 0.177 / 0.044;
# all-gait q / h / x_ee 0.254 / 0.028 / 0.058 against the bars' 0.263 / 0.036 / 0.057), and neither met
# the bars: v1 lost trot's and pace's forward lateral steps (trot v_y / c_y 0.04 at 1 m/s, qualitative
# 0 of 8, Grid-9^3 0.570), as the paper's own slow decay did. So the rule's "floor" branch: v1's seed 1
# beside the floor with the wide kernel (seed 0). Its seed-1 arm is replaced here, a departure from the
# rule said in the README: a second seed of a setting at 0 of 8 cannot make it the default (that needs
# 8 of 8), so the call goes to the other lever against the floor's cost. The prior's kinematic term
# Kp (q_ref - q) pulls toward a forward clip whatever the command; GuidanceConfig.command_gate = 1 scales
# the guidance torque by the command's compatibility g_cmd (1 at the clip's own command, 0.26 for 1 m/s
# sideways off it, 0.005 for 2 m/s), so the prior stays where the reference protocol measures fidelity.
# Two variants of the pair's v1 (decay 0.99, floor 0.3), one change each:
#   0 command_gate 1      the guidance leaves the commands the clip cannot serve
#   1 expansion_gate 0.6  DOCE's p of each gait's forward and reversed clips advances only while that clip
#                         follows >= 0.6 of its planar command (a tracking-gated curriculum; 0.6 read off
#                         training_gain_probe.py: every forward trot and pronk clip later lost read
#                         0.59-0.62 at p = 0.6, the clips that kept their response 0.63-0.84 at p = 1)
# Arm 1 replaced, before the program started (2026-12-24, stop 66), first the rule's wide lin-vel kernel
# (it did not keep pronk's response without the floor) by I_c 1,200, then that by the gate: the advantage
# probe put the push against the sideways steps at the far commands that only p > 0.8 draws, and a clip
# whose p is held while rho and alpha run on to 2,000 both tests that (as I_c 1,200 would have) and may
# keep the response, which I_c could not.
# The rule, fixed before the result: a variant rescues the floor's lateral steps if it succeeds in >= 7 of
# 8 qualitative commands with trot's forward v_y / c_y >= 0.8 at 1 m/s (lateral_magnitude_probe.py), while
# pronk keeps the floor's hop (pair_rule.py's floor test: period within 0.01 s of the clip's, height
# correlation >= +0.5, both clips) and q / h stay at or below the paper's 0.263 / 0.036. A variant meeting
# #43's bars gets seed 1 next (the default needs a second seed's Grid-9^3 <= 0.288 and 8 of 8).
# Arm 1, per gait (trot, pronk), from by_gait/lateral_gain_forward (g(i): its mean over iterations
# i - 100 to i) and by_gait/expansion_p_forward at 2,100: "held, kept" if that p <= 0.9 and g(2,100) >
# g(1,300) / 2 (holding p keeps the response: the far commands take it); "held, lost" if p <= 0.9 and
# g(2,100) <= g(1,300) / 2 (not p alone: the schedules or the prior); "not held" if p > 0.9. The control
# is full_budget_pair's v1 (the same settings ungated: trot 0.34 -> 0.03, pronk 0.36 -> 0.05).
# The pair's settings otherwise: seed 0, the paper's envs, I_c and budget, an export kept every 400
# iterations; 2 x 4,096 envs as one program, about 0.33 s an iteration on one H100, so 2,400 iterations
# take two chained calls (the pair's two: 560 s from 1,173 to 2,359) that resume what they find
# (--continue; a fresh machine needs STATE_DIR with the first call's parts), then followup.sh here (grid9,
# fine_sample and the probes, where the GPU ran none of them).
#
# From stop 67 each arm trains alone (lateral_gate_arm.sh: a whole result per call while machines are
# scarce); this job stays for a session that can chain its two calls on one warm machine.
#
#   experiments/jobs/lateral_floor_pair.sh LIMIT_S RUNS_DIR [more experiments.sweep options]
# Its base is paper_literal (the paper's settings, which trot_pace_canter_pronk was when this ran), so
# the record repeats what ran whatever PAPER_DEPARTURES (experiments/configs.py) makes the default.
set -u
limit=${1:?usage: lateral_floor_pair.sh LIMIT_S RUNS_DIR}
runs=${2:?usage: lateral_floor_pair.sh LIMIT_S RUNS_DIR}
shift 2
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" paper_literal --num-envs 4096 --iterations 2400 \
  --set env.guidance.decay_base=0.99 --set env.guidance.decay_floor=0.3 --set policy_history_every=400 \
  --set checkpoint_every=200 --vary 'env.guidance.command_gate=1.0,0.0' \
  --vary 'env.command.expansion_gate=0.0,0.6' "$@"
