#!/usr/bin/env bash
# Issue #48, after ablation_c at 1,988 of 2,400 iterations (one H200, 3824383, 2026-12-25): C (no DMA) had
# better fidelity than D, the full method (q / h / x_ee 0.121 / 0.021 / 0.025 against D's 0.166 / 0.023 /
# 0.035 and its seeds' 0.178 and 0.176), where the paper has D better (0.2627 against 0.2879). C and D
# differ in two things: DMA's physical supervision (physics reward, physical residual guide) and the
# sagittal reflection (condition_mask: C trains on the forward and time-reversed references alone, the
# two conditions the reference protocol evaluates, D on those and their reflections, so each evaluated
# condition gets half of C's episodes). This pair separates them, each variant changing one of the two
# against D (trot_pace_canter_pronk) and the other against C:
#   0 DMA without reflection: condition_mask (1,1,0,0), physics reward and physical residual on
#   1 reflection without DMA: condition_mask (1,1,1,1), physics reward and physical residual off
# Rule, fixed before the result: if v0's q is within D's seed spread of C's (|q - C| <= 0.012) and v1's
# within it of D's, the reflection explains C < D and DMA is neutral for fidelity; if v0 is near D and v1
# near C, DMA's supervision costs fidelity; anything between is reported as it stands. K = 2 on one H100,
# about 0.30 s an iteration: 2,400 iterations in about 12 min, two calls. One save every 1,000 iterations:
# the call's pack is what continues it (a save of stacked runs cost about 12 s on one H200, RESULTS.md).
#
#   experiments/jobs/ablation_reflection_pair.sh LIMIT_S RUNS_DIR [more experiments.sweep options]
#   (what sweep.sh takes: OUT, STATE_DIR, PYTHON, GRACE_S, DRY_RUN)
set -u
limit=${1:?usage: ablation_reflection_pair.sh LIMIT_S RUNS_DIR}
runs=${2:?usage: ablation_reflection_pair.sh LIMIT_S RUNS_DIR}
shift 2
exec "$(dirname "$0")/sweep.sh" "$limit" "$runs" trot_pace_canter_pronk --num-envs 4096 --iterations 2400 \
  --set checkpoint_every=1000 --vary 'env.episode.condition_mask=(1,1,0,0),(1,1,1,1)' \
  --vary 'env.physics_reward.enabled=true,false' --vary 'env.guidance.physical_residual=true,false' "$@"
