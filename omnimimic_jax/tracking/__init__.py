"""Tracked forward labels: tracking-policy rollouts recorded as forward seeds of the label bank, and
the report that compares them with the inverse-dynamics seeds."""
