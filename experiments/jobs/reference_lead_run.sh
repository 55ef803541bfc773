#!/usr/bin/env bash
# Issue #48, after the reflection probe (artifacts/diagnostics/table3_interim_1988/README.md): the three
# policies trained on the sagittal reflections (D, R1, R2) blend canter's two leads (D's canter forward
# 0.224 rad from its clip and 0.273 from the reflection, where C and B, trained without reflections, are
# 0.10 / 0.36), because the actor sees neither the condition nor a lead: with the clip clock anchored at
# FL's touchdown in every condition, one observation asks for two poses. This run is the full method
# (trot_pace_canter_pronk) whose actor also sees the reference's reflection sign s_r
# (trot_pace_canter_pronk_reference_lead, env.actor_reference_lead: 52 observation entries), seed 0,
# 4,096 envs, 2,400 iterations, evaluated on the CPU afterwards (experiments/jobs/cpu_results.sh, then
# artifacts/diagnostics/lateral/reflection_probe.py on its export).
# Rule, fixed before the result, against D (seeds 0 / 1 / 2: reference-protocol q 0.166 / 0.178 / 0.176,
# Grid-9^3 0.177 / 0.177 / 0.170): s_r joins the full method's default (PAPER_DEPARTURES) if its q is at
# most 0.154 (D's best seed less their spread, 0.012), the probe's canter forward distance to its own clip
# is at most 0.15 rad, and Grid-9^3 is at most 0.189 (D's worst seed plus the spread). Better fidelity with
# a Grid-9^3 past 0.189 is reported as a trade-off and stays a named experiment; no gain in q says the
# blend is not the observation's, and the reflection pair (ablation_reflection_pair.sh) is the next word.
# One H100 at about 0.26 s an iteration: two calls, or one and a short one on the warm machine.
#
#   experiments/jobs/reference_lead_run.sh BUDGET_S RUNS_DIR
#   (what gpu_queue.sh takes: OUT, STATE_DIR, PYTHON; TRAIN_ARGS are added after checkpoint_every=1000,
#   one save a call, as the pack at the call's end is what continues it)
set -u
budget=${1:?usage: reference_lead_run.sh BUDGET_S RUNS_DIR}
runs=${2:?usage: reference_lead_run.sh BUDGET_S RUNS_DIR}
EXPERIMENTS=trot_pace_canter_pronk_reference_lead TRACKING="" PROTOCOLS="" \
  TRAIN_ARGS="--set checkpoint_every=1000 ${TRAIN_ARGS:-}" exec "$(dirname "$0")/gpu_queue.sh" "$budget" "$runs"
