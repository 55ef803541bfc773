#!/usr/bin/env bash
# Issue #43: the floor pair's arm 1 (lateral_floor_pair.sh, whose header gives the why and the rule),
# decay 0.99 + floor 0.3 + DOCE's expansion gated per clip at 0.6, trained alone. The pair trains both
# arms as one program (0.33 s an iteration, about 940 s of GPU for both), so neither has a result before
# two machines have come; alone an arm costs 0.218 s an iteration (full_budget_decay_099's solo run),
# 2,400 iterations in one 560-s call plus about 2 minutes on the warm machine after it (or on a fresh
# one from the call's pack and compile cache), and its result does not wait for the other arm. With
# machines scarce (none in 31 asks over the last two sessions), a whole result per call is worth more
# than the pair's saving. Same settings as the pair's variant v1 (a sweep's variant equals its solo run
# up to float rounding, tests/test_sweep.py): seed 0, 4,096 envs, 2,400 iterations, I_c 2,000, an
# export kept every 400 iterations. The other arm (command gate 1) is the same job with ARM=command_gate.
# The gated arm ran first (stop 67, floor_pair/v1_expansion_gate-0.6: held, kept; no rescue); ARM=both
# adds the command gate to it, the next run (the README's floor-pair section says why).
#
# ARM=both ran on seeds 0 and 1 (floor_pair/v1_both_gates, v1_both_gates_seed1, stop 68): 8/8 on both, the
# floor pair's rescue rule not met (pronk's hop), seed 1 short of the h and x_ee bars; SEED picks the seed.
#
#   experiments/jobs/lateral_gate_arm.sh BUDGET_S RUNS_DIR   (ARM=expansion_gate, command_gate or both;
#   SEED, default 0; what gpu_queue.sh takes: OUT, STATE_DIR, PYTHON; the call's timeout >= BUDGET_S + 30)
# Its base is paper_literal (the paper's settings, which trot_pace_canter_pronk was when this ran), so
# the record repeats what ran whatever PAPER_DEPARTURES (experiments/configs.py) makes the default.
set -u
budget=${1:?usage: lateral_gate_arm.sh BUDGET_S RUNS_DIR}
runs=${2:?usage: lateral_gate_arm.sh BUDGET_S RUNS_DIR}
case "${ARM:-expansion_gate}" in
  expansion_gate) arm="--set env.command.expansion_gate=0.6" ;;
  command_gate) arm="--set env.guidance.command_gate=1.0" ;;
  both) arm="--set env.command.expansion_gate=0.6 --set env.guidance.command_gate=1.0" ;;
  *) echo "lateral_gate_arm.sh: ARM=$ARM: expected expansion_gate, command_gate or both" >&2; exit 2 ;;
esac
case "${SEED:-0}" in *[!0-9]* | "") echo "lateral_gate_arm.sh: SEED=$SEED: expected an integer" >&2; exit 2 ;; esac
export TRACKING="" PROTOCOLS="" EXPERIMENTS=paper_literal
export TRAIN_ARGS="--num-envs 4096 --iterations 2400 --seed ${SEED:-0} --set env.guidance.decay_base=0.99
  --set env.guidance.decay_floor=0.3 $arm --set policy_history_every=400 --set checkpoint_every=200"
exec "$(dirname "$0")/gpu_queue.sh" "$budget" "$runs"
