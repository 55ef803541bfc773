#!/usr/bin/env bash
# Issue #43's screening sweep: eight variants of trot_pace_canter_pronk as one vmapped program, at one
# equal, reduced budget (2,048 envs each, 600 iterations, DOCE's I_c = 2,000 as in the paper, so the
# command range reaches p = 0.3: a budget in p, not in iterations), each changing one thing from the
# paper's setting:
#   0 paper            the paper's setting at the screening budget
#   1 task_only        no style group, no guidance, no physics reward, full command box from the start
#   2 decay_0.99       APEX's prior decay 0.99^(n_t/100) instead of 0.998
#   3 decay_0.995
#   4 imitation_x4     joint and feet imitation kernels 4x wider (sigma 0.04)
#   5 imitation_gate   the imitation terms weighted by command compatibility (env.imitation_command_gate)
#   6 task_kernel_x4   lin-vel tracking kernel 4x wider (sigma 1.0): large errors keep a gradient
#   7 mirror_loss      rsl_rl's symmetry loss, weight 0.1 (learner.ppo.mirror_coef)
# Run on 2026-12-21 as `CURRICULUM=600 ... --num-envs 1536 --iterations 700`
# (artifacts/diagnostics/lateral/screening/): with I_c scaled down to the budget the command range grew
# faster than the policies learned to walk, and no variant stepped sideways (nor tracked vx well); hence
# the paper's I_c and a shorter run by default now, the pace of the one run that did step sideways
# (artifacts/diagnostics/prior_decay_099; experiments/jobs/lateral_lead_check.sh repeats it).
# Eight, not more: should the call end before the sweep finishes, a device call brings back about 8
# unfinished variants' packs (sweep.sh; finished ones are about 1 MB each). Two waits for a second sweep:
# the guidance torque weighted by command compatibility (env.guidance.command_gate = 1; the prior left
# late in training is ~5 % of the joint torque, artifacts/diagnostics/lateral/guidance_probe.json) and
# the two-scale task kernel (env.sigmas.lin_vel_tracking_wide = 1.0: sharp near the command like the
# paper's, with the wide kernel's pull far from it, which the advantage probe finds missing). Size
# LIMIT_S for the sweep to finish in one call (sweep.sh: a fresh machine cannot be handed eight variants'
# states), or continue it on the same warm machine.
#
#   [CURRICULUM=I_c] experiments/jobs/lateral_screening.sh LIMIT_S RUNS_DIR [more experiments.sweep
#   options: a later --num-envs or --iterations overrides the default budget, for all variants alike;
#   CURRICULUM, default 2000, is DOCE's I_c of every variant but the task-only one]
# Its base is paper_literal (the paper's settings, which trot_pace_canter_pronk was when this ran), so
# the record repeats what ran whatever PAPER_DEPARTURES (experiments/configs.py) makes the default.
set -u
limit=${1:?usage: lateral_screening.sh LIMIT_S RUNS_DIR}
runs=${2:?usage: lateral_screening.sh LIMIT_S RUNS_DIR}
shift 2
c=${CURRICULUM:-2000}
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" paper_literal --num-envs 2048 --iterations 600 \
  --vary 'learner.ppo.group_weights=(0.5,0.5),(0,1),(0.5,0.5),(0.5,0.5),(0.5,0.5),(0.5,0.5),(0.5,0.5),(0.5,0.5)' \
  --vary 'env.guidance.enabled=true,false,true,true,true,true,true,true' \
  --vary 'env.physics_reward.enabled=true,false,true,true,true,true,true,true' \
  --vary "env.command.curriculum_iterations=$c,1,$c,$c,$c,$c,$c,$c" \
  --vary 'env.guidance.decay_base=0.998,0.998,0.99,0.995,0.998,0.998,0.998,0.998' \
  --vary 'env.sigmas.joint_imitation=0.01,0.01,0.01,0.01,0.04,0.01,0.01,0.01' \
  --vary 'env.sigmas.feet_imitation=0.01,0.01,0.01,0.01,0.04,0.01,0.01,0.01' \
  --vary 'env.imitation_command_gate=0,0,0,0,0,1,0,0' \
  --vary 'env.sigmas.lin_vel_tracking=0.25,0.25,0.25,0.25,0.25,0.25,1.0,0.25' \
  --vary 'learner.ppo.mirror_coef=0,0,0,0,0,0,0,0.1' \
  "$@"
