"""The learner: SMP and dense actors, multi-critic PPO, running normalization, resumable runs."""
