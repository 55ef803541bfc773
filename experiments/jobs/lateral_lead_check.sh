#!/usr/bin/env bash
# Issue #43: the controlled check of the one lead the screening left standing. The 1,536-env, 700-iteration
# screening (artifacts/diagnostics/lateral/screening/, I_c 600) stepped sideways in no variant, while one
# uncontrolled run with APEX's prior decay 0.99 at 4,096 envs, 600 iterations and the paper's I_c = 2,000
# (artifacts/diagnostics/prior_decay_099: p = 0.3 at its end) did, 0.39-0.67 m/s for +-1 m/s lateral
# commands. This sweep repeats that run beside its controls, one GPU call's worth (4 x 4,096 envs cost
# 2.83 x one run, about 0.60 s an iteration on one H100: 600 iterations in about 6 min plus 70 s compile):
#   0 paper        the paper's setting, 600 of its 2,400 iterations (the shipped run's first quarter)
#   1 decay_0.99   APEX's prior decay 0.99^(n_t/100): the lead
#   2 decay_0.995
#   3 task_only    no style group, no guidance, no physics reward, DOCE's curriculum kept: the same
#                  commands, nothing competing with the task (the screening's task-only variant had the
#                  full box from its first iteration and learned no linear velocity at all in 700)
# With less device time (a refused start costs 90-180 s), the two variants that matter fit in about 300 s:
#   experiments/jobs/sweep.sh 280 runs trot_pace_canter_pronk --num-envs 4096 --iterations 600 \
#     --vary env.guidance.decay_base=0.998,0.99
# Judge at p <= 0.3: the training error against the never-sideways line (curriculum_curve.py), the
# qualitative lateral response, Grid-9^3's vy agreement against 44.4 % (never sideways).
# Evaluate after: grid9 on the GPU (about 50 s a variant), qualitative and reference on the CPU from the
# exports that come back (the GPU machines have no OpenGL for the filmstrips).
#
#   experiments/jobs/lateral_lead_check.sh LIMIT_S RUNS_DIR [more experiments.sweep options]
# Its base is paper_literal (the paper's settings, which trot_pace_canter_pronk was when this ran), so
# the record repeats what ran whatever PAPER_DEPARTURES (experiments/configs.py) makes the default.
set -u
limit=${1:?usage: lateral_lead_check.sh LIMIT_S RUNS_DIR}
runs=${2:?usage: lateral_lead_check.sh LIMIT_S RUNS_DIR}
shift 2
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" paper_literal --num-envs 4096 --iterations 600 \
  --vary 'learner.ppo.group_weights=(0.5,0.5),(0.5,0.5),(0.5,0.5),(0,1)' \
  --vary 'env.guidance.enabled=true,true,true,false' \
  --vary 'env.physics_reward.enabled=true,true,true,false' \
  --vary 'env.guidance.decay_base=0.998,0.99,0.995,0.998' \
  "$@"
