"""Evaluation: deterministic, actor-only rollouts of a trained policy in the evaluation environment."""
